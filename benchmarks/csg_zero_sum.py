"""Zero-sum concurrent games with split coalitions (``benchmarks/verify.py --zero-sum``).

The family: ``tests/fixtures/csg/grid_crossing.prism`` (two robots crossing an N x N grid at
once, N^4 states) for growing N, with one property per objective kind — reachability, until,
bounded until, the dual G, reachability reward, total reward — each coalition against the other
robot. Prints per model the exploration time and each property's time and value with the
embedded engine, and PRISM-games' time for the same model and property where ``prism-games``
is installed ("not installed" otherwise).
The whole run takes about 3 minutes on this project's 2-core machine, most of it the 18 x 18 grid
(104,976 states).
"""

from __future__ import annotations

import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MODEL = REPO / "tests" / "fixtures" / "csg" / "grid_crossing.prism"
SIZES = (4, 8, 12, 18)
QUICK_SIZES = (4,)
PROPERTIES = {
    "reach": '<<b>> Pmax=? [ F "crash" ]',
    "until": '<<a>> Pmax=? [ !"crash" U "goalA" ]',
    "bounded": '<<a>> Pmax=? [ !"crash" U<={steps} "goalA" ]',  # steps = 2 N
    "safety (G, dual)": '<<a>> Pmax=? [ G !"crash" ]',
    "reward F": '<<a>> R{"timeA"}min=? [ F "goalA" ]',
    "reward C": '<<b>> R{"crashes"}max=? [ C ]',
}


def prism_games_times(n: int) -> dict[str, float] | str:
    """PRISM-games' wall time per property on the same model (one run per property), or why not."""
    from scmgc.engines import check_with_engine
    from scmgc.engines.prism_games import find_prism_games

    if find_prism_games() is None:
        return "not installed"
    out = {}
    for kind, text in PROPERTIES.items():
        start = time.perf_counter()
        check_with_engine("prism-games", MODEL, [text.replace("{steps}", str(2 * n))], {"N": str(n)})
        out[kind] = time.perf_counter() - start
    return out


def run(sizes=SIZES, echo=None) -> list[dict]:
    """Measure every size; ``echo(row)`` is called as each row is measured."""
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
        external = prism_games_times(n)
        for kind, template in PROPERTIES.items():
            text = template.replace("{steps}", str(2 * n))
            start = time.perf_counter()
            result, = check_explored(explored, parse_properties(text, game))
            rows.append({"model": f"grid-crossing-{n}", "states": explored.n_states,
                         "transitions": explored.n_transitions, "explore_s": explore_s, "kind": kind,
                         "property": text, "embedded_s": time.perf_counter() - start,
                         "value": result.value, "unsupported": result.unsupported,
                         "prism_games_s": external if isinstance(external, str) else external[kind]})
            if echo is not None:
                echo(rows[-1])
    return rows


def print_header() -> None:
    print(f"{'model':<18} {'states':>8} {'transitions':>11} {'explore_s':>9} {'property':<44} "
          f"{'embedded_s':>10} {'prism_games_s':>13}  value", flush=True)


def print_row(r: dict) -> None:
    pg = r["prism_games_s"] if isinstance(r["prism_games_s"], str) else f"{r['prism_games_s']:.2f}"
    value = r["unsupported"] if r["value"] is None else f"{r['value']:.6g}"
    print(f"{r['model']:<18} {r['states']:>8} {r['transitions']:>11} {r['explore_s']:>9.2f} "
          f"{r['property']:<44} {r['embedded_s']:>10.3f} {pg:>13}  {value}", flush=True)
