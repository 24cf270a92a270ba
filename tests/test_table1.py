"""The paper's Table 1 on both bundled case-study specs, and the mdp target against Storm.

Table 1: P1 = <<player1, player2>> Pmax=? [F "reach_target"] = 1.0, P2 = Rmin=? [C] = 0.0,
P3 = Pmin=? [F "safe"] = 1.0. Before refinement S1 (a collision is reachable) is 1.0.
"""

from __future__ import annotations

import pytest

from scmgc.backends.prism import write_prism

pytestmark = pytest.mark.slow  # checks both case studies' csg and mdp: about 25 s (docs/testing.md)

TABLE_1 = {"P1": 1.0, "P2": 0.0, "P3": 1.0, "S1": 1.0}
#: States and transitions of each case study's csg (and, by construction, of its mdp).
SIZES = {"paper-listing": (54_450, 1_317_452), "paper-warehouse": (24_828, 278_364)}


@pytest.fixture(params=sorted(SIZES))
def case(request, case_studies):
    """(name, csg, mdp, check of the csg, check of the mdp): conftest's, shared with other modules."""
    name = request.param
    return (name, case_studies.game(name), case_studies.game(name, "mdp"),
            case_studies.checked(name), case_studies.checked(name, "mdp"))


def _values(result):
    return {r.property.name: r.value for r in result.results}


def test_table_1_on_the_csg_and_the_mdp(case):
    name, _, _, *results = case
    for result in results:
        assert (result.stats.states, result.stats.transitions) == SIZES[name]
        assert _values(result) == pytest.approx(TABLE_1, abs=1e-9)


def test_storm_agrees_on_the_mdp_target(case, tmp_path):
    pytest.importorskip("stormpy")
    from scmgc.engines import check_with_storm
    from scmgc.ir.printer import print_property

    name, _, mdp, _, checked_mdp = case
    model_path, _ = write_prism(mdp, tmp_path)
    storm = check_with_storm(model_path, [print_property(p) for p in mdp.properties])
    assert (storm.model.states, storm.model.transitions) == SIZES[name]
    checked = [p for p in storm.properties if p.unsupported is None]
    assert len(checked) == len(mdp.properties)
    embedded = _values(checked_mdp)
    assert {p.name: p.value for p in checked} == pytest.approx(embedded, abs=1e-6)
