"""Snapshots a hostile or careless user writes: through the real `scmgc check --init` and
`scmgc shield --init`, each is refused with exit 2 and a one-line error naming the file and the
key (no traceback, nothing written); given to the envs' ``reset(options={"state": ...})``, each
is a SpecError naming the key, never a raw ValueError/TypeError nor a silently rounded value."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.diagnostics import SpecError
from scmgc.envs import make_env

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "specs" / "paper-warehouse.scmg"  # r1, r2; absolute kinematics; 32 shelves; loads 0..1
TINY = ROOT / "specs" / "rware-tiny-2ag.scmg"  # heading kinematics


def _cli(tmp_path: Path, text: str | bytes, *command: str) -> tuple[int, str, Path]:
    snap = tmp_path / "snap.json"
    snap.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    result = CliRunner().invoke(main, [*command, str(PAPER), "--init", str(snap)])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result.exit_code, result.stderr, snap


CHECK_CASES = [
    ('{"robots": {"r1": {"carrying": 1.5}}}', "`robots.r1.carrying` is null or the index of the carried shelf "
                                              "(an integer >= 0), not 1.5"),
    ('{"robots": {"r1": {"carrying": true}}}', "`robots.r1.carrying` is null or the index of the carried shelf "
                                               "(an integer >= 0), not true"),
    ('{"robots": {"r1": {"carrying": 99}}}', "snapshot key `robots.r1.carrying`: shelf 99 does not exist; "
                                             "the layout has 32 shelves"),
    ('{"robots": {"r1": {"carrying": "3"}}}', 'carried shelf (an integer >= 0), not "3"'),
    ('{"robots": {"r1": {"load": 99}}}', "snapshot key `robots.r1.load`: 99 is outside the range [0..1] of `r1_load`"),
    ('{"robots": {"r1": {"load": 0.5}}}', "snapshot key `robots.r1.load`: `r1_load` is an integer variable in "
                                          "[0..1], not 0.5"),
    ('{"robots": {"r1": {"load": true}}}', "`r1_load` is an integer variable in [0..1], not true"),
    ('{"robots": {"r1": {"x": 1e999}}}', "snapshot key `robots.r1.x`: `r1_x` is an integer variable in [0..9], not inf"),
    ('{"robots": {"r1": {"x": NaN}}}', "`r1_x` is an integer variable in [0..9], not nan"),
    ('{"robots": {"r1": {"y": -1}}}', "snapshot key `robots.r1.y`: -1 is outside the range"),
    ('{"robots": {"r1": {"heading": 3}}}', "unknown heading 3 of robot `r1` (`robots.r1.heading`)"),
    ('{"robots": {"r1": {"heading": "north"}}}', "unknown heading `north` of robot `r1`"),
    ('{"robots": {"r9": {"x": 1}}}', "snapshot key `robots.r9`: `r9` is not a robot of the spec (robots: r1, r2)"),
    ('{"robots": {"r1": [4, 9]}}', "`robots.r1` must map attributes (x, y, load, heading, carrying) to values"),
    ('{"robots": [1, 2]}', "`robots` must map robot names to their attributes, not [1, 2]"),
    ('{"variables": [1]}', "`variables` must map model variable names to values, not [1]"),
    ('{"variables": {"swap_r1_r2": 3}}', "snapshot key `variables.swap_r1_r2`: `swap_r1_r2` is a boolean variable, not 3"),
    ('{"step": -1, "robots": {}}', "`step` must be a non-negative integer, not -1"),
    ('{"requests": "all"}', '`requests` must list shelf indices (non-negative integers), not "all"'),
    ('{"shelves": [[1, 1], [2]]}', "`shelves` must list [x, y] cells of integers"),
    ('{"robots": {"r1": {"x": 1}, "r1": {"x": 2}}}', 'snapshot gives the key "r1" twice in one object'),
    ('{"robots": {"r1": {"x": [' + ", ".join(["1"] * 100_000) + "]}}}", "not [1, 1, 1, 1, ...]"),
    ("[" * 100_000 + "]" * 100_000, "snapshot nests too deep to be a snapshot"),
    (b"\xff\xfe{}", "snapshot is not UTF-8 text (byte 0)"),
    ('{"robots": ', "snapshot is not valid JSON"),
    ("[]", 'a snapshot is an object with keys "robots" and/or "variables"'),
]


@pytest.mark.parametrize("text, expected", CHECK_CASES, ids=[f"case{i}" for i in range(len(CHECK_CASES))])
def test_check_refuses_a_hostile_snapshot_naming_file_and_key(tmp_path, text, expected):
    code, err, snap = _cli(tmp_path, text, "check", "--horizon", "1")
    assert code == 2, err
    first = err.splitlines()[0]
    assert first.startswith(f"error: {snap}") and expected in first, err
    assert len(first.replace(str(snap), "S")) < 300  # bounded (the path aside)
    assert snap.read_bytes() == (text if isinstance(text, bytes) else text.encode("utf-8"))


def test_shield_checks_the_snapshot_as_check_does(tmp_path):
    out = tmp_path / "shield.npz"
    snap = tmp_path / "snap.json"
    snap.write_text('{"robots": {"r1": {"x": 4, "y": 9, "carrying": 40}, "r2": {"x": 5, "y": 9, "load": 2}}}')
    result = CliRunner().invoke(main, ["shield", str(PAPER), "--init", str(snap), "--horizon", "2", "-o", str(out)])
    assert result.exit_code == 2
    assert result.stderr.splitlines()[0] == (f"error: {snap}: snapshot key `robots.r1.carrying`: shelf 40 does not "
                                             f"exist; the layout has 32 shelves")
    assert f"error: {snap}: snapshot key `robots.r2.load`: 2 is outside the range [0..1] of `r2_load`" in result.stderr
    assert not out.exists()


def test_an_oversized_snapshot_is_refused_unread(tmp_path):
    code, err, snap = _cli(tmp_path, '{"robots": {}}' + " " * 1_000_001, "check")
    assert code == 2
    assert err.splitlines()[0] == (f"error: {snap}: snapshot is 1,000,015 bytes; scmgc reads snapshots of at most "
                                   f"1,000,000 bytes")


MODEL_ENV_CASES = [
    ({"r1_x": 1.5}, "snapshot key `variables.r1_x`: `r1_x` is an integer variable in [0..9], not 1.5"),
    ({"r1_x": "3"}, 'snapshot key `variables.r1_x`: `r1_x` is an integer variable in [0..9], not "3"'),
    ({"r1_load": True}, "`r1_load` is an integer variable in [0..1], not true"),
    ({"swap_r1_r2": 2}, "snapshot key `variables.swap_r1_r2`: `swap_r1_r2` is a boolean variable, not 2"),
    ({"swap_r1_r2": None}, "`swap_r1_r2` is a boolean variable, not null"),
    ({"r2_y": 99}, "snapshot gives `r2_y` the value 99, outside its range [0..10]"),
]
VALID_MODEL_STATE = {"r1_x": 1, "r1_y": 2, "r1_load": 0, "r2_x": 8, "r2_y": 2, "r2_load": 0, "swap_r1_r2": False}


@pytest.mark.parametrize("edit, expected", MODEL_ENV_CASES, ids=[f"case{i}" for i in range(len(MODEL_ENV_CASES))])
def test_the_model_env_refuses_a_hostile_snapshot_naming_the_variable(edit, expected):
    env = make_env(PAPER, kind="model")
    with pytest.raises(SpecError) as info:
        env.reset(options={"state": {"step": 0, "variables": {**VALID_MODEL_STATE, **edit}}})
    assert expected in str(info.value)


@pytest.mark.parametrize("step", [-1, 1.5, "3", True, 10**6])
def test_the_model_env_refuses_a_step_outside_the_episode(step):
    env = make_env(PAPER, kind="model", max_steps=500)
    with pytest.raises(SpecError, match=r"snapshot key `step`: .* is not an integer in 0\.\.500 \(max_steps\)"):
        env.reset(options={"state": {"step": step, "variables": VALID_MODEL_STATE}})


def test_the_model_env_reports_every_mistake_at_once():
    env = make_env(PAPER, kind="model")
    with pytest.raises(SpecError) as info:
        env.reset(options={"state": {"step": 0, "variables": {**VALID_MODEL_STATE, "r1_x": 1.5, "swap_r1_r2": 7}}})
    assert [d.message.split(":")[0] for d in info.value.diagnostics] == [
        "snapshot key `variables.r1_x`", "snapshot key `variables.swap_r1_r2`"]


def _warehouse_snapshot(spec: Path) -> tuple:
    env = make_env(spec, "warehouse")
    env.reset(seed=0)
    return env, env.snapshot()


def _robot(snap: dict, name: str, **attrs) -> dict:
    return {**snap, "robots": {**snap["robots"], name: {**snap["robots"][name], **attrs}}}


WAREHOUSE_CASES = [
    (TINY, {"carrying": 1.5}, "`robots.r1.carrying` is 1.5: robot `r1` carries null or a shelf index in 0.."),
    (TINY, {"carrying": True}, "`robots.r1.carrying` is true: robot `r1` carries null or a shelf index"),
    (TINY, {"carrying": 99}, "`robots.r1.carrying` is 99: robot `r1` carries null or a shelf index"),
    (TINY, {"load": 99}, "`robots.r1.load` is 99: robot `r1` carries 0..1 shelves (its capacity)"),
    (TINY, {"load": "x"}, '`robots.r1.load` is "x": robot `r1` carries 0..1 shelves'),
    (TINY, {"load": 0.5}, "`robots.r1.load` is 0.5"),
    (TINY, {"heading": ["up"]}, 'robot `r1` has heading ["up"] (`robots.r1.heading`)'),
    (TINY, {"x": True}, "robot `r1` must be [x, y] with integers, not [true, "),
    (PAPER, {"load": -1}, "`robots.r1.load` is -1: robot `r1` carries 0..1 shelves (its capacity)"),
]


@pytest.mark.parametrize("spec, attrs, expected", WAREHOUSE_CASES, ids=[f"case{i}" for i in range(len(WAREHOUSE_CASES))])
def test_the_warehouse_env_refuses_a_hostile_snapshot_naming_the_key(spec, attrs, expected):
    env, snap = _warehouse_snapshot(spec)
    with pytest.raises(SpecError) as info:
        env.reset(options={"state": _robot(snap, "r1", **attrs)})
    assert expected in str(info.value)
    assert str(info.value).startswith("error: snapshot: ")


def test_the_warehouse_env_reports_every_mistake_at_once():
    env, snap = _warehouse_snapshot(TINY)
    bad = _robot(_robot(snap, "r1", load=5), "r2", carrying=-3)
    with pytest.raises(SpecError) as info:
        env.reset(options={"state": {**bad, "step": -2}})
    messages = [d.message for d in info.value.diagnostics]
    assert len(messages) == 3
    assert ["robots.r1.load" in messages[0], "robots.r2.carrying" in messages[1], '"step"' in messages[2]] == [True] * 3


def test_a_robot_the_spec_lacks_is_one_error_beside_the_others(tmp_path):
    code, err, snap = _cli(tmp_path, '{"robots": {"r9": {"x": 1, "y": 2}, "r1": {"x": 99}}}', "check")
    assert code == 2
    assert err.splitlines() == [
        f"error: {snap}: snapshot key `robots.r9`: `r9` is not a robot of the spec (robots: r1, r2)",
        f"error: {snap}: snapshot key `robots.r1.x`: 99 is outside the range [0..9] of `r1_x`",
        "2 errors"]
