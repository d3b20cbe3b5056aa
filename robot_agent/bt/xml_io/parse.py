"""XML text to elements that remember their line, and elements to the document model's nodes and models.

``parse_xml`` is expat with line numbers (malformed XML is a ``TreeFileError``); ``read_node`` and
``read_models`` turn a ``<BehaviorTree>``'s element and a ``<TreeNodesModel>`` into ``NodeSpec`` and
``NodeModel`` entries, collecting problems with file and line in the document instead of raising.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from xml.parsers import expat

from ..errors import Problem, TreeFileError
from ..node import SUBTREE
from ..ports import INOUT, INPUT, OUTPUT, Port, type_from_cpp
from ..registry import KINDS, NodeModel, canonical_id
from .document import Document, NodeSpec

EXPLICIT_TAGS = frozenset(KINDS)
#: Deepest element nesting a tree file may have: deeper ones are absurd, and would exhaust the recursion of
#: the reader, the checker and the builder.
MAX_DEPTH = 200
_PORT_TAGS = {"input_port": INPUT, "output_port": OUTPUT, "inout_port": INOUT}


@dataclass
class Elem:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[Elem] = field(default_factory=list)
    text: str = ""


def parse_xml(text: str, file: str) -> Elem:
    """Parse ``text`` into ``Elem``s with line numbers; malformed XML raises ``TreeFileError``."""
    parser = expat.ParserCreate()
    stack: list[Elem] = []
    top: list[Elem] = []

    def start(tag, attrs):
        if len(stack) >= MAX_DEPTH:
            line = parser.CurrentLineNumber
            raise TreeFileError([Problem(file, line, f"elements nested deeper than {MAX_DEPTH} levels")])
        elem = Elem(tag, dict(attrs), parser.CurrentLineNumber)
        (stack[-1].children if stack else top).append(elem)
        stack.append(elem)

    def end(tag):
        stack.pop()

    def chars(data):
        if stack:
            stack[-1].text += data

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(text.encode("utf-8") if isinstance(text, str) else text, True)
    except expat.ExpatError as exc:
        raise TreeFileError([Problem(file, exc.lineno, f"malformed XML: {expat.ErrorString(exc.code)}")]) from None
    return top[0]


def read_models(doc: Document, elem: Elem, file: str) -> None:
    for entry in elem.children:
        if entry.tag not in EXPLICIT_TAGS:
            doc.problems.append(Problem(file, entry.line, f"unexpected <{entry.tag}> in <TreeNodesModel>"))
            continue
        node_id = entry.attrs.get("ID")
        if not node_id:
            doc.problems.append(Problem(file, entry.line, f"<{entry.tag}> in <TreeNodesModel> needs an ID"))
            continue
        ports = []
        for port in entry.children:
            if port.tag not in _PORT_TAGS:
                continue  # MetadataFields and friends: Groot2's business
            name = port.attrs.get("name")
            if not name:
                doc.problems.append(Problem(file, port.line, f"<{port.tag}> of {node_id!r} needs a name"))
                continue
            cpp = port.attrs.get("type")
            ports.append(
                Port(name, _PORT_TAGS[port.tag], type_from_cpp(cpp), port.attrs.get("default"), port.text.strip(), cpp)
            )
        doc.models[canonical_id(node_id)] = NodeModel(canonical_id(node_id), entry.tag, tuple(ports))


def read_node(doc: Document, elem: Elem, file: str) -> NodeSpec:
    attrs = dict(elem.attrs)
    explicit = None
    if elem.tag in EXPLICIT_TAGS:
        explicit = elem.tag
        node_id = attrs.pop("ID", None)
        if not node_id:
            doc.problems.append(Problem(file, elem.line, f"<{elem.tag}> needs an ID attribute"))
            node_id = "?"
    else:
        node_id = elem.tag
        if "ID" in attrs:
            doc.problems.append(Problem(file, elem.line, f"attribute ID is not allowed in <{elem.tag}>"))
            attrs.pop("ID")
    spec = NodeSpec(canonical_id(node_id), explicit=explicit, file=file, line=elem.line)
    spec.subtree = explicit == SUBTREE
    spec.name = attrs.pop("name", None)
    spec.twin = attrs.pop("_twin", None)
    auto = attrs.pop("_autoremap", None)
    if auto is not None:
        low = auto.strip().lower()
        if low not in ("true", "false", "1", "0"):
            doc.problems.append(Problem(file, elem.line, f"_autoremap must be true or false, not {auto!r}"))
        spec.autoremap = low in ("true", "1")
    for key, value in attrs.items():
        (spec.other if key.startswith("_") else spec.ports)[key] = value
    spec.children = [read_node(doc, child, file) for child in elem.children]
    return spec
