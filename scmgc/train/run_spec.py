"""A run's spec kept with the run, so the run can be read from anywhere.

At creation the spec file and every file it includes are copied into ``RUN/spec/`` (the layout of
their folders kept, so the copy's includes resolve) and listed in run.json's ``spec_files`` with
their sha256, the spec itself first; ``spec`` records the original by absolute path. A reader
(``verify-policy``, ``simulate --policy``, ``train --resume``) uses the original while it is there
and its files still hash as recorded, else the copy, checked against the same hashes, and says
which (:class:`SpecChoice`). Runs from before ``spec_files`` use ``spec`` as written.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.train import run_folder

SPEC_DIR = "spec"
DSL_SUFFIXES = (".scmg", ".yaml", ".yml")


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def spec_sources(spec) -> list[Path]:
    """The spec (a path or a :class:`scmgc.models.LoadedSpec`) and the files it includes
    (resolved paths, the spec first, each once)."""
    from scmgc.models import LoadedSpec, load_spec, spec_path

    path = spec_path(spec).resolve()
    if path.suffix not in DSL_SUFFIXES:
        return [path]
    ast = (spec if isinstance(spec, LoadedSpec) else load_spec(path)).ast
    included = [Path(p).resolve() for p in ast.includes]
    return list(dict.fromkeys([path, *included]))


def _layout(sources: list[Path]) -> list[tuple[str, Path]]:
    """Each source's path under ``spec/``: relative to the folder that holds them all."""
    root = Path(os.path.commonpath([p.parent for p in sources]))
    return [(f"{SPEC_DIR}/{p.relative_to(root).as_posix()}", p) for p in sources]


def copy_spec(run: Path, spec) -> list[tuple[str, str]]:
    """The spec's files copied into ``run/spec/``; returns ``(path in the run, sha256)`` of each."""
    out = []
    for name, source in _layout(spec_sources(spec)):
        data = source.read_bytes()
        target = Path(run) / name
        target.parent.mkdir(parents=True, exist_ok=True)
        run_folder.write_atomic(target, data)
        out.append((name, sha256(data)))
    return out


@dataclass(frozen=True)
class SpecChoice:
    """The spec file a reader of the run uses, whether it is the run's copy, and why; ``spec``:
    the file loaded, when choosing it took loading it (see :meth:`loaded`)."""

    path: Path
    copy: bool
    reason: str
    spec: object | None = field(default=None, compare=False)  # scmgc.models.LoadedSpec

    def describe(self) -> str:
        return f"spec: {self.path}" + (f" (the run's copy: {self.reason})" if self.copy else "")

    def loaded(self):
        """The chosen spec as a :class:`scmgc.models.LoadedSpec`, loaded once."""
        from scmgc.models import load_spec

        return self.spec if self.spec is not None else load_spec(self.path)


def _original_if_unchanged(meta: run_folder.RunMeta):
    """The run's original spec, loaded, when it and its includes still hash as recorded; else None."""
    from scmgc.models import load_spec

    try:
        spec = load_spec(Path(meta.spec).resolve())
        now = [(name, sha256(path.read_bytes())) for name, path in _layout(spec_sources(spec))]
    except (OSError, SpecError):
        return None
    return spec if now == list(meta.spec_files) else None


def same_spec(meta: run_folder.RunMeta, spec) -> bool:
    """``spec`` (a path or a :class:`scmgc.models.LoadedSpec`) is the run's spec: the same file,
    or files that hash as the run's recorded ones."""
    from scmgc.models import spec_path

    if Path(meta.spec).resolve() == spec_path(spec).resolve():
        return True
    try:
        sources = spec_sources(spec)
        return bool(meta.spec_files) and [h for _, h in meta.spec_files] == [sha256(p.read_bytes()) for p in sources]
    except (OSError, SpecError):
        return False


def spec_of_run(meta: run_folder.RunMeta) -> SpecChoice:
    """The spec a reader of the run uses (see the module docstring), or an error naming run.json."""
    original = Path(meta.spec)
    if not meta.spec_files:  # a run from before spec_files: its spec as written
        return SpecChoice(original, False, "")
    unchanged = _original_if_unchanged(meta) if original.is_file() else None
    if unchanged is not None:
        return SpecChoice(original, False, "", unchanged)
    folder = (meta.folder / SPEC_DIR).resolve()
    for name, digest in meta.spec_files:
        path = meta.folder / name
        inside = path.resolve().is_relative_to(folder) and not path.is_symlink()
        if not inside or not path.is_file():
            raise SpecError(f"run `{meta.folder}`: its spec `{original}` "
                            f"{'has changed' if original.exists() else 'does not exist'} and its copy `{path}` is missing",
                            hint="restore the spec file, or the run's spec/ folder")
        if sha256(path.read_bytes()) != digest:
            raise SpecError(f"`{path}` does not have the sha256 that `{meta.path}` records for it",
                            hint="the run's copy of its spec was changed; restore it from the run's source")
    why = "or a file it includes has changed since training" if original.exists() else "does not exist here"
    return SpecChoice(meta.folder / meta.spec_files[0][0], True, f"`{original}` {why}")
