"""Conformance with PRISM-games: every model and property of its test suite that the embedded
engine supports must match the file's ``// RESULT`` within 1e-5 (relative; true/false exactly).

The suite lives outside the repository (GPL data, see ../shared/reference/README.md); without it
this module fails to load, naming the path (CI has a copy: a missing one is an error, not a skip).
``pytest -s tests/test_conformance.py`` prints what is unsupported.
Constants: ``// RESULT (k=3): v`` pins a value; the others come from ``X.args`` / ``X.props.args``
(``-const k=0:5`` is a range; every value is checked).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import pytest

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "prism-games-tests"
if not REFERENCE.is_dir():
    pytest.fail(f"{REFERENCE} not found: copy shared/ (PRISM-games reference data) beside the clone, "
                "see docs/testing.md", pytrace=False)
from scmgc.prism_import import properties as prism_import  # noqa: E402
from scmgc.prism_import.model import load_model  # noqa: E402
from scmgc.prism_import.results import parse_result_annotations  # noqa: E402
from scmgc.verify import check  # noqa: E402

RELATIVE = 1e-5
ABSOLUTE = 1e-8  # for an expected 0


@dataclass(frozen=True)
class Case:
    model: Path
    index: int  # among the file's properties, as RESULT annotations count them
    constants: tuple[tuple[str, str], ...]
    expected: str

    @property
    def id(self) -> str:
        consts = ",".join(f"{k}={v}" for k, v in self.constants)
        return f"{self.model.relative_to(REFERENCE)}#{self.index}" + (f"({consts})" if consts else "")


def _arg_assignments(model: Path) -> list[dict[str, str]]:
    """Constant assignments of the ``.args`` files: one list per line, ranges expanded."""
    lines = []
    for args in (model.with_name(model.name + ".args"), model.with_name(model.name + ".props.args")):
        if args.exists():
            lines += [line for line in args.read_text().splitlines() if line.strip()]
    out: list[dict[str, str]] = []
    for line in lines or [""]:
        m = re.search(r"-const\s+(\S+)", line)
        if not m:
            out.append({})
            continue
        names, choices = [], []
        for part in m.group(1).split(","):
            name, _, value = part.partition("=")
            names.append(name)
            if ":" in value:
                lo, *step, hi = value.split(":")
                choices.append([str(v) for v in range(int(lo), int(hi) + 1, int(step[0]) if step else 1)])
            else:
                choices.append([value])
        out += [dict(zip(names, combo)) for combo in itertools.product(*choices)]
    unique = {tuple(sorted(a.items())): a for a in out}
    return list(unique.values())


def _cases() -> list[Case]:
    cases: list[Case] = []
    for props in sorted(REFERENCE.rglob("*.props")):
        model = props.with_suffix("")
        annotations = parse_result_annotations(props.read_text())
        assignments = _arg_assignments(model)
        seen = set()
        for index, pinned, expected in annotations:
            matching = [a for a in assignments if all(a.get(k) == v for k, v in pinned.items())] or [pinned]
            for a in matching:
                full = tuple(sorted({**a, **pinned}.items()))
                key = (index, full)
                if key not in seen:
                    seen.add(key)
                    cases.append(Case(model, index, full, expected))
    return cases


CASES = _cases()


def _typed(game, constants: tuple[tuple[str, str], ...]) -> dict[str, int | float | bool]:
    out: dict[str, int | float | bool] = {}
    for name, text in constants:
        c = game.constant(name)
        if c is None:
            continue
        out[name] = {"int": int, "double": float, "bool": lambda t: t == "true"}[c.type](text)
    return out


@lru_cache(maxsize=None)
def _results(model: Path, constants: tuple[tuple[str, str], ...]) -> dict[int, tuple[object, str | None]]:
    """Property index -> (value, unsupported reason) for one model and constant assignment."""
    game = load_model(model)
    read = prism_import.read_properties(model.with_name(model.name + ".props").read_text(), game,
                                        str(model) + ".props", on_unsupported="collect")
    game = replace(game, constants=game.constants + read.constants, labels=game.labels + read.labels)
    out: dict[int, tuple[object, str | None]] = {s.index: (None, f"import: {s.reason}") for s in read.skipped}
    result = check(game, read.properties, _typed(game, constants))
    for index, r in zip(read.indices, result.results):
        out[index] = (r.value, r.unsupported)
    return out


def _expected(text: str) -> float | bool:
    text = text.strip()
    if text in ("true", "false"):
        return text == "true"
    if text in ("Infinity", "+Infinity", "Inf"):
        return math.inf
    if "/" in text:
        return float(Fraction(text))
    return float(text)


def _matches(value, expected) -> bool:
    if isinstance(expected, bool) or isinstance(value, bool):
        return value is expected
    if math.isinf(expected):
        return value == expected
    return abs(value - expected) <= max(RELATIVE * abs(expected), ABSOLUTE)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_reference_result(case: Case):
    value, unsupported = _results(case.model, case.constants)[case.index]
    # Every reference result is supported today: an unsupported one is a regression, not a skip.
    assert unsupported is None, f"{case.id}: unsupported: {unsupported}"
    expected = _expected(case.expected)
    assert _matches(value, expected), f"{case.id}: got {value}, PRISM-games says {case.expected}"


def test_supported_fraction():
    unsupported = [(c.id, _results(c.model, c.constants)[c.index][1]) for c in CASES]
    unsupported = [(i, why) for i, why in unsupported if why is not None]
    print(f"\nconformance: {len(CASES) - len(unsupported)}/{len(CASES)} reference results supported")
    for case_id, why in unsupported:
        print(f"  unsupported {case_id}: {why}")
    assert len(CASES) > 150
    assert len(CASES) - len(unsupported) >= 0.8 * len(CASES)
