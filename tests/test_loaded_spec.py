"""A spec is loaded once per command (scmgc/models.py's LoadedSpec): ``scmgc train`` parses it
once however many readers it has (config, env, shield, trainer, run folder), and the env and the
shield of a run come from one game, the one the trainer trains on, whatever ``targets`` lists first."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import scmgc.frontend
from scmgc.cli import main
from scmgc.models import load_spec
from scmgc.train.collector import build_env, training_game

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"


def corridor_with_targets(tmp_path: Path, targets: str) -> Path:
    """The corridor spec declaring ``targets`` (mdp first: the case issue 19 reports)."""
    text = CORRIDOR.read_text().replace("targets csg", f"targets {targets}")
    assert f"targets {targets}" in text
    path = tmp_path / "corridor.scmg"
    path.write_text(text)
    return path


@pytest.fixture
def parses(monkeypatch) -> list[str]:
    """Every file the front end parses, in order (the one parse function, patched to count)."""
    seen: list[str] = []
    real = scmgc.frontend.parse_source

    def counting(text, path):
        seen.append(Path(path).name)
        return real(text, path)

    monkeypatch.setattr(scmgc.frontend, "parse_source", counting)
    return seen


@pytest.mark.parametrize("env", ["model", "warehouse"])
def test_train_parses_the_spec_once(tmp_path, parses, env):
    res = CliRunner().invoke(main, ["train", str(CORRIDOR), "--algo", "iac", "--steps", "10", "--envs", "2",
                                    "--env", env, "--shield", "on", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert parses == ["corridor-2ag.scmg"]


@pytest.mark.parametrize("env", ["model", "warehouse"])
def test_train_with_mdp_first_shields_the_trained_game(tmp_path, env):
    """``targets mdp, csg``: the env had the mdp's one agent while the shield had the csg's two
    players ("the env has 1 agents (agent) but the shield has 2 players")."""
    spec = corridor_with_targets(tmp_path, "mdp, csg")
    res = CliRunner().invoke(main, ["train", str(spec), "--algo", "iac", "--steps", "10", "--envs", "2",
                                    "--env", env, "--shield", "on", "--out", str(tmp_path / "runs")])
    assert res.exit_code == 0, res.output
    run = tmp_path / "runs" / "corridor-iac-s0"
    assert json.loads((run / "run.json").read_text())["env"] == env
    loaded = load_spec(spec)
    assert loaded.model_types == ("mdp", "csg")
    game = training_game(loaded)
    assert game.model_type == "csg" and [p.name for p in game.players] == ["player1", "player2"]
    vec = build_env(loaded, env, 2, True, 10)
    assert len(vec.shield.players) == 2 and len(vec.env.action_space.nvec) == 2
    vec.close()


def test_loaded_spec_caches_each_game(tmp_path):
    spec = load_spec(corridor_with_targets(tmp_path, "mdp, csg"))
    assert spec.game() is spec.game("mdp") and spec.game("mdp").model_type == "mdp"
    assert spec.game("csg") is spec.base_game
    assert spec.game("mdp").players == () and len(spec.base_game.players) == 2
    assert len(spec.sha256) == 64 and spec.text == (tmp_path / "corridor.scmg").read_text()


@pytest.mark.parametrize("args", [
    ["compile", "{spec}", "--target", "all", "-o", "{out}"],
    ["compile", "{spec}", "--emit", "ir", "--model-type", "mdp"],
    ["check", "{spec}"],
    ["shield", "{spec}", "-o", "{out}/shield.npz"],
    ["simulate", "{spec}", "--steps", "3", "--shield", "on"],
], ids=lambda a: " ".join(a[:1] + a[2:3]))
def test_each_command_parses_its_spec_once(tmp_path, parses, args):
    argv = [a.format(spec=CORRIDOR, out=tmp_path) for a in args]
    res = CliRunner().invoke(main, argv)
    assert res.exit_code in (0, 1), res.output  # check: 1 when an expectation fails
    assert parses == ["corridor-2ag.scmg"]


def test_a_run_read_back_parses_its_spec_once(tmp_path, parses):
    res = CliRunner().invoke(main, ["train", str(CORRIDOR), "--algo", "iac", "--steps", "10", "--envs", "2",
                                    "--env", "model", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    run = tmp_path / "corridor-2ag-iac-s0"
    for argv in (["verify-policy", str(run), "--episodes", "4"], ["train", "--resume", str(run), "--steps", "20"]):
        parses.clear()
        res = CliRunner().invoke(main, argv)
        assert res.exit_code == 0, res.output
        assert parses == ["corridor-2ag.scmg"], argv  # choosing the original (its hashes) and loading it: one parse
