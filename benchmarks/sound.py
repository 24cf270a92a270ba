"""Plain vs sound checking side by side (``benchmarks/verify.py --sound``).

For each model (the paper's csg with split coalitions, the rware-tiny-2ag mdp, PRISM-games'
case studies, the grid crossing of issue 20 at 256 and 104,976 states) and property: the time of
the plain embedded engine (its default convergence criterion), the time of ``--sound`` at the
default precision (1e-6 absolute) and at 1e-9, the ratio sound/plain, the plain value and the
sound interval (plain: the faster of two runs, one before and one after the sound ones); for the
mdp also Storm's sound mode (stormpy, soundness forced, precision 1e-6 absolute) on the explored
model written as DRN, where stormpy is installed. Exploration is measured once per model and not
included.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CASES = REPO / "tests" / "fixtures" / "prism_games_case_studies"
GRID = REPO / "tests" / "fixtures" / "csg" / "grid_crossing.prism"

#: (name, model, constants, model type for a spec, properties)
MODELS = [
    ("grid-crossing-4 slip 0.1", GRID, {"slip": "0.1"}, None,
     ['<<a>> Pmax=? [ !"crash" U "goalA" ]', '<<b>> Pmax=? [ F "crash" ]']),
    ("jamming4", CASES / "jamming4.prism", {"slots": "5"}, None, ['<<user>> Pmax=? [ F sent>=slots/2 ]']),
    ("robot_coordination2", CASES / "robot_coordination2.prism", {"l": "5", "q": "0.1"}, None,
     ['<<robot1>>Pmax=? [ !"crash" U "goal1" ]']),
    ("aloha_backoff2", CASES / "aloha_backoff2.prism", {"bcmax": "2", "D": "8", "q": "0.9"}, None,
     ['<<usr1>>Pmax=?[F (s1=3 & t<=D)]']),
    ("paper-listing csg", REPO / "specs" / "paper-listing.scmg", {}, "csg",
     ['<<player1>> Pmax=? [ F "reach_target" ]', '<<player1>> Pmin=? [ F collision ]']),
    ("rware-tiny-2ag mdp", REPO / "specs" / "rware-tiny-2ag.scmg", {}, "mdp",
     ['Pmax=? [ F "loaded_at_goal" ]', 'Pmin=? [ F "collision" ]']),
    ("grid-crossing-18 slip 0.1", GRID, {"N": "18", "slip": "0.1"}, None,
     ['<<a>> Pmax=? [ !"crash" U "goalA" ]', '<<b>> Pmax=? [ F "crash" ]']),
]
QUICK = MODELS[:3]
#: The grid crossing of issue 20's target (slip 0.1, --sound --precision 1e-9): N x N, N^4 states.
GRID_SIZES = (4, 6, 8, 10, 12, 18)
GRID_PROPERTIES = MODELS[0][4]


def selected(models: list, names: str | None) -> list:
    """The models whose name contains one of the comma-separated ``names`` (all without)."""
    wanted = [n.strip() for n in names.split(",")] if names else []
    return [m for m in models if not wanted or any(w in m[0] for w in wanted)]


def load(model: Path, constants: dict, model_type: str | None):
    from scmgc import models
    from scmgc.pipeline import derive

    game, _, _ = models.load_for_check(model, None, constants)
    return derive(game, model_type) if model_type else game


def timed(explored, prop, sound=None):
    from scmgc.verify.check import check_explored

    start = time.perf_counter()
    result, = check_explored(explored, [prop], sound=sound)
    return time.perf_counter() - start, result


def storm_sound_s(explored, text: str, drn_cache: dict) -> str:
    """Storm's sound check (``set_force_sound`` in stormpy 2.0's words: ``force_soundness``,
    precision 1e-6 absolute, as ours) of the explored mdp, read from the DRN that scmgc writes
    (``scmgc compile --target drn``): "check_s (value) [read_s]", only the check timed; or why not.
    Building the model from the emitted PRISM text instead had not finished after 27 minutes on
    rware-tiny-2ag's mdp. ``drn_cache`` keeps the model read for the next property of the model."""
    try:
        import stormpy
    except ImportError:
        return "no stormpy"
    from scmgc.engines.drn import write_drn
    from scmgc.engines.storm import sound_environment

    if drn_cache.get("explored") is not explored:
        with tempfile.TemporaryDirectory(prefix="scmgc-sound-") as tmp:
            path = Path(tmp) / "model.drn"
            start = time.perf_counter()
            with path.open("w", encoding="utf-8") as out:
                write_drn(explored, out)
            write_s = time.perf_counter() - start
            start = time.perf_counter()
            model = stormpy.build_model_from_drn(str(path))
            drn_cache.update(explored=explored, model=model, read_s=time.perf_counter() - start, write_s=write_s)
    model = drn_cache["model"]
    formula = text.split(">>", 1)[1].strip() if text.startswith("<<") else text
    try:
        prop = stormpy.parse_properties(formula)[0]
    except RuntimeError as error:  # a label no reachable state has is not in the DRN
        return f"storm: {str(error).splitlines()[0]}"
    start = time.perf_counter()
    result = stormpy.model_checking(model, prop, only_initial_states=True, environment=sound_environment(1e-6))
    elapsed = time.perf_counter() - start
    values = [result.get_value(s) for s in model.initial_states]
    shown = f"{values[0]:.9g}" if min(values) == max(values) else f"[{min(values):.9g}, {max(values):.9g}]"
    return (f"{elapsed:.3f} ({shown} over {len(values)} initial states) "
            f"[DRN written in {drn_cache['write_s']:.1f} s, read by Storm in {drn_cache['read_s']:.1f} s]")


def run(models=MODELS, echo=print) -> list[dict]:
    from scmgc.prism_import import parse_properties
    from scmgc.verify import explore
    from scmgc.verify.sound import Precision

    rows = []
    drn_cache: dict = {}
    for name, path, constants, model_type, texts in models:
        game = load(path, constants, model_type)
        start = time.perf_counter()
        explored = explore(game)
        explore_s = time.perf_counter() - start
        for text in texts:
            prop = parse_properties(text, game)[0]
            plain_s, plain = timed(explored, prop)
            sound_s, sound = timed(explored, prop, Precision(1e-6))
            tight_s, tight = timed(explored, prop, Precision(1e-9))
            # plain again, the faster of the two: the first check of a run also pays lazy imports
            # (scipy.optimize, ~0.7 s), which would flatter the ratio
            plain_s = min(plain_s, timed(explored, prop)[0])
            row = {"model": name, "states": explored.n_states, "explore_s": explore_s, "property": text,
                   "plain_s": plain_s, "plain_value": plain.value, "sound_s": sound_s, "sound_1e9_s": tight_s,
                   "interval": tight.interval, "unsupported": sound.unsupported or tight.unsupported,
                   "storm_sound_s": storm_sound_s(explored, text, drn_cache) if explored.model_type == "mdp" else "-"}
            rows.append(row)
            if echo is not None:
                echo(format_row(row))
    return rows


def header() -> str:
    return (f"{'model':<26} {'states':>7} {'property':<42} {'plain_s':>8} {'sound_s':>8} {'x':>5} "
            f"{'1e-9_s':>7}  {'plain value':<14} interval (1e-9)   storm sound_s")


def format_row(r: dict) -> str:
    ratio = f"{r['sound_s'] / r['plain_s']:.1f}" if r["plain_s"] > 0 else "-"
    interval = r["unsupported"] if r["interval"] is None else f"[{r['interval'][0]:.12g}, {r['interval'][1]:.12g}]"
    value = r["plain_value"]
    value = "-" if value is None else f"{value:.10g}" if isinstance(value, float) else str(value)  # a range: [lo, hi]
    return (f"{r['model']:<26} {r['states']:>7} {r['property']:<42} {r['plain_s']:>8.3f} {r['sound_s']:>8.3f} "
            f"{ratio:>5} {r['sound_1e9_s']:>7.3f}  {value:<14} {interval}   {r['storm_sound_s']}")


def grid_family(sizes=GRID_SIZES, precision: float = 1e-9, echo=print) -> list[dict]:
    """Issue 20's target: ``--sound --precision 1e-9`` on the N x N grid crossing (slip 0.1), wall
    and CPU seconds of each property (exploration timed apart), and the interval."""
    from scmgc.prism_import import parse_properties
    from scmgc.verify import explore
    from scmgc.verify.sound import Precision

    rows = []
    for n in sizes:
        game = load(GRID, {"N": str(n), "slip": "0.1"}, None)
        start, cpu = time.perf_counter(), time.process_time()
        explored = explore(game)
        explore_s, explore_cpu = time.perf_counter() - start, time.process_time() - cpu
        for text in GRID_PROPERTIES:
            prop = parse_properties(text, game)[0]
            cpu = time.process_time()
            wall, result = timed(explored, prop, Precision(precision))
            row = {"N": n, "states": explored.n_states, "explore_s": explore_s, "explore_cpu_s": explore_cpu,
                   "property": text, "precision": precision, "wall_s": wall, "cpu_s": time.process_time() - cpu,
                   "interval": result.interval, "unsupported": result.unsupported}
            rows.append(row)
            if echo is not None:
                interval = row["unsupported"] if row["interval"] is None else \
                    f"[{row['interval'][0]:.13g}, {row['interval'][1]:.13g}]"
                echo(f"{n:>3} {row['states']:>7} {explore_s:>9.2f} {text:<38} {precision:g} {wall:>8.2f} "
                     f"{row['cpu_s']:>8.2f}  {interval}")
    return rows
