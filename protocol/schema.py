"""JSON Schema export of every message, and the contract check against the committed copy.

The committed schemas under ``protocol/schemas/`` are the contract. Changing a
message without regenerating them fails the contract test, naming the message
and the field, so every contract change is deliberate.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import msgspec

from .messages import MESSAGES, SCHEMA_MAJOR, SCHEMA_MINOR

SCHEMA_DIR = Path(__file__).with_name("schemas")
#: The dialect of every schema: msgspec writes 2020-12 (``$defs``, ``prefixItems``).
DIALECT = "https://json-schema.org/draft/2020-12/schema"
INFINITY_NOTE = (
    "msgpack on the wire carries IEEE floats, so an infinite BID is sent as +inf. JSON exports "
    '(protocol.codec.to_jsonable) write non-finite floats as the strings "Infinity", "-Infinity" and '
    '"NaN"; a number field that can hold one says so with anyOf [number, enum of those strings].'
)
_NUMBER_KEYS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "multipleOf")


def message_schema(msg_type: type) -> dict[str, Any]:
    """The JSON Schema of one message, with its dialect, the schema version and the infinity rule stated."""
    schema = _with_non_finite(msgspec.json.schema(msg_type))
    schema["$schema"] = DIALECT
    schema["$comment"] = f"btfleet protocol {SCHEMA_MAJOR}.{SCHEMA_MINOR}. {INFINITY_NOTE}"
    return schema


def non_finite_names(node: dict[str, Any]) -> list[str]:
    """The non-finite values a ``number`` schema lets through, as ``to_jsonable`` names them.

    msgspec checks bounds with IEEE comparisons: no upper bound lets +inf through, no lower bound -inf,
    and NaN passes only a float with no bound at all.
    """
    upper = "maximum" in node or "exclusiveMaximum" in node
    lower = "minimum" in node or "exclusiveMinimum" in node
    names = [] if upper else ["Infinity"]
    names += [] if lower else ["-Infinity"]
    return names + ([] if upper or lower else ["NaN"])


def _with_non_finite(node: Any) -> Any:
    """Every ``number`` that can be non-finite becomes ``anyOf [number, enum of its JSON names]``."""
    if isinstance(node, list):
        return [_with_non_finite(v) for v in node]
    if not isinstance(node, dict):
        return node
    node = {k: _with_non_finite(v) for k, v in node.items()}
    if node.get("type") != "number" or not non_finite_names(node):
        return node
    number = {"type": "number", **{k: node.pop(k) for k in _NUMBER_KEYS if k in node}}
    del node["type"]
    return {**node, "anyOf": [number, {"enum": non_finite_names(number)}]}


def all_schemas() -> dict[str, dict[str, Any]]:
    return {m.__name__: message_schema(m) for m in MESSAGES}


def write_schemas(out: Path) -> list[Path]:
    """Write ``<Message>.json`` for every message into ``out``; return the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, schema in all_schemas().items():
        path = out / f"{name}.json"
        path.write_text(json.dumps(schema, indent=2, sort_keys=True) + "\n")
        written.append(path)
    return written


def _diff(old: Any, new: Any, path: str, out: list[str]) -> None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            where = f"{path}.{key}" if path else key
            if key not in new:
                out.append(f"{where}: removed from the code")
            elif key not in old:
                out.append(f"{where}: added in the code")
            else:
                _diff(old[key], new[key], where, out)
    elif old != new:
        out.append(f"{path}: committed {json.dumps(old)}, code {json.dumps(new)}")


def describe(path: str) -> str:
    """Turn ``$defs.Bid.properties.value.minimum`` into ``message Bid, field value (minimum)``."""
    parts = path.split(".")
    if len(parts) >= 4 and parts[0] == "$defs" and parts[2] == "properties":
        rest = f" ({'.'.join(parts[4:])})" if len(parts) > 4 else ""
        return f"message {parts[1]}, field {parts[3]}{rest}"
    if len(parts) >= 2 and parts[0] == "$defs":
        return f"message {parts[1]} ({'.'.join(parts[2:])})"
    return path


def contract_differences(committed_dir: Path = SCHEMA_DIR) -> list[str]:
    """Every difference between the code's schemas and the committed ones, one readable line each."""
    problems: list[str] = []
    current = all_schemas()
    committed_files = {p.stem: p for p in committed_dir.glob("*.json")}
    for name in sorted(set(current) - set(committed_files)):
        problems.append(f"{name}: message has no committed schema {committed_dir / (name + '.json')}")
    for name in sorted(set(committed_files) - set(current)):
        problems.append(f"{name}: committed schema has no message in the code")
    for name in sorted(set(current) & set(committed_files)):
        lines: list[str] = []
        _diff(json.loads(committed_files[name].read_text()), current[name], "", lines)
        problems += [
            f"{name}.json: {describe(line.split(':', 1)[0])}: {line.split(':', 1)[1].strip()}" for line in lines
        ]
    return problems
