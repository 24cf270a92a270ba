"""Zero-sum concurrent games with split coalitions (``benchmarks/verify.py --zero-sum``).

The family: ``tests/fixtures/csg/grid_crossing.prism`` (two robots crossing an N x N grid at
once, N^4 states) for growing N, with one property per objective kind — reachability, until,
bounded until, the dual G, reachability reward, total reward — each coalition against the other
robot. Prints per model the exploration time and each property's time and value with the
embedded engine, and PRISM-games' own time for the same model and property (its "Time for model
checking" line; its build time beside it) where ``prism-games`` is installed ("not installed"
otherwise), with the ratio ``pg/emb``. PRISM-games gets a copy of the model with ``N`` left
undefined: it refuses ``-const N=...`` for a constant the model defines (``const int N = 4;``).
The whole run takes about 3 minutes on this project's 2-core machine, most of it the 18 x 18 grid
(104,976 states).
"""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MODEL = REPO / "tests" / "fixtures" / "csg" / "grid_crossing.prism"
SIZES = (4, 8, 12, 18)
QUICK_SIZES = (4,)
#: The most one PRISM-games run (one size, all six properties) may take.
PRISM_GAMES_TIMEOUT_S = 600.0
PROPERTIES = {
    "reach": '<<b>> Pmax=? [ F "crash" ]',
    "until": '<<a>> Pmax=? [ !"crash" U "goalA" ]',
    "bounded": '<<a>> Pmax=? [ !"crash" U<={steps} "goalA" ]',  # steps = 2 N
    "safety (G, dual)": '<<a>> Pmax=? [ G !"crash" ]',
    "reward F": '<<a>> R{"timeA"}min=? [ F "goalA" ]',
    "reward C": '<<b>> R{"crashes"}max=? [ C ]',
}


def prism_games_times(n: int) -> dict[str, float | None] | str:
    """PRISM-games' own times for the same model and properties (one run of all of them, as a user
    would check the file), or why there are none (``timeout``, ``error``: the run goes on)."""
    from scmgc.diagnostics import SpecError
    from scmgc.engines import check_with_prism_games
    from scmgc.engines.prism_games import find_prism_games

    if find_prism_games() is None:
        return "not installed"
    texts = [t.replace("{steps}", str(2 * n)) for t in PROPERTIES.values()]
    with tempfile.TemporaryDirectory(prefix="scmgc-zero-sum-") as tmp:
        model = Path(tmp) / MODEL.name
        model.write_text(undefine_constant(MODEL.read_text(encoding="utf-8"), "N"), encoding="utf-8")
        try:
            result = check_with_prism_games(model, texts, {"N": str(n)}, timeout_s=PRISM_GAMES_TIMEOUT_S)
        except SpecError as error:
            return "timeout" if "ran past" in str(error) else "error"
    return times_by_kind(result, list(PROPERTIES))


def undefine_constant(model: str, name: str) -> str:
    r"""The PRISM model text with constant ``name``'s value dropped, so that ``-const`` sets it.

    >>> undefine_constant("const int N = 4;\nconst double slip = 0.2;\nformula atA = xa = N-1;", "N")
    'const int N;\nconst double slip = 0.2;\nformula atA = xa = N-1;'
    """
    text, count = re.subn(rf"^(\s*const\s+(?:int\s+|double\s+|bool\s+)?{re.escape(name)})\s*=[^;]*;", r"\1;", model,
                          flags=re.MULTILINE)
    if count != 1:
        raise ValueError(f"the model defines constant {name} {count} times, not once")
    return text


def times_by_kind(result, kinds: list[str]) -> dict[str, float | None]:
    """From an :class:`~scmgc.engines.result.EngineResult` of PRISM-games: each property's
    ``Time for model checking`` (None where it gave no value) by kind, and under ``"build"`` its
    ``Time for model construction`` — the times PRISM-games prints itself, so its JVM's start-up
    and the parsing are not charged to it; comparable with ``embedded_s`` (checking only) and
    ``explore_s`` (building)."""
    out: dict[str, float | None] = {"build": result.build_time_s}
    for kind, prop in zip(kinds, result.properties):
        out[kind] = None if prop.unsupported is not None else prop.time_s
    return out


def run(sizes=SIZES, echo=None, prism_games: bool = True) -> list[dict]:
    """Measure every size; ``echo(row)`` is called as each row is measured. Without
    ``prism_games`` its column reads ``skipped`` (``verify.py --no-prism-games``)."""
    from scmgc import models
    from scmgc.prism_import import parse_properties
    from scmgc.verify import explore
    from scmgc.verify.check import check_explored

    rows = []
    for n in sizes:
        game, _, _ = models.load_for_check(MODEL, None, {"N": str(n)})
        start = time.perf_counter()
        explored = explore(game)
        explore_s = time.perf_counter() - start
        external = prism_games_times(n) if prism_games else "skipped"
        for kind, template in PROPERTIES.items():
            text = template.replace("{steps}", str(2 * n))
            start = time.perf_counter()
            result, = check_explored(explored, parse_properties(text, game))
            rows.append({"model": f"grid-crossing-{n}", "states": explored.n_states,
                         "transitions": explored.n_transitions, "explore_s": explore_s, "kind": kind,
                         "property": text, "embedded_s": time.perf_counter() - start,
                         "value": result.value, "unsupported": result.unsupported,
                         "prism_games_s": external if isinstance(external, str) else external[kind],
                         "prism_games_build_s": None if isinstance(external, str) else external["build"]})
            if echo is not None:
                echo(rows[-1])
    return rows


def print_header() -> None:
    print(f"{'model':<18} {'states':>8} {'transitions':>11} {'explore_s':>9} {'property':<44} "
          f"{'embedded_s':>10} {'prism_games_s':>13} {'pg/emb':>7}  value", flush=True)


def print_row(r: dict) -> None:
    pg = r["prism_games_s"]
    pg_text = pg if isinstance(pg, str) else "-" if pg is None else f"{pg:.2f}"
    ratio = f"{pg / r['embedded_s']:.1f}x" if isinstance(pg, float) and r["embedded_s"] > 0 else "-"
    value = r["unsupported"] if r["value"] is None else f"{r['value']:.6g}"
    print(f"{r['model']:<18} {r['states']:>8} {r['transitions']:>11} {r['explore_s']:>9.2f} "
          f"{r['property']:<44} {r['embedded_s']:>10.3f} {pg_text:>13} {ratio:>7}  {value}", flush=True)
