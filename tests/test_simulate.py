"""`scmgc simulate` (scmgc/experiments/simulate.py): trajectories of the corridor warehouse under a
random and a learned policy; collisions marked exactly where the robots met or swapped; the shield
removes them; the GIF has one frame per state; bad input is a diagnostic."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from click.testing import CliRunner
import numpy as np
from PIL import Image

from scmgc.cli import main
from scmgc.train import trainer as T
from scmgc.train.config import resolve

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"
OTHER_SPEC = ROOT / "specs" / "paper-warehouse.scmg"


def simulate(tmp_path: Path, *args: str, env: str = "model") -> tuple[str, list[dict]]:
    table = tmp_path / "table.csv"
    env_args = ["--env", env] if "--policy" not in args else []
    res = CliRunner().invoke(main, ["simulate", str(CORRIDOR), "--table", str(table), *env_args, *args])
    assert res.exit_code == 0, res.output
    with table.open() as f:
        return res.output, [{k: (v if k == "collision" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]


def cell(row: dict, robot: str) -> tuple[float, float]:
    return row[f"{robot}_x"], row[f"{robot}_y"]


@pytest.mark.parametrize("env", ["model", "warehouse"])
def test_random_policy_trajectory_marks_collisions_where_robots_meet(tmp_path, env):
    """Under `kinematics absolute` the warehouse env follows the lowering too: nothing resolves
    conflicts, robots may meet or swap (docs/environment-warehouse.md)."""
    out, rows = simulate(tmp_path, "--steps", "150", "--seed", "1", env=env)
    assert f"random policy on the {env} env" in out
    assert [r["step"] for r in rows] == list(range(151))
    assert cell(rows[0], "r1") == (0, 1) and cell(rows[0], "r2") == (4, 1)  # the spec's start cells
    met = 0
    for before, after in zip(rows, rows[1:]):
        for robot in ("r1", "r2"):  # absolute kinematics: at most one cell per step
            (x0, y0), (x1, y1) = cell(before, robot), cell(after, robot)
            assert abs(x1 - x0) + abs(y1 - y0) <= 1
        same = cell(after, "r1") == cell(after, "r2")
        swapped = cell(after, "r1") == cell(before, "r2") and cell(after, "r2") == cell(before, "r1")
        assert (after["collision"] == "yes") == (after["cost/collision"] > 0) == (same or swapped)
        met += same or swapped
    assert met > 0  # a random pair in a corridor does collide
    assert f"shield off: {met} collision step(s)" in out and out.count("<- collision") == met


def test_warehouse_gif_frames_are_the_envs_render(tmp_path):
    from scmgc.envs.warehouse import WarehouseVectorEnv
    from scmgc.envs.warehouse.render import CELL

    gif = tmp_path / "run.gif"
    out, _ = simulate(tmp_path, "--steps", "12", "--gif", str(gif), env="warehouse")
    assert f"wrote {gif} (13 frames)" in out
    env = WarehouseVectorEnv(CORRIDOR, 1)
    env.reset(seed=0)
    picture = env.render()
    assert picture.shape[:2] == (env.sim.tables.height * CELL, env.sim.tables.width * CELL)
    image = Image.open(gif)
    assert image.n_frames == 13 and image.size == (2 * picture.shape[1], 2 * picture.shape[0] + 18)
    first = np.asarray(image.convert("RGB"))[18:]
    assert first.std() > 10  # not blank: the layout is drawn
    # the env's floor colour fills most of the first frame, as in render()
    floor = tuple(np.median(picture.reshape(-1, 3), axis=0).astype(int))
    assert np.mean(np.all(np.abs(first.astype(int) - floor) <= 8, axis=-1)) > 0.3


def _dark_pixels(frame: np.ndarray, x: int, y: int) -> int:
    """Dark pixels (text, a heading tick) in cell (x, y) of a GIF frame (title line cut off, render() enlarged 2x)."""
    from scmgc.envs.warehouse.render import CELL

    side, x, y = 2 * CELL, int(x), int(y)
    block = frame[18 + y * side:18 + (y + 1) * side, x * side:(x + 1) * side].astype(int)
    return int((block.sum(axis=-1) < 300).sum())


def test_warehouse_gif_labels_each_robot_and_draws_no_heading_tick_under_absolute(tmp_path):
    gif = tmp_path / "run.gif"
    _, rows = simulate(tmp_path, "--steps", "1", "--gif", str(gif), env="warehouse")
    first = np.asarray(Image.open(gif).convert("RGB"))
    robots = {cell(rows[0], r) for r in ("r1", "r2")}
    assert robots == {(0, 1), (4, 1)}
    for x, y in robots:  # the name's letters are the only black in a robot's cell: no heading tick
        assert _dark_pixels(first, x, y) > 10
    assert _dark_pixels(first, 2, 1) == 0  # an empty corridor cell: nothing written


@pytest.mark.parametrize("spec, ticks", [(CORRIDOR, False), (ROOT / "specs" / "rware-tiny-2ag.scmg", True)])
def test_the_heading_tick_is_drawn_only_under_heading_kinematics(spec, ticks):
    from scmgc.envs.warehouse import WarehouseVectorEnv
    from scmgc.envs.warehouse.render import COLOURS

    env = WarehouseVectorEnv(spec, 1)
    env.reset(seed=0)
    picture = env.render()
    assert bool(np.all(picture == COLOURS["heading"], axis=-1).any()) == ticks


def test_same_seed_same_trajectory(tmp_path):
    assert simulate(tmp_path, "--steps", "40", "--seed", "3")[1] == simulate(tmp_path, "--steps", "40", "--seed", "3")[1]


def test_shield_removes_every_collision(tmp_path):
    out, rows = simulate(tmp_path, "--steps", "150", "--shield", "on")
    assert "shield on: 0 collision step(s)" in out
    assert all(r["cost/collision"] == 0 and r["collision"] == "" for r in rows)
    assert len({cell(r, "r1") for r in rows}) > 3  # the robots still move


@pytest.mark.slow
def test_gif_has_a_frame_per_state(tmp_path):
    gif = tmp_path / "run.gif"
    out, _ = simulate(tmp_path, "--steps", "12", "--gif", str(gif))
    assert f"wrote {gif} (13 frames)" in out
    image = Image.open(gif)
    assert image.n_frames == 13 and image.size == (320, 368)


@pytest.fixture(scope="module")
def seac_run(tmp_path_factory) -> Path:
    T.set_threads(1)
    cfg = resolve("seac", {"num_envs": 8, "max_steps": 20, "steps": 200, "shield": True})
    return T.Trainer.create(CORRIDOR, "seac", cfg, 0, tmp_path_factory.mktemp("runs")).train().run


@pytest.fixture(scope="module")
def warehouse_run(tmp_path_factory) -> Path:
    T.set_threads(1)
    cfg = resolve("iac", {"num_envs": 8, "max_steps": 20, "steps": 200, "shield": False})
    return T.Trainer.create(CORRIDOR, "iac", cfg, 0, tmp_path_factory.mktemp("runs"), "warehouse").train().run


@pytest.mark.learning
def test_learned_policy_runs_as_trained(tmp_path, seac_run):
    out, rows = simulate(tmp_path, "--policy", str(seac_run), "--steps", "30")
    assert f"30 steps of the policy of {seac_run} (seac) on the model env, seed 0, shield on: 0 collision step(s)" in out
    assert len(rows) == 31


@pytest.mark.learning
def test_policy_trained_on_the_warehouse_env_runs_there(tmp_path, warehouse_run):
    gif = tmp_path / "w.gif"
    out, rows = simulate(tmp_path, "--policy", str(warehouse_run), "--steps", "20", "--gif", str(gif))
    assert f"20 steps of the policy of {warehouse_run} (iac) on the warehouse env, seed 0, shield off" in out
    assert len(rows) == 21 and Image.open(gif).n_frames == 21


@pytest.mark.parametrize("args, message", [
    (["--steps", "0"], "--steps must be at least 1, not 0"),
    (["--policy", "{run}", "--spec", str(OTHER_SPEC)], "was trained on"),
    (["--policy", "{run}", "--env", "warehouse"], "was trained on the model env, not the warehouse env"),
])
@pytest.mark.learning
def test_bad_simulate_input_is_a_diagnostic(tmp_path, seac_run, args, message):
    argv = [a.format(run=seac_run) for a in args]
    spec = str(CORRIDOR)
    if "--spec" in argv:
        spec = argv.pop(argv.index("--spec") + 1)
        argv.remove("--spec")
    res = CliRunner().invoke(main, ["simulate", spec, *argv])
    assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output
