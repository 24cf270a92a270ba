"""``scmgc refine SPEC``: what the command does, as one function the CLI calls (it only parses
options and prints).

``scmgc refine SPEC [-o REFINED.scmg] [--max-iters N] [--report report.md] [--json] [--passes a,b]
[--rules auto|quantified|per-state] [--compare-per-state]``
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scmgc.models import LoadedSpec, loaded
from scmgc.refine.loop import DEFAULT_PASSES, RefineResult, refine
from scmgc.refine.report import default_output, to_json, to_markdown, write_refined


@dataclass(frozen=True)
class RefineRun:
    result: RefineResult
    written: tuple[Path, ...]
    #: what to print: the JSON report with ``--json``, else a short summary
    output: str

    @property
    def exit_code(self) -> int:
        return self.result.exit_code


def run_refine(spec: str | Path | LoadedSpec, output: str | Path | None = None, max_iters: int = 10,
               report: str | Path | None = None, as_json: bool = False, passes: str | tuple[str, ...] | None = None,
               defines: dict[str, str] | None = None, generalise: bool | None = None,
               compare_per_state: bool = False) -> RefineRun:
    """Refine ``spec``; write the refined spec (default ``<stem>.refined.scmg``) with its
    ``.prism``/``.props`` beside it, and the markdown report to ``report`` (a ``.json`` suffix
    writes the JSON report). ``passes``: a comma-separated string or a tuple of pass names.
    ``spec``: a path, or the :class:`scmgc.models.LoadedSpec` a command already loaded.

    ``generalise``: try rules quantified over robots first (None: from three robots on, see
    :func:`~scmgc.refine.loop.refine`); ``compare_per_state``: where they
    were kept, also refine with per-state rules (in memory) and report both models' allowed
    joint actions (:class:`~scmgc.refine.loop.Permissiveness`)."""
    if isinstance(passes, str):
        passes = tuple(p.strip() for p in passes.split(",") if p.strip())
    spec = loaded(spec, defines)
    target = Path(output) if output is not None else default_output(spec.path)
    checkpoint = partial_output(target)
    result = refine(spec, defines, max_iters, passes or DEFAULT_PASSES, checkpoint, generalise)
    if compare_per_state and result.ok and result.generalised:
        result = result.compared_with(refine(spec, defines, max_iters, passes or DEFAULT_PASSES, generalise=False))
    if result.ok:
        checkpoint.unlink(missing_ok=True)  # the refined spec holds every rule
    written = list(write_refined(result, target)) if result.ok else [checkpoint] if checkpoint.exists() else []
    if report is not None:
        report = Path(report)
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(to_json(result) if report.suffix == ".json" else to_markdown(result), encoding="utf-8")
        written.append(report)
    return RefineRun(result, tuple(written), to_json(result) if as_json else summary(result, written))


def partial_output(target: Path) -> Path:
    """Where a run writes its finished iterations (``x.refined.scmg`` → ``x.refined.partial.scmg``)."""
    return target.with_name(f"{target.stem}.partial{target.suffix}")


def summary(result: RefineResult, written: list[Path]) -> str:
    lines = [("ok: " if result.ok else "refinement failed: ") + result.message]
    for it in result.iterations:
        values = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in it.values.items())
        lines.append(f"  iteration {it.index}: {it.model.states} states, joint actions/state mean "
                     f"{it.model.joint_mean:.2f} min {it.model.joint_min}; {values}"
                     + (f"; +{len(it.rules)} forbid rules" if it.rules else ""))
    if result.permissiveness is not None:
        lines.append(f"  {result.permissiveness.summary()}")
    lines += [f"  wrote {p}" for p in written]
    return "\n".join(lines)
