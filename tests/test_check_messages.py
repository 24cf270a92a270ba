"""What `scmgc check` prints, as a reader expects it: values to the engine's precision, the
expected column of a PRISM properties file's RESULT annotations, witnesses only for violated
bounds, and English plurals."""

from __future__ import annotations

from pathlib import Path

from scmgc.pipeline import check_model

ROOT = Path(__file__).resolve().parent.parent

def test_a_prism_model_reports_its_result_annotations_as_expected_values() -> None:
    model = ROOT / "tests" / "fixtures" / "prism_models" / "loop.prism"
    report = check_model(model, defines={"k": "2"})
    assert [(r.text, r.expected, r.satisfied) for r in report.rows] == [
        ('Pmax=? [ F "goal" ]', 0.25, True),
        ('Pmin=? [ F "goal" ]', 0.0, True),
        ('Pmax=? [ F<=k "goal" ]', 1 / 6, True),
    ]
    assert abs(report.rows[0].value - 0.25) < 1e-9  # computed, not copied from the annotation
    assert report.table().splitlines()[2].split()[-4:-1] == ["0.25", "0.25", "yes"]
    # An annotation pinned to another constant value is no expectation.
    (unpinned,) = [r for r in check_model(model, defines={"k": "4"}).rows if "F<=k" in r.text]
    assert (unpinned.expected, unpinned.satisfied) == (None, None)


def test_a_witness_is_shown_for_a_violated_bound_only(tmp_path: Path, grid_spec) -> None:
    spec = tmp_path / "w.scmg"
    spec.write_text(grid_spec("robot r1 at (0, 0)\nrobot r2 at (1, 0)\n"
                               "safety s: <<r1, r2>> Pmax<=0 [F<=1 collision]\n"
                               "property q: <<r1, r2>> Pmax<=1 [F collision] expect false\n"), encoding="utf-8")
    report = check_model(spec)
    s, q = report.rows
    assert (s.value, s.satisfied, s.witness.length) == (False, False, 1)
    # q's bound holds (the robots need not collide); only its `expect false` fails: no path shows that.
    assert (q.value, q.satisfied, q.witness) == (True, False, None)
    assert "witness for s: a path of 1 step into a violating state" in report.table()
    assert "witness for q" not in report.table()
