"""Random and mutated specs never crash the front end: every failure is a SpecError.

Mutations start from the shipped specs (delete, duplicate or swap tokens, insert random bytes)
and run the whole front end: parse, check, lower, validate."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scmgc.diagnostics import SpecError
from scmgc.ir.validate import validate_or_raise
from scmgc.lower.game import lower_spec
from scmgc.sema.check import check_spec
from scmgc.syntax.parser import parse_text
from scmgc.syntax.yaml_form import parse_yaml

pytestmark = pytest.mark.slow  # hypothesis: 320 mutated or random specs through the front end (docs/testing.md)

ROOT = Path(__file__).resolve().parent.parent
SOURCES = [p for p in sorted((ROOT / "specs").glob("*.scmg")) + sorted((ROOT / "examples").glob("*.scmg"))]
TEXTS = [p.read_text(encoding="utf-8") for p in SOURCES]
YAML_TEXT = (ROOT / "examples/paper-warehouse.yaml").read_text(encoding="utf-8")
TOKEN = re.compile(r'"""(?:.|\n)*?"""|"[^"\n]*"|[A-Za-z_][A-Za-z0-9_]*\'?|\d+(?:\.\d+)?|<<|>>|->|=\?|\.\.|<=|>=|!=|\S|\s+')
SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)


def front_end(text: str, yaml_form: bool = False) -> None:
    """The whole front end on ``text``; only SpecError may escape."""
    try:
        spec = parse_yaml(text, "fuzz.yaml") if yaml_form else parse_text(text, "fuzz.scmg")
        validate_or_raise(lower_spec(check_spec(spec, {})))
    except SpecError as err:
        assert err.diagnostics
        err.render()


@st.composite
def mutated(draw, base: list[str]) -> str:
    tokens = TOKEN.findall(draw(st.sampled_from(base)))
    for _ in range(draw(st.integers(1, 4))):
        if not tokens:
            break
        i = draw(st.integers(0, len(tokens) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "bytes", "replace"]))
        if op == "delete":
            del tokens[i]
        elif op == "duplicate":
            tokens.insert(i, tokens[i])
        elif op == "swap":
            j = draw(st.integers(0, len(tokens) - 1))
            tokens[i], tokens[j] = tokens[j], tokens[i]
        elif op == "bytes":
            tokens.insert(i, draw(st.binary(min_size=1, max_size=4)).decode("latin-1"))
        else:
            tokens[i] = draw(st.sampled_from(tokens))
    return "".join(tokens)


@SETTINGS
@given(mutated(TEXTS))
def test_mutated_specs_only_raise_spec_errors(text: str) -> None:
    front_end(text)


@settings(max_examples=60, deadline=None, database=None)
@given(mutated([YAML_TEXT]))
def test_mutated_yaml_only_raises_spec_errors(text: str) -> None:
    front_end(text, yaml_form=True)


@settings(max_examples=60, deadline=None, database=None)
@given(st.text(max_size=120))
def test_random_text_only_raises_spec_errors(text: str) -> None:
    front_end("scmg fuzz\n" + text)
