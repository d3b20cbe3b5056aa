"""The experiment's PNG figures (matplotlib, Agg), numbered as in the dissertation's chapter 4."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

DPI = 80


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def training_curves(path: Path, title: str, curves: list[dict]) -> Path:
    """``curves``: {"name", "rows": [{"epoch", "loss", "test_accuracy"}]}; loss (log) and accuracy per epoch."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
    for c in curves:
        ep = [r["epoch"] for r in c["rows"]]
        a.plot(ep, [r["loss"] for r in c["rows"]], marker=".", label=c["name"])
        b.plot(ep, [100 * r["test_accuracy"] for r in c["rows"]], marker=".", label=c["name"])
    a.set_yscale("log")
    a.set_xlabel("epoch")
    a.set_ylabel("mean training loss")
    b.axhline(96, color="grey", ls="--", lw=1, label="96 % target")
    b.set_xlabel("epoch")
    b.set_ylabel("test accuracy (% within 5 %)")
    b.legend(fontsize=7)
    a.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def task_errors(path: Path, title: str, rows: list[dict], key: str, unit: str) -> Path:
    """Predicted minus actual per task, tasks grouped by grid cell (NR, NT)."""
    fig, ax = plt.subplots(figsize=(9, 3.4))
    cells = sorted({(r["robots"], r["tasks_per_robot"]) for r in rows})
    x = 0
    for cell in cells:
        vals = [r[key] for r in rows if (r["robots"], r["tasks_per_robot"]) == cell]
        ax.bar(range(x, x + len(vals)), vals, label=f"NR={cell[0]} NT={cell[1]}")
        x += len(vals) + 1
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xlabel("task (grouped by NR, NT)")
    ax.set_ylabel(f"predicted - actual ({unit})")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=6, ncol=max(1, len(cells) // 5))
    return _save(fig, path)


def abs_errors(path: Path, title: str, rows: list[dict], key: str, unit: str, configs: list[str]) -> Path:
    """Mean absolute error per grid cell, one bar per configuration."""
    fig, ax = plt.subplots(figsize=(9, 3.4))
    cells = sorted({(r["robots"], r["tasks_per_robot"]) for r in rows})
    width = 0.8 / max(1, len(configs))
    every: list[float] = []
    for k, conf in enumerate(configs):
        means = []
        for cell in cells:
            v = [abs(r[key]) for r in rows if r["config"] == conf and (r["robots"], r["tasks_per_robot"]) == cell]
            means.append(sum(v) / len(v) if v else float("nan"))
        ax.bar([i + k * width for i in range(len(cells))], means, width, label=conf)
        every += [m for m in means if m == m and m > 0]
    if every and max(every) > 30 * min(every):
        ax.set_yscale("log")  # the paper arch is orders of magnitude off: keep the others readable
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(cells))], [f"{a}x{b}" for a, b in cells], fontsize=7)
    ax.set_xlabel("NR x NT")
    ax.set_ylabel(f"mean |predicted - actual| ({unit})")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    return _save(fig, path)


def totals(path: Path, title: str, runs: list[dict], key: str, label: str) -> Path:
    """A total (makespan or distance) over NR, one line per NT."""
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for nt in sorted({r["tasks_per_robot"] for r in runs}):
        pts = sorted((r["robots"], r[key]) for r in runs if r["tasks_per_robot"] == nt)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=f"NT={nt}")
    ax.set_xlabel("number of robots NR")
    ax.set_ylabel(label)
    ax.set_xticks(sorted({r["robots"] for r in runs}))
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    return _save(fig, path)


def ratios(path: Path, rows: list[dict], methods: list[str]) -> Path:
    """Distance and makespan over the optimum (a), per cell and method."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    cells = sorted({(r["robots"], r["tasks_per_robot"]) for r in rows})
    width = 0.8 / max(1, len(methods))
    for ax, key, goal, label in (
        (axes[0], "distance_ratio", 1.10, "total distance / optimum"),
        (axes[1], "makespan_ratio", 1.15, "makespan / optimum"),
    ):
        for k, m in enumerate(methods):
            vals = []
            for cell in cells:
                v = [r[key] for r in rows if r["method"] == m and (r["robots"], r["tasks_per_robot"]) == cell]
                vals.append(v[0] if v else float("nan"))
            ax.bar([i + k * width for i in range(len(cells))], vals, width, label=m)
        ax.axhline(1.0, color="black", lw=0.8)
        ax.axhline(goal, color="red", ls="--", lw=1, label=f"goal {goal}x")
        ax.set_xticks([i + 0.4 - width / 2 for i in range(len(cells))], [f"{a}x{b}" for a, b in cells], fontsize=7)
        ax.set_xlabel("NR x NT")
        ax.set_ylabel(label)
        ax.legend(fontsize=6)
    fig.suptitle("Allocation quality on true path costs (path model)", fontsize=10)
    return _save(fig, path)
