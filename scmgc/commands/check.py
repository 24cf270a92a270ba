"""``scmgc check MODEL [PROPS]``: the properties of a spec or a PRISM-games model, checked (by
:func:`scmgc.pipeline.check_model`) within ``--timeout``."""

from __future__ import annotations

from pathlib import Path

from scmgc.deadline import deadline
from scmgc.diagnostics import SpecError
from scmgc.models import is_prism_model, load_spec


def run_check(model: Path, props: Path | None, defines: dict[str, str], timeout: float | None, **options):
    """The report (:class:`scmgc.check_report.CheckReport`) of ``model``; ``options`` are
    :func:`scmgc.pipeline.check_model`'s. A spec is loaded once; a PRISM model is read with its
    properties file by the importer."""
    from scmgc.pipeline import check_model

    if not model.exists():
        raise SpecError(f"model file `{model}` does not exist")
    with deadline(timeout):
        source = model if is_prism_model(model) else load_spec(model, defines)
        return check_model(source, props, defines, **options)
