"""``btfleet cid ...``: commands for the Context Information Database (torch is imported inside them)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(
    help="Context Information Database: train the initial CID network on synthetic data.", no_args_is_help=True
)


@app.command("train-synthetic")
def train_synthetic(
    arch: Annotated[
        str, typer.Option("--arch", help="default (non-linear, normalised) or paper (seed 4-20-20-2 linear).")
    ] = "default",
    out: Annotated[
        Path | None, typer.Option("--out", help="Weights file to write (default: ./cid-<arch>.npz).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the data, the split and the training.")] = 0,
    rows: Annotated[int, typer.Option("--rows", min=10, help="Synthetic rows (the seed uses 10,000).")] = 10_000,
    max_epochs: Annotated[int, typer.Option("--max-epochs", min=1, help="Stop here if 96 % is never reached.")] = 200,
    target: Annotated[float, typer.Option("--target", min=0, max=1, help="Test accuracy to stop at.")] = 0.96,
    battery: Annotated[
        str, typer.Option("--synthetic-battery", help="Battery rule: words (dB = 5 x dT) or formula (dB = dT x 0.05).")
    ] = "words",
) -> None:
    """Train the initial network on the seed's synthetic data; print loss and accuracy per epoch."""
    from robot_agent.cid import model, synthetic
    from robot_agent.cid.inference import ARCHS

    if arch not in ARCHS:
        raise typer.BadParameter(
            f"unknown architecture {arch!r}; expected one of {', '.join(ARCHS)}", param_hint="--arch"
        )
    if battery not in synthetic.BATTERY_RULES:
        raise typer.BadParameter(f"{battery!r}: use words or formula", param_hint="--synthetic-battery")
    train, test = synthetic.generate(rows, seed, battery).split(0.8, seed)

    def show(e: model.EpochLog) -> None:
        typer.echo(
            f"epoch {e.epoch:4d}  loss {e.loss:.6g}  train_acc {e.train_accuracy:.4f}  test_acc {e.test_accuracy:.4f}"
        )

    trained, history = model.fit(
        train, test, arch=arch, seed=seed, max_epochs=max_epochs, target_accuracy=target, on_epoch=show
    )
    path = out or Path(f"cid-{arch}.npz")
    trained.save(path)
    last = history[-1]
    summary = {
        "arch": arch,
        "synthetic_battery": battery,
        "layout": trained.layout,
        "seed": seed,
        "rows": rows,
        "epochs": last.epoch,
        "loss": last.loss,
        "test_accuracy": last.test_accuracy,
        "reached_target": last.test_accuracy >= target,
        "out": str(path),
        "bytes": path.stat().st_size,
    }
    typer.echo(json.dumps(summary))
