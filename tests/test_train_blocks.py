"""The spec's ``train`` blocks (issue 21): ``train { ... }`` is every algorithm's block and
``train ALGO { ... }`` that algorithm's over it, in the DSL and the YAML form alike; one reader
(scmgc/sema/train_blocks.py) serves training's configs and the warehouse env."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.diagnostics import SpecError
from scmgc.models import load_spec
from scmgc.train.resolve import resolve_config
from scmgc.train.registry import names as algorithm_names

HEADER = "scmg s\nmodule m\n  x : [0..1] init 0;\n  [go] x = 0 -> (x' = 1);\nendmodule\nplayer p m endplayer\n"

#: the blocks in both forms -> settings(algo) for scpo and seac
BLOCKS = [
    ("train { max_steps = 100  steps = 5e4 }\ntrain scpo { steps = 2e6 }\n",
     "train:\n  default: {max_steps: 100, steps: 5.0e+4}\n  scpo: {steps: 2.0e+6}\n",
     {"max_steps": 100, "steps": 2e6}, {"max_steps": 100, "steps": 5e4}),
    ("train scpo { max_steps = 100 }\n",
     "train:\n  scpo: {max_steps: 100}\n",
     {"max_steps": 100}, {}),
    ("train mappo_lag { lr = 0.001 }\ntrain { lr = 0.01 }\n",  # order does not matter: the algorithm's wins
     "train:\n  mappo_lag: {lr: 0.001}\n  default: {lr: 0.01}\n",
     {"lr": 0.01}, {"lr": 0.01}),
    ("", "", {}, {}),
]


def write(tmp_path: Path, body: str, suffix: str) -> Path:
    path = tmp_path / f"s{suffix}"
    if suffix == ".scmg":
        path.write_text(HEADER + body)
    else:
        path.write_text("scmg: s\nmodules:\n- name: m\n  variables: {x: {range: 0..1, init: 0}}\n"
                        "  commands: [\"[go] x = 0 -> (x' = 1);\"]\n" + body)
    return path


@pytest.mark.parametrize("dsl, yaml, scpo, seac", BLOCKS)
@pytest.mark.parametrize("suffix", [".scmg", ".yaml"])
def test_both_forms_read_the_same_blocks(tmp_path, dsl, yaml, scpo, seac, suffix):
    blocks = load_spec(write(tmp_path, dsl if suffix == ".scmg" else yaml, suffix)).train
    assert blocks.settings("scpo")[0] == scpo
    assert blocks.settings("seac")[0] == seac


def test_mappo_lag_block_is_read_by_either_spelling(tmp_path):
    blocks = load_spec(write(tmp_path, BLOCKS[2][0], ".scmg")).train
    assert blocks.settings("mappo-lag")[0] == {"lr": 0.001} == blocks.settings("mappo_lag")[0]
    assert blocks.algorithms == ("mappo-lag",)


def test_precedence_algorithm_block_over_default_over_builtin(tmp_path):
    spec = write(tmp_path, "train { max_steps = 100  lr = 0.01  gamma = 0.9 }\ntrain scpo { gamma = 0.95 }\n", ".scmg")
    scpo = resolve_config(spec, "scpo", None, {"gamma": None}, "model")  # None: not given on the command line
    seac = resolve_config(spec, "seac", None, {}, "model")
    builtin = resolve_config(write(tmp_path / "..", "", ".scmg"), "seac", None, {}, "model")
    assert (scpo.gamma, scpo.max_steps) == (0.95, 100)  # its block, then the default block
    assert (seac.lr, seac.gamma, seac.max_steps) == (0.01, 0.9, 100)  # SCPO has no `lr`: SEAC's, no error
    assert (builtin.lr, builtin.gamma, builtin.max_steps) != (0.01, 0.9, 100) and builtin.max_steps == 500
    assert resolve_config(spec, "scpo", None, {"gamma": 0.5}, "model").gamma == 0.5  # the command line wins


@pytest.mark.parametrize("algo", algorithm_names())
def test_default_block_max_steps_reaches_every_algorithm(tmp_path, algo):
    """The bug of issue 21: `max_steps` in `train scpo` gave SCPO 100-step episodes and SEAC 500-step ones."""
    spec = write(tmp_path, "train { max_steps = 100 }\n", ".scmg")
    assert resolve_config(spec, algo, None, {}, "model").max_steps == 100


def test_warehouse_env_reads_the_default_block_only(tmp_path):
    from scmgc.envs import make_env

    corridor = (Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg").read_text()
    spec = tmp_path / "c.scmg"
    spec.write_text(corridor + "train { max_steps = 7 }\n")  # beside `train scpo { max_steps = 50 ... }`
    env = make_env(spec)
    assert env.unwrapped.sim.settings.max_steps == 7
    env.close()


@pytest.mark.parametrize("body, message", [
    ("train { lr = 0.1 }\ntrain { lr = 0.2 }\n", "s.scmg:8:1: error: two `train` sections"),
    ("train { lr = 0.1  lr = 0.2 }\n", "s.scmg:7:19: error: `lr` is set twice in `train`"),
    ("train default { lr = 0.1 }\n", "s.scmg:7:1: error: `train default` names no algorithm"),
    ("train {\n  lr 0.1\n}\n", "s.scmg:8:6: error: expected `key = value` in the train section"),
    ("train = { lr = 0.1 }\n", "s.scmg:7:7: error: unexpected `=`"),  # its own line, not "the line before"
])
def test_bad_blocks_are_diagnostics_at_their_line(tmp_path, body, message):
    res = CliRunner().invoke(main, ["compile", str(write(tmp_path, body, ".scmg")), "-o", str(tmp_path / "out")])
    assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output


def test_unknown_setting_in_default_block_names_the_algorithm_and_line(tmp_path):
    spec = write(tmp_path, "train { lr = 0.1\n  stepz = 3 }\n", ".scmg")
    with pytest.raises(SpecError) as err:
        resolve_config(spec, "seac", None, {}, "model")
    d = err.value.diagnostics[0]
    assert "`train seac` has no setting `stepz`" in d.message and (d.span.line, d.span.column) == (8, 3)
