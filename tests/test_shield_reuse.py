"""Exported shields reused, not rebuilt (issue 21, item 3): `--shield-file FILE` on train,
verify-policy and simulate; a file built from another spec, other defines or as a runtime shield
refused naming which; what run.json records, and its reuse (scmgc/shield/provenance.py,
scmgc/train/run_shield.py)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc import __version__
from scmgc.cli import main
from scmgc.diagnostics import SpecError
from scmgc.models import load
from scmgc.shield import Shield
from scmgc.shield.provenance import check_fits, sources_sha256

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"
TINY = ROOT / "specs" / "rware-tiny-2ag.scmg"
SCMGC = [sys.executable, "-m", "scmgc"]


def invoke(*args) -> tuple[int, str]:
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, res.output


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[Path, Path]:
    """(a copy of the corridor spec, its full shield as `scmgc shield` exports it)."""
    folder = tmp_path_factory.mktemp("exported")
    spec = folder / "corridor.scmg"
    spec.write_bytes(CORRIDOR.read_bytes())
    code, out = invoke("shield", spec, "-o", folder / "shield.npz")
    assert code == 0 and "wrote" in out, out
    return spec, folder / "shield.npz"


def test_the_file_records_what_it_was_built_from(exported):
    spec, path = exported
    prov = Shield.load(path).provenance
    assert prov.spec_sha256 == hashlib.sha256(spec.read_bytes()).hexdigest()  # `sha256sum SPEC`, no includes
    assert (prov.defines, prov.game, prov.model_type, prov.kind, prov.horizon, prov.scmgc) == \
        ((), "corridor_2ag", "csg", "full", None, __version__)


def _edited_spec(tmp, spec, path):
    edited = tmp / "corridor.scmg"
    edited.write_text(spec.read_text() + "\n// edited after the shield was exported\n")
    return edited, path


def _runtime_shield(tmp, spec, path):
    code, out = invoke("shield", spec, "--horizon", "2", "-o", tmp / "runtime.npz")
    assert code == 0, out
    return spec, tmp / "runtime.npz"


def _without_provenance(tmp, spec, path):
    dataclasses.replace(Shield.load(path), provenance=None).save(tmp / "old.npz")  # as scmgc wrote it before
    return spec, tmp / "old.npz"


#: (case, (tmp, spec, shield file) -> (spec, file) to train with, extra options, the error's words).
REFUSED = [
    ("spec edited since", _edited_spec, [], "is stale: it was built from a spec with sha256"),
    ("a runtime shield", _runtime_shield, [], "is a runtime shield (safe for 2 steps from a snapshot)"),
    ("written before provenance", _without_provenance, [], "does not record the spec it was built from"),
    ("shield off", lambda tmp, spec, path: (spec, path), ["--shield", "off"], "but the run is not shielded"),
    ("online kind", lambda tmp, spec, path: (spec, path), ["--shield-kind", "online"], "but --shield-kind is online"),
]


@pytest.mark.parametrize("case, make, options, message", REFUSED, ids=[c[0] for c in REFUSED])
def test_train_refuses_a_shield_file_that_does_not_fit(tmp_path, exported, case, make, options, message):
    spec, path = make(tmp_path, *exported)
    code, out = invoke("train", spec, "--algo", "iac", "--steps", "80", "--envs", "8", "--shield-file", path,
                       *options, "--out", tmp_path / "runs")
    assert code == 2 and message in out and "Traceback" not in out, out
    assert out.startswith("error: ") and out.count("error:") == 1, out
    if "stale" in message or "runtime" in message or "record" in message:
        assert f"hint: rebuild it with `scmgc shield {spec} -o {path}`" in out, out
    assert not (tmp_path / "runs").exists()  # refused before any run folder is made


@pytest.mark.parametrize("field, value, message", [
    ("defines", (("k", "2"),), "was built with the defines k=2, not none"),
    ("game", "other_game", "is the shield of the csg `other_game`, not of the csg `corridor_2ag`"),
    ("model_type", "mdp", "is the shield of the mdp `corridor_2ag`"),
    ("kind", "runtime", "is a runtime shield"),
    ("spec_sha256", "0" * 64, "is stale: it was built from a spec with sha256 000000000000..."),
])
def test_each_field_of_the_provenance_is_checked(exported, field, value, message):
    spec, path = exported
    shield = Shield.load(path)
    changed = dataclasses.replace(shield, provenance=dataclasses.replace(shield.provenance, **{field: value}))
    check_fits(shield, path, spec, sources_sha256([spec]), load(spec))  # the file as written fits
    with pytest.raises(SpecError, match="^") as info:
        check_fits(changed, path, spec, sources_sha256([spec]), load(spec))
    assert message in info.value.diagnostics[0].message


def test_simulate_takes_the_file_and_refuses_a_stale_one(tmp_path, exported):
    spec, path = exported
    code, out = invoke("simulate", spec, "--shield-file", path, "--steps", "5", "-v")
    assert code == 0 and "shield on: 0 collision step(s)" in out and "building the full shield" not in out, out
    edited, _ = _edited_spec(tmp_path, spec, path)
    code, out = invoke("simulate", edited, "--shield-file", path, "--steps", "5")
    assert code == 2 and "is stale" in out, out
    code, out = invoke("simulate", spec, "--shield-file", path, "--shield", "off")
    assert code == 2 and "cannot be given with --shield off" in out, out


def test_a_full_shield_build_shows_its_progress_but_not_under_q(tmp_path, exported):
    spec, _ = exported
    code, out = invoke("simulate", spec, "--shield", "on", "--steps", "2", "-v")
    assert code == 0 and f"building the full shield of {spec}" in out and "shield region: 420 states" in out, out
    assert "built the shield in" in out, out
    code, out = invoke("simulate", spec, "--shield", "on", "--steps", "2", "-q")
    assert code == 0 and "building" not in out and "shield region" not in out, out


@pytest.mark.learning
def test_a_run_records_its_shield_file_and_its_readers_reuse_it(tmp_path, exported):
    spec, path = exported
    code, out = invoke("train", spec, "--algo", "iac", "--steps", "80", "--envs", "8", "--shield-file", path,
                       "--out", tmp_path / "runs", "-v")
    assert code == 0 and "building the full shield" not in out, out
    run = tmp_path / "runs" / "corridor-iac-s0"
    recorded = json.loads((run / "run.json").read_text())["shield"]
    assert recorded == {"kind": "full", "file": str(path.resolve()),
                        "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    for args in (["verify-policy", run, "--episodes", "8"], ["simulate", spec, "--policy", run, "--steps", "3"],
                 ["train", "--resume", run, "--steps", "160"]):
        code, out = invoke(*args, "-v")
        assert code == 0 and "building the full shield" not in out, (args, out)
    moved = path.with_name("moved.npz")
    path.rename(moved)
    try:
        code, out = invoke("verify-policy", run, "--episodes", "8", "-v")
        assert code == 0 and f"the run's shield file `{path.resolve()}` no longer exists; building the full " \
                             "shield again" in out and "building the full shield of" in out, out
        code, out = invoke("verify-policy", run, "--episodes", "8", "--shield-file", moved, "-v")
        assert code == 0 and "building the full shield" not in out, out
    finally:
        moved.rename(path)


@pytest.mark.learning
def test_a_run_without_a_file_records_the_shield_built_at_its_start(tmp_path):
    code, out = invoke("train", CORRIDOR, "--algo", "iac", "--steps", "80", "--envs", "8", "--shield", "on",
                       "--out", tmp_path)
    assert code == 0, out
    recorded = json.loads((tmp_path / "corridor-2ag-iac-s0" / "run.json").read_text())["shield"]
    assert recorded == {"kind": "full", "file": None, "sha256": None}  # corridor: absolute kinematics, no stay
    code, out = invoke("train", CORRIDOR, "--algo", "iac", "--steps", "80", "--envs", "8", "--out", tmp_path)
    assert code == 0 and "shield" not in json.loads((tmp_path / "corridor-2ag-iac-s0-1" / "run.json").read_text())


@pytest.mark.slow
def test_ctrl_c_while_the_shield_is_built_leaves_no_run_folder(tmp_path):
    """SIGINT to `scmgc train` while it builds rware-tiny-2ag's full shield: exit 130, and nothing
    under --out. That build takes minutes, so the signal sent at its first progress line lands
    inside it however loaded the machine is. The child gets SIGINT's default disposition, as a
    terminal's Ctrl-C finds it: a suite started in the background (`pytest ... &`) has SIGINT
    ignored, every child inherits that, and Python then installs no KeyboardInterrupt handler."""
    out = tmp_path / "runs"
    proc = subprocess.Popen([*SCMGC, "train", str(TINY), "--shield-kind", "full", "--steps", "1000",
                             "--out", str(out), "-v"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen = []
    deadline = time.monotonic() + 120
    for line in proc.stderr:  # the first progress line of the build, then the signal
        seen.append(line)
        if line.startswith("exploring:") or time.monotonic() > deadline:
            break
    proc.send_signal(signal.SIGINT)
    rest, err = proc.communicate(timeout=120)
    assert any(line.startswith("building the full shield") for line in seen), seen
    assert proc.returncode == 130 and "interrupted" in err, (proc.returncode, err)
    assert not out.exists() or not any(out.iterdir()), list(out.rglob("*"))
