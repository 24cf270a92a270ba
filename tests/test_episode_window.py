"""The rolling episode window progress rows average (scmgc/train/episode_window.py), on hand-made
episode sequences, and the trainer's rows and echo built from it: a row is NaN only while no
episode has ended, and then says so."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from scmgc.train import trainer as T
from scmgc.train.config import resolve
from scmgc.train.episode_window import EpisodeWindow

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"

# (window size, batches of (returns, costs, lengths) added in turn, wanted means after the last)
CASES = {
    "one batch": (100, [([1.0, 3.0], [[0.0], [2.0]], [10, 20])], (2.0, [1.0], 15.0)),
    "batches pool": (100, [([1.0], [[1.0]], [4]), ([], [], []), ([5.0, 6.0], [[0.0], [2.0]], [6, 8])],
                     (4.0, [1.0], 6.0)),
    "oldest dropped": (3, [([10.0, 20.0], [[1.0], [1.0]], [1, 1]), ([1.0, 2.0, 3.0], [[0.0], [0.0], [3.0]], [2, 2, 5])],
                       (2.0, [1.0], 3.0)),
    "an empty batch keeps the means": (2, [([4.0, 8.0], [[2.0], [4.0]], [3, 5]), ([], [], [])], (6.0, [3.0], 4.0)),
}


@pytest.mark.parametrize("size, batches, want", CASES.values(), ids=CASES)
def test_window_means(size, batches, want):
    window = EpisodeWindow(1, size)
    for batch in batches:
        window.add(*batch)
    means = window.means()
    assert (means["return"], means["costs"], means["length"]) == want


def test_an_empty_window_is_nan_and_a_saved_one_restores():
    window = EpisodeWindow(2, 2)
    means = window.means()
    assert math.isnan(means["return"]) and all(map(math.isnan, means["costs"])) and math.isnan(means["length"])
    window.add([1.0, 2.0, 7.0], [[0.0, 1.0], [1.0, 1.0], [3.0, 0.0]], [3, 4, 9])
    again = EpisodeWindow(2, 2)
    again.load_state_dict(window.state_dict())
    assert again.means() == window.means() == {"return": 4.5, "costs": [2.0, 0.5], "length": 6.5, "agent_returns": []}


def test_an_old_checkpoints_pending_episodes_start_the_window():
    window = EpisodeWindow(1)
    window.load_state_dict({"returns": [2.0, 4.0], "costs": [[1.0], [0.0]]})  # no lengths: before the window
    means = window.means()
    assert (means["return"], means["costs"]) == (3.0, [0.5]) and math.isnan(means["length"])


def test_rows_are_nan_only_before_the_first_episode_and_the_echo_says_why(tmp_path):
    # 10-step episodes, 4-step rollouts: updates 1-2 end no episode, update 3 ends four, update 4 none
    cfg = resolve("scpo", {"num_envs": 4, "max_steps": 10, "shield": True},
                  {"rollout_length": 4, "critic_epochs": 1, "steps": 64})
    lines: list[str] = []
    tr = T.Trainer.create(CORRIDOR, "scpo", cfg, 0, tmp_path, "model", echo=lines.append, log_every=0)
    tr.train()
    with (tr.run / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["episodes"]) for r in rows] == [0, 0, 4, 4]
    for row, line in zip(rows, lines):
        nan = math.isnan(float(row["mean_return"]))
        assert nan == (row["episodes"] == "0") == ("no episode finished yet" in line)
        assert ("nan" in line) is False
    assert rows[2]["mean_return"] == rows[3]["mean_return"]  # the window, kept
    assert float(rows[2]["mean_length"]) == 10.0 and float(rows[0]["time_elapsed"]) >= 0.0


def test_per_agent_returns_are_averaged_per_agent_and_unknown_ones_are_nan():
    window = EpisodeWindow(0, 2, n_agents=2)
    window.add([3.0, 5.0, 1.0], [[], [], []], [1, 1, 1], [[1.0, 2.0], [4.0, 1.0], [0.0, 1.0]])
    assert window.means()["agent_returns"] == [2.0, 1.0]  # the last two episodes
    window.add([2.0], [[]], [1])  # an old checkpoint's episode: its agents' returns unknown
    assert all(map(math.isnan, window.means()["agent_returns"]))


def test_rows_have_each_agents_return_summing_to_the_team_return(tmp_path):
    cfg = resolve("iac", {"num_envs": 4, "max_steps": 10, "shield": True}, {"n_steps": 5, "steps": 80})
    tr = T.Trainer.create(CORRIDOR, "iac", cfg, 0, tmp_path, "model", log_every=0)
    tr.train()
    with (tr.run / "progress.csv").open() as f:
        last = list(csv.DictReader(f))[-1]
    agents = [float(last[f"mean_return/{p.name}"]) for p in tr.game.players]
    assert len(agents) == 2 and sum(agents) == pytest.approx(float(last["mean_return"]), abs=1e-9)
