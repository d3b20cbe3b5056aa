"""The committed JSON Schemas are the contract; any drift is named by message and field."""

from __future__ import annotations

import json
import shutil

from protocol.messages import MESSAGES
from protocol.schema import SCHEMA_DIR, contract_differences, write_schemas


def test_code_matches_committed_schemas():
    problems = contract_differences()
    assert problems == [], "contract changed; run `make schemas` if deliberate:\n" + "\n".join(problems)


def test_every_message_has_a_committed_schema():
    assert {p.stem for p in SCHEMA_DIR.glob("*.json")} == {m.__name__ for m in MESSAGES}


def test_changed_field_is_named(tmp_path):
    shutil.copytree(SCHEMA_DIR, tmp_path / "schemas")
    path = tmp_path / "schemas" / "Bid.json"
    schema = json.loads(path.read_text())
    schema["$defs"]["Bid"]["properties"]["round"]["type"] = "string"
    path.write_text(json.dumps(schema))
    problems = contract_differences(tmp_path / "schemas")
    assert problems == ['Bid.json: message Bid, field round (type): committed "string", code "integer"']


def test_removed_and_added_fields_are_named(tmp_path):
    shutil.copytree(SCHEMA_DIR, tmp_path / "schemas")
    path = tmp_path / "schemas" / "HelpCall.json"
    schema = json.loads(path.read_text())
    del schema["$defs"]["HelpCall"]["properties"]["seq"]
    schema["$defs"]["HelpCall"]["properties"]["legacy"] = {"type": "string"}
    path.write_text(json.dumps(schema))
    problems = contract_differences(tmp_path / "schemas")
    assert "HelpCall.json: message HelpCall, field legacy: removed from the code" in problems
    assert "HelpCall.json: message HelpCall, field seq: added in the code" in problems


def test_schema_export_writes_every_message(tmp_path):
    written = write_schemas(tmp_path)
    assert len(written) == len(MESSAGES)
    bid = json.loads((tmp_path / "Bid.json").read_text())
    assert "Infinity" in bid["$comment"] and bid["$ref"] == "#/$defs/Bid"
