"""Run folders are data (scmgc/train/run_folder.py, docs/training.md): a hostile checkpoint, marker,
run.json or progress.csv planted in a real run makes ``train --resume``, ``verify-policy``,
``simulate --policy``, ``report`` and sweep's resume exit 0 or 2 with one error line, runs nothing
(the payload's sentinel file is not created), writes nothing outside the run's own outputs, and
leaves every existing file byte-identical where the command only reads."""

from __future__ import annotations

import ast
import io
import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.diagnostics import SpecError
from scmgc.experiments.sweep import execute, plan
from scmgc.train import run_folder

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"
OTHER_SPEC = ROOT / "examples" / "forbid-zones.scmg"
STEPS = 120  # the trained run's: 3 updates of 8 copies x 5 steps, a checkpoint after each


class Payload:
    """Unpickling this creates ``sentinel``: what a checkpoint that runs code would do."""

    def __init__(self, sentinel: Path):
        self.sentinel = str(sentinel)

    def __reduce__(self):
        return (open, (self.sentinel, "w"))


@pytest.fixture(scope="module")
def pristine(trained_run) -> Path:
    assert run_folder.checkpoints(trained_run) == [1, 2, 3]
    return trained_run


@pytest.fixture
def work(tmp_path, pristine) -> tuple[Path, Path]:
    """(the sandbox, a copy of the pristine run inside it at the place sweep expects it)."""
    run = tmp_path / "out" / "iac" / pristine.name
    shutil.copytree(pristine, run)
    return tmp_path, run


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def invoke(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(main, [str(a) for a in args])
    assert res.exit_code in (0, 2), res.output
    assert "Traceback" not in res.output
    if res.exit_code == 2:
        assert sum(line.startswith("error:") for line in res.output.splitlines()) == 1, res.output
    return res.exit_code, res.output


def plant_pickle(path: Path, sentinel: Path, wrapped: bool = True) -> None:
    """A checkpoint whose unpickling creates ``sentinel`` (checked: it does, if unpickled)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    obj = {"format": run_folder.CHECKPOINT_FORMAT, "updates": 3, "algorithm": Payload(sentinel)}
    if wrapped:
        torch.save(obj, path)
    else:
        path.write_bytes(pickle.dumps(obj))
    probe = sentinel.with_name("probe")
    buf = io.BytesIO()
    torch.save(Payload(probe), buf)
    torch.load(io.BytesIO(buf.getvalue()), weights_only=False)
    assert probe.exists(), "the payload must really run code when unpickled"
    probe.unlink()


def commands(run: Path, spec: Path = CORRIDOR) -> dict[str, list]:
    return {"resume": ["train", "--resume", run],
            "verify-policy": ["verify-policy", run, "--episodes", "8"],
            "simulate": ["simulate", spec, "--policy", run, "--steps", "3"]}


def sweep_resume(run: Path, out: Path) -> None:
    (spec,) = plan(CORRIDOR, "iac", "0", out, {"steps": STEPS * 2})
    assert spec.folder == run
    execute(spec)


# -- checkpoints that would run code ------------------------------------------------------------
@pytest.mark.parametrize("command", ["resume", "verify-policy", "simulate", "sweep"])
@pytest.mark.parametrize("wrapped", [True, False], ids=["torch-zip", "raw-pickle"])
def test_a_pickled_payload_never_runs(work, command, wrapped):
    root, run = work
    sentinel = root / "PWNED"
    plant_pickle(run / "checkpoints" / "update_3.pt", sentinel, wrapped)
    before = files(root)
    if command == "sweep":
        with pytest.raises(SpecError, match="update_3.pt"):
            sweep_resume(run, root / "out")
    else:
        code, out = invoke(*commands(run)[command])
        assert code == 2 and "update_3.pt" in out
    assert not sentinel.exists()
    assert files(root) == before


@pytest.mark.parametrize("kind", ["payload", "old-format"])
def test_a_pickled_checkpoint_is_refused_with_the_reason(work, kind):
    root, run = work
    path = run / "checkpoints" / "update_3.pt"
    if kind == "payload":
        plant_pickle(path, root / "PWNED")
    else:  # what scmgc wrote before checkpoints were data: numpy arrays and an Episodes object
        from scmgc.train.collector import Episodes

        torch.save({"updates": 3, "collector": {"obs": np.zeros((8, 2, 71), np.float32), "episodes": Episodes()},
                    "algorithm": {}, "torch_rng": torch.get_rng_state(), "episodes": 0,
                    "pending": {"returns": [], "costs": []}}, path)
    code, out = invoke("verify-policy", run, "--episodes", "8")
    assert code == 2 and "holds pickled Python objects, which scmgc does not load" in out


# -- markers and links that point elsewhere -----------------------------------------------------
@pytest.mark.parametrize("marker", ["../../../outside.pt", "ABSOLUTE", "update_3.pt/../../../../outside.pt", ""])
def test_the_latest_marker_is_never_followed(work, marker):
    root, run = work
    sentinel = root / "PWNED"
    plant_pickle(root / "outside.pt", sentinel)
    text = str(root / "outside.pt") if marker == "ABSOLUTE" else marker
    (run / "checkpoints" / "latest").write_text(text + "\n")
    before = files(root)
    code, out = invoke("verify-policy", run, "--episodes", "8")
    assert code == 0 and "policy after update 3" in out  # the checkpoint files decide
    assert not sentinel.exists()
    after = files(root)
    new = set(after) - set(before)
    assert new == {f"out/iac/{run.name}/verify/update_3.json", f"out/iac/{run.name}/verify.log"}
    assert all(after[k] == v for k, v in before.items())


def test_a_checkpoint_that_links_outside_is_not_read(work):
    root, run = work
    sentinel = root / "PWNED"
    plant_pickle(root / "outside.pt", sentinel)
    (run / "checkpoints" / "update_9.pt").symlink_to(root / "outside.pt")
    code, out = invoke("verify-policy", run, "--episodes", "8", "--checkpoint", "9")
    assert code == 2 and "has no checkpoint after update 9" in out and "checkpoints: 1, 2, 3" in out
    code, out = invoke("verify-policy", run, "--episodes", "8")
    assert code == 0 and "policy after update 3" in out
    assert not sentinel.exists()


# -- checkpoint fields as data ------------------------------------------------------------------
def tamper(path: Path, where: str, value) -> None:
    """Set the field at ``where`` (keys joined by ``/``) of the checkpoint at ``path``."""
    data = torch.load(path, weights_only=True)
    target = data
    *parents, last = (int(k) if k.isdigit() else k for k in where.split("/"))
    for p in parents:
        target = target[p]
    target[last] = value
    torch.save(data, path)


#: Fields of the trainer's and the collector's state that only resuming checks against live objects
#: (the others run_folder checks on reading any checkpoint).
TRAINERS_OWN = ("collector/env_steps", "window/costs", "window/agent_returns", "collector/episodes/agent_returns", "collector/episodes/costs", "collector/episodes/lengths",
                "collector/env/sim/pos/dtype", "collector/env/autoreset")


@pytest.mark.parametrize("where, value, message", [
    ("updates", "0/../../../ESCAPED", "field `updates` is '0/../../../ESCAPED', not 3"),
    ("updates", -1, "field `updates` is -1, not 3"),
    ("updates", 7, "field `updates` is 7, not 3 as the file name says"),
    ("format", "scmgc-checkpoint/1", "is not a checkpoint of this scmgc"),
    ("episodes", "many", "field `episodes` is a str, not an integer"),
    ("window/returns", ["x"], "field `window` is not agent_returns, costs, lengths, returns"),
    ("window/lengths", [2.5], "field `window` is not agent_returns, costs, lengths, returns"),
    ("elapsed", "long", "field `elapsed` is 'long', not a number of seconds"),
    ("eval", {"eval/updates": "x"}, "field `eval` is not the latest evaluation's columns"),
    ("collector/env_steps", "1e9", "field `collector.env_steps` is str, not an integer"),
    ("collector/obs/dtype", "|O", "field `collector.obs` has dtype '|O', not a numeric numpy dtype"),
    ("collector/obs/shape", [10 ** 12], "field `collector.obs` has"),
    ("collector/obs/__scmgc__", "module", "has the unknown tag 'module'"),
    ("collector/env/sim/pos/dtype", "<f8", "field `collector.env.sim.pos` is a float64 array"),
    ("collector/env/autoreset", [True], "field `collector.env.autoreset` is a list, not a bool array"),
    ("algorithm/optimizer/param_groups", [{"lr": "fast"}], "field `algorithm.optimizer.param_groups[0].lr`"),
    ("algorithm/actors", {}, "does not fit run"),
    ("algorithm/optimizer/state/0/exp_avg", torch.zeros(1), "field `algorithm.optimizer.state[0.0].exp_avg` has shape"),
    ("algorithm/optimizer/state/0/exp_avg_sq", "big", "field `algorithm.optimizer.state[0.0].exp_avg_sq` is a str"),
    ("window/costs", [[0.0, 1.0]], "field `window.costs` is not a list of 1 numbers per episode"),
    ("window/agent_returns", [[0.0]], "field `window.agent_returns` is not a list of 2 numbers per episode"),
    ("collector/episodes/agent_returns", [[]], "field `collector.episodes.agent_returns` is not a list of 2"),
    ("collector/episodes/costs", [[]], "field `collector.episodes.costs` is not a list of 1 numbers"),
    ("collector/episodes/lengths", [-4], "field `collector.episodes.lengths`"),
])
def test_tampered_checkpoint_fields_are_named(work, where, value, message):
    root, run = work
    tamper(run / "checkpoints" / "update_3.pt", where, value)
    before = files(root)
    for name, args in commands(run).items():
        if where in TRAINERS_OWN and name == "verify-policy":
            continue  # it would verify the policy and write its report (simulate shows the same below)
        code, out = invoke(*args)
        if where in TRAINERS_OWN and name == "simulate":
            # a policy is loaded with its algorithm's state only (scmgc.train.load_policy): the
            # collector's state and the episode window are training's, never read by simulate
            assert code == 0, out
            continue
        assert code == 2 and message in out and "update_3.pt" in out, (name, out)
    assert files(root) == before
    assert not list(root.rglob("ESCAPED*"))


def test_collector_env_state_cannot_set_new_attributes(work):
    root, run = work
    path = run / "checkpoints" / "update_3.pt"
    data = torch.load(path, weights_only=True)
    data["collector"]["env"]["step"] = 0  # would shadow a method of the env if set as an attribute
    torch.save(data, path)
    code, out = invoke("train", "--resume", run)
    assert code == 2 and "field `collector.env` has fields" in out and "not this run's env's" in out


def test_an_env_state_of_an_older_scmgc_is_refused(work):
    root, run = work
    path = run / "checkpoints" / "update_3.pt"
    data = torch.load(path, weights_only=True)
    data["collector"]["env"] = [{"_autoreset": data["collector"]["env"]["autoreset"]}]  # the old per-layer form
    torch.save(data, path)
    code, out = invoke("train", "--resume", run)
    assert code == 2 and "field `collector.env` is the env state of an older scmgc" in out and "update_3.pt" in out


def _env_array(run: Path, name: str, values) -> None:
    """Replace the warehouse state's array ``name`` in checkpoint 3 by ``values`` (its dtype and shape kept)."""
    path = run / "checkpoints" / "update_3.pt"
    data = torch.load(path, weights_only=True)
    record = data["collector"]["env"]["sim"][name]
    old = np.frombuffer(record["data"].numpy().tobytes(), dtype=np.dtype(record["dtype"])).reshape(record["shape"])
    record["data"] = torch.frombuffer(bytearray(np.full_like(old, values).tobytes()), dtype=torch.uint8)
    torch.save(data, path)


@pytest.mark.parametrize("name, value, message", [
    ("pos", 10 ** 9, "warehouse state field `pos` holds 1000000000, not 0..14"),
    ("carry", -7, "warehouse state field `carry` holds -7, not -1..1"),
    ("requests", 5, "warehouse state field `requests` holds 5, not 0..1"),
    ("step", -1, "warehouse state field `step` holds -1, not at least 0"),
])
def test_warehouse_state_out_of_range_is_refused(work, name, value, message):
    root, run = work
    _env_array(run, name, value)
    code, out = invoke("train", "--resume", run)
    assert code == 2 and message in out and "update_3.pt" in out, out


def test_a_checkpoint_of_another_algorithm_does_not_fit(work, pristine):
    root, run = work
    out = root / "scpo"
    res = CliRunner().invoke(main, ["train", str(CORRIDOR), "--algo", "scpo", "--steps", "40", "--envs", "8",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    (foreign,) = (out / "corridor-2ag-scpo-s0" / "checkpoints").glob("update_*.pt")
    shutil.copy(foreign, run / "checkpoints" / "update_3.pt")
    tamper(run / "checkpoints" / "update_3.pt", "updates", 3)
    code, msg = invoke("verify-policy", run, "--episodes", "8")
    assert code == 2 and "update_3.pt" in msg


@pytest.mark.parametrize("damage", ["truncated", "empty", "random", "json", "zip-without-data"])
def test_damaged_checkpoints_are_one_line_errors(work, damage):
    root, run = work
    path = run / "checkpoints" / "update_3.pt"
    data = path.read_bytes()
    if damage == "zip-without-data":
        buf = io.BytesIO()
        torch.save({"a": torch.zeros(3)}, buf)
        data = buf.getvalue()
    path.write_bytes({"truncated": data[:len(data) // 2], "empty": b"", "random": bytes(range(256)) * 40,
                      "json": b'{"updates": 3}', "zip-without-data": data[:-100]}[damage])
    before = files(root)
    for name, args in commands(run).items():
        code, out = invoke(*args)
        assert code == 2 and "update_3.pt" in out, (name, out)
    assert files(root) == before


# -- run.json -----------------------------------------------------------------------------------
@pytest.mark.parametrize("edit, message", [
    (lambda m: None, "run.json`: is empty"),
    (lambda m: "TRUNC", "is not valid JSON"),
    (lambda m: [1, 2], "holds a list, not a JSON object"),
    (lambda m: {**m, "algo": "evil"}, "field `algo` is 'evil', not one of"),
    (lambda m: {**m, "seed": "0/../x"}, "field `seed` is '0/../x', not an integer"),
    (lambda m: {**m, "seed": True}, "field `seed` is True"),
    (lambda m: {**m, "spec": 3}, "field `spec` is 3, not a string"),
    (lambda m: {**m, "env": "../warehouse"}, "field `env` is '../warehouse', not one of model, warehouse"),
    (lambda m: {**m, "config": {**m["config"], "shield": "maybe"}}, "field `config`: `shield` of `train iac`"),
    (lambda m: {**m, "shield": "shield.npz"}, "field `shield` is 'shield.npz', not a `kind`, a `file` and a `sha256`"),
    (lambda m: {**m, "shield": {"kind": "trusted", "file": None, "sha256": None}}, "field `shield.kind` is 'trusted'"),
    (lambda m: {**m, "shield": {"kind": "full", "file": "/etc/passwd", "sha256": None}},
     "field `shield.sha256` is missing, not 64 lowercase hex digits"),
    (lambda m: {**m, "shield": {"kind": "full", "file": 7, "sha256": "0" * 64}}, "field `shield.file` is 7"),
])
def test_bad_run_json_is_named(work, edit, message):
    root, run = work
    path = run / "run.json"
    meta = json.loads(path.read_text())
    new = edit(meta)
    path.write_text("" if new is None else path.read_text()[:40] if new == "TRUNC" else json.dumps(new))
    before = files(root)
    for args in [*commands(run).values(), ["report", run, "-o", root / "report"]]:
        code, out = invoke(*args)
        assert code == 2 and "run.json" in out and message in out, (args, out)
    with pytest.raises(SpecError, match="run.json"):
        sweep_resume(run, root / "out")
    assert files(root) == before  # sweep did not delete the run either


def test_simulate_checks_the_spec_before_reading_a_checkpoint(work):
    root, run = work
    sentinel = root / "PWNED"
    plant_pickle(run / "checkpoints" / "update_3.pt", sentinel)
    before = files(root)
    code, out = invoke("simulate", OTHER_SPEC, "--policy", run, "--steps", "3")
    assert code == 2 and "was trained on" in out and "update_3.pt" not in out
    assert files(root) == before and not sentinel.exists()


# -- progress.csv and report --------------------------------------------------------------------
@pytest.mark.parametrize("content, message", [
    (b"updates,env_steps,episodes,mean_return\r\n1,40,0,nan\r\ngarbage\r\n3,120,8,0.5\r\n", "line 3 has 1 fields"),
    (b"updates,env_steps,episodes,mean_return\r\n1,40,0,nan\r\n2,80,x,1\r\n", "line 3, column `episodes` is 'x'"),
    (b"updates,env_steps,episodes,mean_return\r\n-1,40,0,nan\r\n", "column `updates` is '-1'"),
    (b"import os,env_steps\r\n1,2\r\n", "line 1 is not progress.csv's header"),
    (b"\xff\xfe\r\n", "line 1 is not a CSV header"),
])
def test_garbage_in_progress_csv_is_named(work, content, message):
    root, run = work
    (run / "progress.csv").write_bytes(content)
    before = files(root)
    for args in (["report", run, "-o", root / "report"], ["train", "--resume", run]):
        code, out = invoke(*args)
        assert code == 2 and "progress.csv" in out and message in out, (args, out)
    assert files(root) == before


def test_report_over_a_malformed_verify_report(work):
    root, run = work
    (run / "verify").mkdir()
    (run / "verify" / "update_3.json").write_text('{"updates": "3/../../x", "checks": []}')
    code, out = invoke("report", run, "-o", root / "report")
    assert code == 2 and "verify/update_3.json" in out and "field `updates`" in out


@pytest.mark.parametrize("summary, message", [
    ("", "summary.json`: is empty"),
    ('{"updates": 3, "env_steps": "all"}', "field `env_steps` is 'all'"),
])
def test_sweep_over_a_bad_summary_names_it_and_deletes_nothing(work, summary, message):
    root, run = work
    (run / "summary.json").write_text(summary)
    before = files(root)
    with pytest.raises(SpecError, match=message):
        sweep_resume(run, root / "out")
    assert files(root) == before


# -- the package reads no pickle ----------------------------------------------------------------
def test_no_pickle_is_read_from_files_anywhere_in_the_package():
    offenders = []
    for path in sorted((ROOT / "scmgc").rglob("*.py")):
        text = path.read_text()
        if "allow_pickle=True" in text:
            offenders.append(f"{path}: allow_pickle=True")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "load" \
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "torch":
                safe = any(k.arg == "weights_only" and isinstance(k.value, ast.Constant) and k.value.value is True
                           for k in node.keywords)
                if not safe:
                    offenders.append(f"{path}:{node.lineno}: torch.load without weights_only=True")
    assert not offenders, offenders
    assert "torch.load(" in (ROOT / "scmgc" / "train" / "run_folder.py").read_text()  # the scan sees the one


@pytest.fixture(scope="module")
def scpo_run(tmp_path_factory) -> Path:
    """SCPO's state has what IAC's lacks: the critics' replay and the Lagrange multipliers."""
    out = tmp_path_factory.mktemp("scpo")
    (out / "cfg.yaml").write_text("max_steps: 10\nrollout_length: 5\ncritic_epochs: 1\n")
    res = CliRunner().invoke(main, ["train", str(CORRIDOR), "--algo", "scpo", "--steps", "80", "--envs", "8",
                                    "--config", str(out / "cfg.yaml"), "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out / "corridor-2ag-scpo-s0"


@pytest.mark.parametrize("where, value, message", [
    ("algorithm/critics/replay", [(torch.zeros(3, 2),) * 4], "field `algorithm.critics.replay[0]` has shapes"),
    ("algorithm/critics/replay", [torch.zeros(1)] * 99, "field `algorithm.critics.replay` is not a list of at most"),
    ("algorithm/lagrange", torch.zeros(5), "field `algorithm.lagrange` is a torch.float32 tensor of shape (5,)"),
])
def test_tampered_scpo_state_is_named(tmp_path, scpo_run, where, value, message):
    run = tmp_path / scpo_run.name
    shutil.copytree(scpo_run, run)
    (ckpt,) = (run / "checkpoints").glob("update_*.pt")
    tamper(ckpt, where, value)
    code, out = invoke("train", "--resume", run)
    assert code == 2 and message in out and ckpt.name in out, out
