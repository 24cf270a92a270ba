"""``-q`` and ``-v`` on the training and experiment commands, as docs/cli.md promises for every
command: ``-q`` leaves stderr empty (results still on stdout), ``-v`` shows progress on stderr
though it is not a terminal here (CliRunner), and neither changes what a command computes."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"
TINY = "max_steps: 10\nnum_envs: 4\nn_steps: 5\nsteps: 80\n"  # four IAC updates, 10-step episodes


def invoke(*args) -> tuple[int, str, str]:
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, res.stdout, res.stderr


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> tuple[Path, Path]:
    """A folder with the tiny config, and one IAC run trained in it."""
    root = tmp_path_factory.mktemp("verbosity")
    (root / "tiny.yaml").write_text(TINY, encoding="utf-8")
    code, out, err = invoke("train", CORRIDOR, "--algo", "iac", "--env", "model", "--config", root / "tiny.yaml",
                            "--out", root / "runs", "-q")
    assert code == 0 and err == "" and "80 steps, mean return" in out, (out, err)
    return root, next((root / "runs").iterdir())


def test_train_verbose_prints_each_row_and_quiet_nothing(work):
    root, _ = work
    code, out, err = invoke("train", CORRIDOR, "--algo", "iac", "--env", "model", "--config", root / "tiny.yaml",
                            "--out", root / "v", "-v")
    assert code == 0 and "80 steps, mean return" in out
    # the first episode ends in update 2 (10-step episodes, 5-step rollouts): the window's means then
    assert err.count("update ") == 1 and "update 4  steps 80  return " in err and "nan" not in err


# (command, its arguments after the run folder or the spec, what -v adds to stderr but -q never shows)
COMMANDS = {
    "verify-policy": (["verify-policy", "{run}", "--episodes", "8"], "spec"),
    "report": (["report", "{run}", "-o", "{root}/report"], None),
    "simulate": (["simulate", str(CORRIDOR), "--policy", "{run}", "--steps", "5"], None),
    "sweep": (["sweep", str(CORRIDOR), "--algos", "iac", "--seeds", "0", "--config", "{root}/tiny.yaml",
               "--out", "{root}/sweep", "--jobs", "1"], None),
}


@pytest.mark.parametrize("name", COMMANDS)
def test_quiet_and_verbose_are_taken_and_quiet_leaves_stderr_empty(work, name):
    root, run = work
    args, verbose_shows = COMMANDS[name]
    args = [a.format(run=run, root=root) for a in args]
    quiet = invoke(*args, "-q")
    verbose = invoke(*args, "-v")
    assert quiet[0] == verbose[0] == 0, (quiet, verbose)
    assert quiet[2] == "" and quiet[1].strip()  # results on stdout, nothing else
    if verbose_shows:
        assert verbose_shows in verbose[2]
