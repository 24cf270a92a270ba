"""The shield a run trains with, and the same shield again for whoever reads the run.

A run's shield is built at its start (``--shield-kind``: online in seconds, full in minutes: it
explores the whole model) or read from a file ``scmgc shield SPEC -o FILE`` wrote
(``--shield-file FILE``), which must fit the spec (scmgc/shield/provenance.py: its sha256, the
defines, the game). run.json records which (:class:`~scmgc.train.run_folder.ShieldUsed`).
``verify-policy``, ``simulate --policy`` and ``train --resume`` reuse the recorded file while it
is there with the recorded sha256 and still fits the spec; otherwise they build the shield again
and say why. A full shield's build shows its progress (the ``scmgc`` logger: on a terminal or
with ``-v``, never with ``-q``).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Callable

from scmgc.diagnostics import SpecError
from scmgc.models import spec_path
from scmgc.train.run_folder import RunMeta, ShieldUsed

log = logging.getLogger("scmgc.shield")
Note = Callable[[str], None]


def kind_of(guard) -> str:
    """``online`` or ``full``: what a built shield is."""
    return getattr(guard, "kind", "full")


def load_file(path: Path, spec, game):
    """The full-model shield in ``path``, its arrays checked and its provenance fitting ``spec`` (a
    path or a :class:`scmgc.models.LoadedSpec`)."""
    from scmgc.shield import Shield
    from scmgc.shield.provenance import check_fits, sources_sha256
    from scmgc.train.run_spec import spec_sources

    shield = Shield.load(path, game)
    check_fits(shield, Path(path), spec_path(spec), sources_sha256(spec_sources(spec)), game)
    return shield


def build(spec, game, kind: str):
    """The shield of ``kind`` built from ``game``; a full one announced, and timed, on the log."""
    from scmgc.shield import OnlineShield, shield_of_kind
    from scmgc.shield.locality import NotLocal

    full = kind == "full"
    if kind == "auto":
        try:
            return OnlineShield.of(game)
        except NotLocal:
            full = True
    if not full:
        return shield_of_kind(game, kind)
    log.info(f"building the full shield of {spec_path(spec)} (explores the whole model; to build it once: "
             f"scmgc shield {spec_path(spec)} -o shield.npz, then --shield-file shield.npz)")
    start = time.monotonic()
    shield = shield_of_kind(game, "full")
    log.info(f"built the shield in {time.monotonic() - start:.1f} s: {shield.summary()}")
    return shield


def for_training(spec, game, kind: str, file: Path | None):
    """``(shield, what run.json records)`` for a new run of ``spec``: the file's when one is given
    (then ``kind`` must allow a full shield), else built of ``kind``."""
    from scmgc.shield.provenance import file_sha256

    if file is None:
        guard = build(spec, game, kind)
        return guard, ShieldUsed(kind_of(guard))
    if kind == "online":
        raise SpecError(f"--shield-file `{file}` holds a full-model shield, but --shield-kind is online",
                        hint="leave --shield-kind out (or give full) with --shield-file, or drop --shield-file")
    guard = load_file(file, spec, game)
    return guard, ShieldUsed("full", str(Path(file).resolve()), file_sha256(file))


def for_run(meta: RunMeta, spec, game, file: Path | None = None, note: Note | None = None):
    """The shield run ``meta`` trained with, for ``spec`` (the run's spec, or its copy): ``file``
    when given, else the recorded file while it is there and unchanged, else built again (what
    was recorded, or the run's ``shield_kind``); ``note`` is told where the shield came from."""
    from scmgc.shield.provenance import file_sha256

    note = note or (lambda line: None)
    if file is not None:
        return load_file(file, spec, game)
    used = meta.shield_used
    if used is not None and used.file is not None:
        recorded = Path(used.file)
        if recorded.is_file() and file_sha256(recorded) == used.sha256:
            return load_file(recorded, spec, game)
        why = "no longer exists" if not recorded.exists() else "has changed since training"
        note(f"the run's shield file `{recorded}` {why}; building the full shield again")
        return build(spec, game, "full")
    return build(spec, game, used.kind if used is not None else meta.resolved().shield_kind)
