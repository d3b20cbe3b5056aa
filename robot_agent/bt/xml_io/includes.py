"""Loading tree files: ``load`` (a path) and ``loads`` (text), following ``<include path>`` recursively.

Includes resolve relative to the including file; a cycle or an unreadable include is a problem with the
``<include>``'s file and line. Every ``<BehaviorTree>`` of every file lands in one ``Document``.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import Problem, TreeFileError
from .convert import convert_v3, is_v3
from .document import Document, TreeDef
from .parse import Elem, parse_xml, read_models, read_node


def load(path: str | os.PathLike, strict: bool = True) -> Document:
    """Load a file (and its includes). With ``strict`` any problem raises ``TreeFileError``."""
    path = Path(path)
    doc = Document(file=str(path))
    _load_file(doc, path, [], None)
    if strict and doc.problems:
        raise TreeFileError(doc.problems)
    return doc


def loads(text: str, file: str = "<string>", base_dir: str | os.PathLike = ".", strict: bool = True) -> Document:
    """Load XML text; includes resolve against ``base_dir``."""
    doc = Document(file=file)
    try:
        root = parse_xml(text, file)
    except TreeFileError as exc:
        doc.problems.extend(exc.problems)
    else:
        _read_root(doc, root, file, Path(base_dir), [])
    if strict and doc.problems:
        raise TreeFileError(doc.problems)
    return doc


def _load_file(doc: Document, path: Path, stack: list[Path], where: tuple[str, int] | None) -> None:
    real = path.resolve()
    if real in stack:
        chain = " -> ".join(p.name for p in [*stack, real])
        file, line = where or (str(path), 0)
        doc.problems.append(Problem(file, line, f"include cycle: {chain}"))
        return
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        file, line = where or (str(path), 0)
        doc.problems.append(Problem(file, line, f"cannot read {str(path)!r}: {exc.strerror or exc}"))
        return
    except UnicodeDecodeError as exc:
        file, line = where or (str(path), 0)
        doc.problems.append(Problem(file, line, f"{str(path)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}"))
        return
    try:
        root = parse_xml(text, str(path))
    except TreeFileError as exc:
        doc.problems.extend(exc.problems)
        return
    _read_root(doc, root, str(path), path.parent, [*stack, real])


def _read_root(doc: Document, root: Elem, file: str, base: Path, stack: list[Path]) -> None:
    problems = doc.problems
    if root.tag != "root":
        problems.append(Problem(file, root.line, f"the top element must be <root>, not <{root.tag}>"))
        return
    if is_v3(root):
        doc.warnings.append(f"{file}:{root.line}: a BehaviorTree.CPP version 3 file, converted to version 4 on load")
        doc.warnings.extend(convert_v3(root, file))
    fmt = root.attrs.get("BTCPP_format")
    if fmt is not None and fmt.strip() != "4":
        problems.append(Problem(file, root.line, f"BTCPP_format {fmt!r} is not supported: use version 4 (or 3)"))
    if file == doc.file and "main_tree_to_execute" in root.attrs:
        doc.main = root.attrs["main_tree_to_execute"]
    unnamed = 0
    for elem in root.children:
        if elem.tag == "include":
            _read_include(doc, elem, file, base, stack)
        elif elem.tag == "TreeNodesModel":
            read_models(doc, elem, file)
        elif elem.tag == "BehaviorTree":
            tree_id = elem.attrs.get("ID")
            if not tree_id:
                tree_id = f"BehaviorTree_{unnamed}"
                unnamed += 1
            if tree_id in doc.trees:
                other = doc.trees[tree_id]
                problems.append(
                    Problem(
                        file, elem.line, f"BehaviorTree {tree_id!r} is defined twice (also {other.file}:{other.line})"
                    )
                )
                continue
            if len(elem.children) != 1:
                problems.append(
                    Problem(
                        file,
                        elem.line,
                        f"<BehaviorTree ID={tree_id!r}> must have exactly 1 child, it has {len(elem.children)}",
                    )
                )
            root_spec = read_node(doc, elem.children[0], file) if elem.children else None
            doc.trees[tree_id] = TreeDef(tree_id, root_spec, file, elem.line)
        else:
            problems.append(Problem(file, elem.line, f"unexpected element <{elem.tag}> in <root>"))


def _read_include(doc: Document, elem: Elem, file: str, base: Path, stack: list[Path]) -> None:
    if "ros_pkg" in elem.attrs:
        doc.problems.append(Problem(file, elem.line, "<include ros_pkg=...> needs ROS; give a path instead"))
        return
    target = elem.attrs.get("path")
    if not target:
        doc.problems.append(Problem(file, elem.line, "<include> needs a path attribute"))
        return
    path = Path(target)
    if not path.is_absolute():
        path = base / path
    _load_file(doc, path, stack, (file, elem.line))
