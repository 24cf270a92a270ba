"""One definition of each thing several stages use (issue 10): the pass names, the front-end
driver. Each table row is a case where two copies used to disagree."""

from __future__ import annotations

from pathlib import Path

import pytest

from scmgc.backends.prism import emit_prism
from scmgc.diagnostics import SpecError
from scmgc.frontend import load_game
from scmgc.models import compile_game
from scmgc.passes import DERIVING_PASSES, REFINEMENT_PASSES, get_pass
from scmgc.pipeline import check_model
from scmgc.prism_import import parse_model
from scmgc.property_selection import properties_from_text
from scmgc.refine import refine
from scmgc.refine.spec_text import load_spec_text

FIXTURES = Path(__file__).resolve().parent / "fixtures"

# --- pass names ---------------------------------------------------------------------------------


def test_every_pass_the_table_names_is_registered():
    names = [name for name, _ in DERIVING_PASSES.values()] + list(REFINEMENT_PASSES)
    assert [get_pass(n).name for n in names] == ["to-mdp", "to-smg", "guard-strengthening", "action-elimination"]


#: (model file, model type asked for, the model type compiled, or the error). `compile` and the
#: backend derive through one table: an smg's mdp was the backend's but not `compile`'s.
DERIVATIONS = [
    ("engines/turns.smg", "mdp", "mdp"),
    ("engines/turns.smg", "smg", "smg"),
    ("engines/turns.smg", "csg", "cannot derive a csg from a smg"),
    ("engines/robot_choice.nm", "smg", "cannot derive a smg from a mdp"),
    ("engines/matching_pennies.csg", "smg", "smg"),
]


@pytest.mark.parametrize("model, asked, expected", DERIVATIONS)
def test_compile_and_the_backend_derive_alike(model, asked, expected):
    path = FIXTURES / model
    results = []
    for derive in (lambda: compile_game(path, {}, asked).model_type,
                   lambda: parse_model(emit_prism(compile_game(path, {}, None), asked)[0]).model_type):
        try:
            results.append(derive())
        except SpecError as err:
            results.append(err.diagnostics[0].message)
    assert results == [expected, expected]


def test_refine_names_an_unknown_pass_from_the_table():
    with pytest.raises(SpecError) as err:
        refine(FIXTURES / "engines" / "turns.smg", passes=("to-mdp",))
    assert err.value.diagnostics[0].hint == "refinement passes: guard-strengthening, action-elimination"


# --- one front-end driver -----------------------------------------------------------------------


@pytest.fixture
def include_cycle(tmp_path) -> Path:
    (tmp_path / "root.scmg").write_text('scmg rooted\ninclude "part.scmg"\n', encoding="utf-8")
    (tmp_path / "part.scmg").write_text('include "root.scmg"\n', encoding="utf-8")
    return tmp_path / "root.scmg"


#: Every way a spec's text is loaded: from disk, as refinement reloads it, with `--pf` properties.
LOADERS = {
    "load_game": lambda p: load_game(p),
    "refinement's reload": lambda p: load_spec_text(p, p.read_text(encoding="utf-8")),
    "--pf": lambda p: properties_from_text(p, None, ("Pmax=? [F true]",), {}),
    "check --pf": lambda p: check_model(p, texts=("Pmax=? [F true]",)),
}


@pytest.mark.parametrize("loader", LOADERS.values(), ids=LOADERS.keys())
def test_every_loader_reports_the_include_chain_from_its_root(include_cycle, loader):
    with pytest.raises(SpecError) as err:
        loader(include_cycle)
    assert [(d.message, d.hint) for d in err.value.diagnostics] == [
        ("include cycle: `root.scmg` includes itself",
         "the chain is root.scmg -> part.scmg -> root.scmg; remove one of the includes")]
