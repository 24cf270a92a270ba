"""`scmgc schema`: the JSON Schema of the YAML form accepts the bundled YAML spec, rejects what the
front end rejects for its structure, and the committed copy the example's modeline names is
the command's output."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.diagnostics import SpecError
from scmgc.syntax.yaml_form import parse_yaml
from scmgc.syntax.yaml_schema import schema_text, yaml_schema

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples/paper-warehouse.yaml"
VALIDATOR = jsonschema.Draft7Validator(yaml_schema())

#: (YAML text, the schema's complaint): each also fails in the front end.
REJECTED = {
    "unknown key": ("scmg: m\nrobotz: []\n", "Additional properties are not allowed ('robotz' was unexpected)"),
    "robot without a name": ("scmg: m\nrobots:\n  - {at: [0, 0]}\n", "'name' is a required property"),
    "unknown robot field": ("scmg: m\nrobots:\n  - {name: r1, speed: 2}\n", "Additional properties are not allowed ('speed' was unexpected)"),
    "property without formula": ("scmg: m\nproperties:\n  - {name: p}\n", "'formula' is a required property"),
    "expect not a number": ("scmg: m\nproperties:\n  - {formula: 'P=? [F x]', expect: high}\n", "'high' is not of type 'number', 'boolean'"),
    "constants not a mapping": ("scmg: m\nconstants: [1, 2]\n", "[1, 2] is not of type 'object'"),
    "cell of three": ("scmg: m\nzones:\n  dock: [[0, 0, 0]]\n", "is not valid under any of the given schemas"),
}


def test_the_bundled_yaml_spec_is_valid() -> None:
    assert list(VALIDATOR.iter_errors(yaml.safe_load(EXAMPLE.read_text(encoding="utf-8")))) == []


@pytest.mark.parametrize("text, complaint", REJECTED.values(), ids=REJECTED.keys())
def test_rejected_by_the_schema_and_by_the_front_end(text: str, complaint: str) -> None:
    messages = [e.message for e in VALIDATOR.iter_errors(yaml.safe_load(text))]
    assert any(complaint in m for m in messages), messages
    with pytest.raises(SpecError):
        parse_yaml(text, "bad.yaml")


def test_committed_schema_is_the_commands_output_and_the_example_names_it() -> None:
    committed = ROOT / "editors/vscode/scmg.schema.json"
    assert committed.read_text(encoding="utf-8") == schema_text()
    assert EXAMPLE.read_text(encoding="utf-8").splitlines()[0] == "# yaml-language-server: $schema=../editors/vscode/scmg.schema.json"
    result = CliRunner().invoke(main, ["schema"])
    assert result.exit_code == 0 and json.loads(result.output) == yaml_schema()
