"""What the studio asks of the server: parse XML, write XML, validate, export SVG and TikZ.

Every function takes and returns plain data and never raises for bad input: problems come back as a
list, each with file, line and message, as ``btfleet bt validate`` prints them.
"""

from __future__ import annotations

from typing import Any

from fleet.dashboard.studio.model import DocumentError, document_from_json, document_to_json, problems_json
from robot_agent.bt.builder import build, stub_leaves
from robot_agent.bt.errors import TreeFileError
from robot_agent.bt.render import render
from robot_agent.bt.xml_io import check, dumps, loads

EXPORTS = {"svg": "image/svg+xml", "tex": "application/x-tex", "dot": "text/vnd.graphviz", "txt": "text/plain"}
MAX_XML = 2_000_000


def parse(xml: str, file: str = "studio.xml") -> dict[str, Any]:
    """XML text -> {"doc": JSON document or None, "problems": [...]}; includes cannot resolve here."""
    if len(xml) > MAX_XML:
        return {"doc": None, "problems": [{"file": file, "line": 0, "message": "file too large", "text": file}]}
    doc = loads(xml, file=file, strict=False)
    problems = check(doc)
    parsed = document_to_json(doc) if doc.trees else None
    return {"doc": parsed, "problems": problems_json(problems)}


def to_xml(data: Any, file: str = "studio.xml") -> dict[str, Any]:
    """JSON document -> {"xml": BehaviorTree.CPP v4 text, "problems": what validate would say of it}."""
    try:
        doc = document_from_json(data, file)
    except DocumentError as exc:
        return {"xml": None, "problems": [{"file": file, "line": 0, "message": str(exc), "text": str(exc)}]}
    xml = dumps(doc)
    return {"xml": xml, "problems": problems_json(check(loads(xml, file=file, strict=False)))}


def export(data: Any, fmt: str, file: str = "studio.xml") -> dict[str, Any]:
    """JSON document -> {"text": SVG/TikZ/dot/txt drawing of the main tree, "problems": [...]}."""
    if fmt not in EXPORTS:
        message = f"unknown export format {fmt!r}: use {', '.join(EXPORTS)}"
        return {"text": None, "problems": [{"file": file, "line": 0, "message": message, "text": message}]}
    written = to_xml(data, file)
    if written["xml"] is None:
        return {"text": None, "problems": written["problems"]}
    try:
        tree = build(loads(written["xml"], file=file, strict=False), leaf_factory=stub_leaves)
    except TreeFileError as exc:
        return {"text": None, "problems": problems_json(exc.problems)}
    return {"text": render(tree, fmt), "problems": []}
