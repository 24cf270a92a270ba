"""External engines: Storm through stormpy (when installed), PRISM-games' output parser, and
PRISM-games end to end (when installed)."""

from __future__ import annotations

import json
import math
import re
import sys
import time
from pathlib import Path

import pytest

from scmgc.diagnostics import SpecError
from scmgc.engines import (
    EngineModelStats,
    check_with_engine,
    check_with_prism_games,
    check_with_storm,
    find_prism_games,
    parse_prism_games_output,
    split_properties,
)
from scmgc.engines.prism_games import parse_value
from scmgc.engines.storm import STORM_MISSING

FIXTURES = Path(__file__).resolve().parent / "fixtures"
ENGINE_FIXTURES = FIXTURES / "engines"
PRISM_GAMES_OUTPUT = FIXTURES / "prism_games_output"
REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "prism-games-tests"
MDP_REWARDS = REFERENCE / "smgs" / "rewards" / "mdp_rewards.nm"
if not REFERENCE.is_dir():  # the cases below are read from it at collection; CI has a copy
    pytest.fail(f"{REFERENCE} not found: copy shared/ (PRISM-games reference data) beside the clone, "
                "see docs/testing.md", pytrace=False)

ROBOT = ENGINE_FIXTURES / "robot_choice.nm"
TURNS = ENGINE_FIXTURES / "turns.smg"
PENNIES = ENGINE_FIXTURES / "matching_pennies.csg"
ROBOT_CONSTANTS = {"q": "0.8", "k": "1"}


def annotated_properties(props_path: Path) -> list[tuple[str, float | bool]]:
    """(property, expected) for each property under a plain ``// RESULT: v`` comment.

    A RESULT comment above a commented-out property belongs to that property and is dropped.
    """
    cases: list[tuple[str, float | bool]] = []
    pending: float | bool | None = None
    for line in props_path.read_text(encoding="utf-8").splitlines():
        stripped = line.strip()
        if match := re.fullmatch(r"//\s*RESULT:\s*(\S+)", stripped):
            pending = parse_value(match.group(1))
        elif stripped.startswith("//"):
            pending = None
        elif stripped:
            if pending is not None:
                cases.extend((prop, pending) for prop in split_properties(stripped))
            pending = None
    return cases


def recorded_output(path: Path) -> str:
    """A recorded transcript without our provenance lines (``## ...``)."""
    return "\n".join(line for line in path.read_text(encoding="utf-8").splitlines() if not line.startswith("## "))


# --- Storm ---------------------------------------------------------------------------------------

REFERENCE_CASES = annotated_properties(Path(f"{MDP_REWARDS}.props"))


@pytest.fixture(scope="module")
def mdp_rewards_result():
    pytest.importorskip("stormpy")
    return check_with_storm(MDP_REWARDS, [prop for prop, _ in REFERENCE_CASES])


def test_reference_cases_were_read():
    # 24 annotated properties; the 4 commented out (C without bound) must not shift the pairing.
    assert len(REFERENCE_CASES) == 24
    assert REFERENCE_CASES[4] == ('R{"a"}max=? [ I=0 ]', 2.0)


@pytest.mark.parametrize("index", range(len(REFERENCE_CASES)), ids=[p for p, _ in REFERENCE_CASES])
def test_storm_matches_prism_games_reference(mdp_rewards_result, index):
    # mdp_rewards.nm is a one-player smg: Storm checks it as the MDP it is.
    prop, expected = REFERENCE_CASES[index]
    result = mdp_rewards_result.properties[index]
    assert result.text == prop
    assert result.unsupported is None
    assert result.value == pytest.approx(expected, abs=1e-6)


def test_storm_reference_model_size(mdp_rewards_result):
    assert mdp_rewards_result.model == EngineModelStats(states=4, transitions=10, choices=7, model_type="smg")


REFERENCE_PROPS = sorted(REFERENCE.rglob("*.props"))


def reference_constants(model: Path) -> dict[str, str] | None:
    """The constants of the first run in a reference test's ``.args`` file, if single values."""
    for args in (Path(f"{model}.args"), Path(f"{model}.props.args")):
        if args.exists() and (match := re.search(r"-const (\S+)", args.read_text().splitlines()[0])):
            if ":" not in match.group(1):  # a range, e.g. k=0:10, is an experiment
                return dict(item.split("=") for item in match.group(1).split(","))
    return None


@pytest.mark.parametrize("props", REFERENCE_PROPS, ids=[p.relative_to(REFERENCE).as_posix() for p in REFERENCE_PROPS])
def test_storm_never_contradicts_the_reference(props):
    """Over every PRISM-games test, each value Storm gives equals the RESULT annotation."""
    pytest.importorskip("stormpy")
    model = props.with_suffix("")
    cases = annotated_properties(props)
    declarations = [item for item in split_properties(props.read_text()) if item.startswith("const")]
    result = check_with_storm(model, declarations + [prop for prop, _ in cases], reference_constants(model))
    for checked, (prop, expected) in zip(result.properties, cases):
        if checked.value is None:
            assert checked.unsupported, prop
        elif isinstance(expected, bool):
            assert checked.value is expected, prop
        else:
            assert checked.value == pytest.approx(expected, abs=1e-5), prop


# Hand-derived values for robot_choice.nm with q = 0.8, k = 1 (derivations in the fixture).
ROBOT_CASES = [
    ('Pmax=? [ F "goal" ]', 0.9),
    ('Pmin=? [ F "goal" ]', 8 / 9),
    ('Pmax=? [ F "crash" ]', 1 / 9),
    ('Pmin=? [ F "crash" ]', 0.1),
    ('R{"time"}min=? [ F "end" ]', 1.0),
    ('R{"time"}max=? [ F "end" ]', 22 / 9),
    ('R{"time"}min=? [ F "goal" ]', math.inf),
    ('P>=0.85 [ F "goal" ]', True),
    ('P>=0.9 [ F "goal" ]', False),
    ('Pmin=? [ F<=k "goal" ]', 0.8),
    ('Pmax=? [ F<=k "goal" ]', 0.9),
    # An MDP has no players: the coalition is every choice, so it is dropped ...
    ('<<robot1, robot2>> Pmax=? [ F "goal" ]', 0.9),
    # ... and its bound asks for some joint strategy (Pmax 0.9), not for every one (Pmin 8/9).
    ('<<robot1, robot2>> P>=0.895 [ F "goal" ]', True),
    ('P>=0.895 [ F "goal" ]', False),
    ('<<robot1, robot2>> P<=0.105 [ F "crash" ]', True),
    ('P<=0.105 [ F "crash" ]', False),
]


@pytest.fixture(scope="module")
def robot_result():
    pytest.importorskip("stormpy")
    return check_with_storm(ROBOT, ["const int k", *(p for p, _ in ROBOT_CASES)], ROBOT_CONSTANTS)


@pytest.mark.parametrize("index", range(len(ROBOT_CASES)), ids=[p for p, _ in ROBOT_CASES])
def test_storm_hand_mdp_values(robot_result, index):
    prop, expected = ROBOT_CASES[index]
    result = robot_result.properties[index]
    assert (result.text, result.unsupported) == (prop, None)
    if isinstance(expected, bool):
        assert result.value is expected
    else:
        assert result.value == pytest.approx(expected, rel=1e-5)


def test_storm_hand_mdp_size(robot_result):
    assert robot_result.model == EngineModelStats(states=4, transitions=8, choices=5, model_type="mdp")
    assert robot_result.engine == "storm"


def test_storm_names_and_empty_coalition():
    pytest.importorskip("stormpy")
    result = check_with_storm(ROBOT, ['"reach": <<r>> Pmax=? [ F "goal" ]', '<<>> Pmax=? [ F "goal" ]'], {"q": "0.8"})
    named, empty = result.properties
    assert (named.name, named.value) == ("reach", pytest.approx(0.9))
    assert empty.value is None and "empty coalition" in empty.unsupported


def test_storm_constant_value_changes_the_result():
    pytest.importorskip("stormpy")
    result = check_with_storm(ROBOT, ['Pmin=? [ F "goal" ]'], {"q": "0.6"})
    assert result.properties[0].value == pytest.approx(2 * 0.6 / 1.6, rel=1e-5)


@pytest.mark.parametrize(
    "properties, constants, message",
    [
        (['Pmax=? [ F "goal" ]'], None, "constants without a value: q"),
        (['Pmax=? [ F "goal" ]'], {"q": "0.8", "qq": "1"}, "unknown constant `qq`"),
        (['Pmax=? [ F "gaol" ]'], {"q": "0.8"}, 'unknown label "gaol"'),
    ],
)
def test_storm_bad_input_is_a_spec_error(properties, constants, message):
    pytest.importorskip("stormpy")
    with pytest.raises(SpecError) as error:
        check_with_storm(ROBOT, properties, constants)
    assert message in str(error.value)


def test_storm_unknown_label_hint():
    pytest.importorskip("stormpy")
    with pytest.raises(SpecError) as error:
        check_with_storm(ROBOT, ['Pmax=? [ F "gaol" ]'], {"q": "0.8"})
    assert error.value.diagnostics[0].hint == "did you mean `goal`?"


def test_storm_smg_checks_only_what_is_an_mdp():
    pytest.importorskip("stormpy")
    result = check_with_storm(TURNS, [
        '<<robot>> Pmax=? [ F "done" ]',
        '<<robot, env>> Pmax=? [ F "done" ]',
        '<<1,2>> Pmin=? [ F "done" ]',
        'Pmax=? [ F "done" ]',
    ])
    assert result.model == EngineModelStats(states=6, transitions=11, choices=9, model_type="smg")
    against, together, together_min, no_coalition = result.properties
    assert against.value is None and "player env plays against the coalition" in against.unsupported
    assert (together.value, together.unsupported) == (pytest.approx(1.0), None)
    assert (together_min.value, together_min.unsupported) == (pytest.approx(0.0), None)
    assert no_coalition.value is None and "no coalition on a game of 2 players" in no_coalition.unsupported


def test_storm_smg_unknown_player():
    pytest.importorskip("stormpy")
    with pytest.raises(SpecError) as error:
        check_with_storm(TURNS, ['<<robot, ghost>> Pmax=? [ F "done" ]'])
    assert "unknown player `ghost`" in str(error.value)


def test_storm_csg_is_unsupported_without_touching_storm():
    result = check_with_engine("storm", PENNIES, ['<<p1>> Pmax=? [ F "p1_wins" ]', '<<p2>> Pmax=? [ F !"p1_wins" ]'])
    assert result.model is None
    assert [p.value for p in result.properties] == [None, None]
    assert all("Storm cannot read csg models" in p.unsupported for p in result.properties)


def test_storm_missing_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "stormpy", None)  # makes `import stormpy` raise ImportError
    with pytest.raises(SpecError) as error:
        check_with_storm(ROBOT, ['Pmax=? [ F "goal" ]'], {"q": "0.8"})
    assert str(error.value) == f"error: {STORM_MISSING}"


def test_result_json_is_strict_json(robot_result):
    payload = robot_result.to_json()
    text = json.dumps(payload, allow_nan=False)
    assert payload["model"] == {"states": 4, "transitions": 8, "choices": 5, "type": "mdp"}
    assert json.loads(text)["properties"][6]["value"] == "Infinity"


# --- PRISM-games output parser -------------------------------------------------------------------

#: transcript -> (model stats, [(property as printed, value, words of the `unsupported` reason)]).
TRANSCRIPTS = {
    "dtmc_leader3_2.txt": (
        EngineModelStats(26, 33, None, "dtmc"),
        [
            ('P=? [ F "elected" ]', 1.0, None),
            ('P=? [ F<=(L*(N+1)) "elected" ]', 0.984375, None),
            ('R{"num_rounds"}=? [ F "elected" ]', None, "printed no result"),
        ],
    ),
    "dtmc_brp.txt": (
        EngineModelStats(116, 147, None, "dtmc"),
        [
            ("P=? [ true U srep=1&rrep=3&recv ]", 0.0, None),
            ("P=? [ true U srep=3&!(rrep=3)&recv ]", 0.0, None),
            ("P=? [ true U s=5 ]", 1.5772293325415632e-6, None),
            ("P=? [ true U s=5&srep=2 ]", 7.886142909415634e-7, None),
            ("P=? [ true U s=5&srep=1&i>8 ]", 0.0, None),
            ("P=? [ true U !(srep=0)&!recv ]", 1.6000000000000003e-7, None),
            ('R=? [ F "deadlock" ]', None, "printed no result"),
        ],
    ),
    "csg_rock_paper_scissors.txt": (
        EngineModelStats(4, 36, 36, "csg"),
        [
            ("<<p1>>P>=1 [ G !(win=2) ]", None, "failed: java.lang.NullPointerException"),
            ("!<<p1>>P>=1 [ !(true U !(win=2)) ]", None, "printed no result"),
        ],
    ),
}


@pytest.mark.parametrize("name", sorted(TRANSCRIPTS))
def test_prism_games_output_parser(name):
    stats, expected = TRANSCRIPTS[name]
    result = parse_prism_games_output(recorded_output(PRISM_GAMES_OUTPUT / name))
    assert result.engine == "prism-games"
    assert result.model == stats
    assert [p.text for p in result.properties] == [text for text, _, _ in expected]
    for prop, (_, value, reason) in zip(result.properties, expected):
        assert prop.value == value
        assert (prop.unsupported is None) if reason is None else (reason in prop.unsupported)


REAL_LOGS = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "prism-games-logs"

#: real PRISM-games 3.2.5 output -> (model stats, values, build time). The symbolic engine (the
#: default for an mdp) prints no `Choices:` line; results carry error estimates or "(exact ...)".
REAL_OUTPUT = {
    "robot_choice.log": (EngineModelStats(4, 8, None, "mdp"),
                         [0.9, 0.8888888, 0.11111099999999997, 0.1, 1.0, 2.444444, math.inf], 0.126),
    "robot_choice_explicit.log": (EngineModelStats(4, 8, 5, "mdp"),
                                  [0.9, 0.8888888, 0.11111099999999997, 0.1, 1.0, 2.444444, math.inf], 0.257),
    "turns.log": (EngineModelStats(6, 11, 9, "smg"), [0.0, 1.0], 0.055),
    "matching_pennies.log": (EngineModelStats(3, 12, 12, "csg"), [0.5], 0.093),
    "paper_listing.log": (EngineModelStats(54450, 1317452, 1317452, "csg"), [1.0, 0.0, 1.0, 1.0], 28.018),
}


@pytest.mark.usefixtures("shared_reference")
@pytest.mark.parametrize("name", sorted(REAL_OUTPUT))
def test_prism_games_real_output(name):
    stats, values, build_time = REAL_OUTPUT[name]
    result = parse_prism_games_output((REAL_LOGS / name).read_text(encoding="utf-8"))
    assert result.model == stats
    assert [p.value for p in result.properties] == values
    assert [p.unsupported for p in result.properties] == [None] * len(values)
    assert result.build_time_s == build_time
    listed = [line.split(" ", 1)[1] for line in (REAL_LOGS / name).read_text().splitlines()
              if re.match(r"^\(\d+\) ", line)]
    assert [p.text for p in result.properties] == listed


def test_prism_games_times_are_read():
    result = parse_prism_games_output(recorded_output(PRISM_GAMES_OUTPUT / "dtmc_leader3_2.txt"))
    assert result.build_time_s == 0.011
    assert [p.time_s for p in result.properties] == [0.003, 0.01, 0.0]


def test_prism_games_error_is_a_spec_error():
    with pytest.raises(SpecError) as error:
        parse_prism_games_output(recorded_output(PRISM_GAMES_OUTPUT / "error_accuracy.txt"))
    assert str(error.value) == "error: PRISM-games: Accuracy of value 1.0 is not enough to compare to bound 1.0."


# --- PRISM-games executable ----------------------------------------------------------------------


def test_prism_games_env_variable_is_honoured(monkeypatch, tmp_path):
    executable = tmp_path / "bin" / "prism"
    executable.parent.mkdir()
    executable.write_text("#!/bin/sh\n")
    executable.chmod(0o755)
    monkeypatch.setenv("PRISM_GAMES", str(tmp_path))
    assert find_prism_games() == executable
    monkeypatch.setenv("PRISM_GAMES", str(tmp_path / "missing"))
    assert find_prism_games() is None
    with pytest.raises(SpecError) as error:
        check_with_prism_games(ROBOT, ['Pmax=? [ F "goal" ]'])
    assert "is not an executable" in str(error.value)
    assert "prismmodelchecker.org/games" in error.value.diagnostics[0].hint


def test_prism_games_timeout_stops_the_whole_process_group(tmp_path):
    # Like PRISM-games' launcher, a shell script whose child (here `sleep`, there the JVM) holds
    # the output pipe: unless the group is killed, reading the output waits for the child.
    launcher = tmp_path / "prism"
    launcher.write_text("#!/bin/sh\nsleep 30\n")
    launcher.chmod(0o755)
    start = time.perf_counter()
    with pytest.raises(SpecError) as error:
        check_with_prism_games(ROBOT, ['Pmax=? [ F "goal" ]'], timeout_s=0.5, executable=launcher)
    assert time.perf_counter() - start < 10
    assert "ran past 0.5 s" in str(error.value)


@pytest.mark.skipif(find_prism_games() is None, reason="PRISM-games is not installed")
@pytest.mark.external
def test_prism_games_end_to_end():
    robot = check_with_prism_games(ROBOT, ["const int k", *(p for p, _ in ROBOT_CASES[:7])], ROBOT_CONSTANTS,
                                   timeout_s=120)
    # an mdp goes to PRISM's default (symbolic) engine, which prints no `Choices:` line
    assert (robot.model.states, robot.model.transitions, robot.model.choices) == (4, 8, None)
    for result, (_, expected) in zip(robot.properties, ROBOT_CASES):
        assert result.value == pytest.approx(expected, rel=1e-5)
    # The env always pushes x back from 1, so the robot alone cannot reach x=2; together they can.
    turns = check_with_prism_games(TURNS, ['<<robot>> Pmax=? [ F "done" ]', '<<robot, env>> Pmax=? [ F "done" ]'],
                                   timeout_s=120)
    assert turns.model.states == 6
    assert [p.value for p in turns.properties] == [pytest.approx(0.0), pytest.approx(1.0)]
    pennies = check_with_prism_games(PENNIES, ['<<p1>> Pmax=? [ X "p1_wins" ]'], timeout_s=120)
    assert pennies.properties[0].value == pytest.approx(0.5, abs=1e-6)


def test_storm_smg_it_cannot_parse_is_unsupported():
    pytest.importorskip("stormpy")
    model = REFERENCE / "smgs" / "rewards" / "r0test.prism"
    # PRISM-games accepts a player that owns nothing (`player player2 endplayer`); Storm does not.
    result = check_with_storm(model, ['<<1>> R{"r0"}max=? [F0 m=2]'])
    assert result.model is None
    assert "Storm cannot parse this smg" in result.properties[0].unsupported


def test_storm_broken_mdp_is_a_spec_error(tmp_path):
    pytest.importorskip("stormpy")
    model = tmp_path / "broken.nm"
    model.write_text("mdp\nmodule m\n  s : [0..1] init 0;\n  [] s=0 -> (s'=1)\nendmodule\n")
    with pytest.raises(SpecError) as error:
        check_with_storm(model, ["Pmax=? [ F s=1 ]"])
    assert "Storm cannot parse" in str(error.value) and "broken.nm" in str(error.value)


# --- one property at a time, and the whole model -----------------------------------------------

# From s=0 a coin goes to s=1 (the target) or stays; s=1 leads on to s=2 and s=3. Built for the
# single formula `F "one"`, Storm made s=1 absorbing and reported 2 states; the model has 4.
TARGET_WITH_SUCCESSORS = """mdp
module m
  s : [0..3];
  [] s=0 -> 0.5:(s'=1) + 0.5:(s'=0);
  [] s=1 -> (s'=2);
  [] s=2 -> (s'=3);
  [] s=3 -> true;
endmodule
label "one" = s=1;
rewards "steps" true : 1; endrewards
rewards "visits" s=1 : 1; endrewards
"""


def test_storm_builds_every_reachable_state(tmp_path):
    pytest.importorskip("stormpy")
    from scmgc.prism_import import parse_model
    from scmgc.verify import explore

    path = tmp_path / "target.nm"
    path.write_text(TARGET_WITH_SUCCESSORS)
    result = check_with_storm(path, ['Pmax=? [ F "one" ]'])
    assert result.model.states == explore(parse_model(TARGET_WITH_SUCCESSORS, "target.nm")).n_states == 4
    assert result.properties[0].value == pytest.approx(1.0)


def test_storm_rejected_property_alone_is_unsupported(tmp_path):
    pytest.importorskip("stormpy")
    path = tmp_path / "target.nm"
    path.write_text(TARGET_WITH_SUCCESSORS)
    # no reward name with two structures: Storm rejects that one; the others are still answered
    result = check_with_storm(path, ['Rmin=? [ F "one" ]', 'Pmax=? [ F s=3 ]', 'R{"steps"}min=? [ F s=3 ]'])
    first, second, third = result.properties
    assert first.value is None and "ambiguous" in first.unsupported
    assert second.value == pytest.approx(1.0)
    assert third.value == pytest.approx(4.0)  # 2 expected steps to s=1, then 2 more
    assert result.model.states == 4


SPLIT_COALITION_SPEC = '''scmg split
kinematics absolute
cost collision limit 0
label any_at_goal = any r: at(r, goal)
layout small = """
  ...
  .g.
"""
robot r1 at (0, 0)
robot r2 at (2, 1) facing left
property together: <<r1, r2>> Pmax=? [F any_at_goal]
property alone: <<r1>> Pmax=? [F any_at_goal]
'''


def test_storm_lists_what_the_mdp_target_cannot_express(tmp_path):
    pytest.importorskip("stormpy")
    from scmgc.pipeline import check_model

    spec = tmp_path / "split.scmg"
    spec.write_text(SPLIT_COALITION_SPEC)
    report = check_model(spec, engine="storm")
    rows = {r.text.split(":")[0].strip('"'): r for r in report.rows}
    assert report.rows[0].name == "together" and report.rows[0].value == pytest.approx(1.0)
    assert rows["alone"].value is None
    assert "to-mdp target cannot express it" in rows["alone"].unsupported and "<<r1>>" in rows["alone"].text


@pytest.mark.usefixtures("shared_reference")
def test_prism_games_property_it_rejects_is_checked_alone(tmp_path):
    """PRISM-games stops at a properties file with one property it cannot read; the adapter then
    checks them one at a time. A stand-in launcher replays the real matching-pennies log for a
    file without `<<>>` and fails like a properties-file error otherwise (that message is ours)."""
    real_log = REAL_LOGS / "matching_pennies.log"
    launcher = tmp_path / "prism"
    launcher.write_text(
        "#!/bin/sh\n"
        "if grep -q '<<>>' \"$2\"; then\n"
        "  printf 'Parsing PRISM model file \"%s\"...\\n\\nParsing properties file \"%s\"...\\n\\n"
        "Error: no coalition given (stand-in message).\\n' \"$1\" \"$2\"; exit 1\n"
        "fi\n"
        f"cat '{real_log}'\n")
    launcher.chmod(0o755)
    result = check_with_prism_games(PENNIES, ['<<>> Pmax=? [ X "p1_wins" ]', '<<p1>> Pmax=? [ X "p1_wins" ]'],
                                    executable=launcher, timeout_s=30)
    rejected, answered = result.properties
    assert rejected.value is None and "no coalition given" in rejected.unsupported
    assert answered.value == 0.5 and answered.unsupported is None
    assert result.model == EngineModelStats(3, 12, 12, "csg")
