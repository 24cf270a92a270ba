"""What a shield file records about its making, and the check that it still fits a spec.

A full-model shield takes minutes to build, so ``scmgc shield SPEC -o FILE`` writes it once and
``train``, ``verify-policy`` and ``simulate`` take it with ``--shield-file FILE``. A file is used
only for the spec it was built from: ``shield.npz`` holds a ``provenance`` array (one JSON text)
with

- ``spec_sha256``: the sha256 of the spec file's bytes; for a spec that includes others, of the
  lines ``<sha256 of each file>`` (the spec first, then its includes in order) joined by newlines;
- ``defines``: the ``-D`` constants it was built with; ``game`` and ``model_type``: the game;
- ``kind``: ``full`` (the whole model) or ``runtime`` (``--horizon`` / ``--init``); ``horizon``;
- ``scmgc``: the version that wrote it; ``arrays_sha256``: the digest of the shield's arrays.

:func:`check_fits` refuses a file whose spec hash, defines, game or kind differ, naming which and
the command that rebuilds it; a file without the array (written before it existed) is refused for
that reason. ``arrays_sha256`` is checked on every load (``Shield.load``): an edited array is
refused even where its shape and ranges still look right. A digest is not a signature — whoever can
write the file can recompute it — so a shield from elsewhere is as trustworthy as its source.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from scmgc.diagnostics import SpecError

#: The array holding the provenance, and the most characters it may have.
PROVENANCE_ARRAY, MAX_PROVENANCE_CHARS = "provenance", 65_536
KINDS = ("full", "runtime")


def sources_sha256(sources: list[Path]) -> str:
    """The spec's digest as the provenance records it, from its files (the spec first, then its
    includes: :func:`scmgc.train.run_spec.spec_sources`; a shield reads no spec itself)."""
    digests = [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in sources]
    return digests[0] if len(digests) == 1 else hashlib.sha256("\n".join(digests).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def arrays_sha256(arrays: Mapping[str, np.ndarray], names) -> str:
    """The digest of ``arrays``' ``names``: each one's name, dtype, shape and bytes, in order."""
    h = hashlib.sha256()
    for name in names:
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Provenance:
    """A shield file's record of its making (the module docstring lists the fields)."""

    spec_sha256: str
    defines: tuple[tuple[str, str], ...]
    game: str
    model_type: str
    kind: str
    horizon: int | None
    scmgc: str
    arrays_sha256: str = ""

    def to_text(self) -> str:
        data = asdict(self)
        data["defines"] = dict(self.defines)
        return json.dumps(data, sort_keys=True)


def provenance_of(spec_digest: str, defines: Mapping[str, str] | None, game, kind: str,
                  horizon: int | None) -> Provenance:
    """The provenance of a shield of ``game`` built from a spec of digest ``spec_digest``
    (:func:`sources_sha256`) with ``defines`` (the arrays' digest is left to ``Shield.save``)."""
    from scmgc import __version__

    return Provenance(spec_digest, tuple(sorted((defines or {}).items())), game.name, game.model_type, kind,
                      horizon, __version__)


def parse(text: str, where: str) -> Provenance:
    """The ``provenance`` array's text, every field checked, or a SpecError naming the file."""
    def bad(what: str) -> SpecError:
        return SpecError(f"{where}: array `{PROVENANCE_ARRAY}` {what}",
                         hint="the file is corrupt or was edited; write it again with `scmgc shield SPEC -o FILE`")

    if len(text) > MAX_PROVENANCE_CHARS:
        raise bad(f"has {len(text):,} characters; a provenance has at most {MAX_PROVENANCE_CHARS:,}")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise bad(f"is not JSON ({err.msg})") from None
    fields = {"spec_sha256", "defines", "game", "model_type", "kind", "horizon", "scmgc", "arrays_sha256"}
    if not isinstance(data, dict) or set(data) != fields:
        raise bad(f"is not a JSON object with the fields {', '.join(sorted(fields))}")
    for name in ("spec_sha256", "arrays_sha256"):
        value = data[name]
        if not (isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)):
            raise bad(f"field `{name}` is not 64 lowercase hex digits")
    for name in ("game", "model_type", "scmgc"):
        if not isinstance(data[name], str) or not 0 < len(data[name]) <= 200:
            raise bad(f"field `{name}` is not a name")
    if data["kind"] not in KINDS:
        raise bad(f"field `kind` is not one of {', '.join(KINDS)}")
    horizon = data["horizon"]
    if horizon is not None and (not isinstance(horizon, int) or isinstance(horizon, bool) or horizon < 1):
        raise bad("field `horizon` is neither null nor a number of steps")
    defines = data["defines"]
    if not isinstance(defines, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in defines.items()):
        raise bad("field `defines` is not a mapping of constant names to values")
    return Provenance(data["spec_sha256"], tuple(sorted(defines.items())), data["game"], data["model_type"],
                      data["kind"], horizon, data["scmgc"], data["arrays_sha256"])


def check_fits(shield, path: Path, spec: Path, spec_digest: str, game,
               defines: Mapping[str, str] | None = None) -> None:
    """``shield`` (loaded from ``path``) is the whole-model shield of ``spec`` (whose digest is
    ``spec_digest``) with ``defines``: else a one-line SpecError saying what differs and how to
    rebuild the file."""
    where = f"shield `{path}`"
    rebuild = f"rebuild it with `scmgc shield {spec} -o {path}`" + "".join(
        f" -D {k}={v}" for k, v in sorted((defines or {}).items()))
    prov: Provenance | None = shield.provenance
    if prov is None:
        raise SpecError(f"{where} does not record the spec it was built from (an older scmgc wrote it), so it "
                        f"cannot be checked against `{spec}`", hint=rebuild)
    if prov.spec_sha256 != spec_digest:
        raise SpecError(f"{where} is stale: it was built from a spec with sha256 {prov.spec_sha256[:12]}..., and "
                        f"`{spec}` (or a file it includes) now has {spec_digest[:12]}...", hint=rebuild)
    want = tuple(sorted((defines or {}).items()))
    if prov.defines != want:
        shown = lambda d: ", ".join(f"{k}={v}" for k, v in d) or "none"  # noqa: E731
        raise SpecError(f"{where} was built with the defines {shown(prov.defines)}, not {shown(want)}", hint=rebuild)
    if (prov.game, prov.model_type) != (game.name, game.model_type):
        raise SpecError(f"{where} is the shield of the {prov.model_type} `{prov.game}`, not of the "
                        f"{game.model_type} `{game.name}`", hint=rebuild)
    if prov.kind != "full":
        raise SpecError(f"{where} is a runtime shield (safe for {prov.horizon} steps from a snapshot), not the "
                        f"whole model's", hint=f"{rebuild} (no --horizon, no --init)")
