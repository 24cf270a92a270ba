"""``scmgc convert SPEC [-o OUT]``: a spec written in the other form (.scmg <-> .yaml)."""

from __future__ import annotations

from pathlib import Path

from scmgc.diagnostics import SpecError

def convert_spec(spec: Path, output: Path | None = None) -> Path:
    """`scmgc convert`: write ``spec`` (.scmg or .yaml) in the other form, to ``output`` (default:
    beside it, with the other suffix), includes renamed to stay valid from there; the result is
    parsed back before it is reported. Returns its path."""
    from scmgc.frontend import parse_file
    from scmgc.syntax.source import YAML_SUFFIXES
    from scmgc.syntax.convert import to_dsl, to_yaml
    from scmgc.syntax.includes import moved_includes

    forms = (".scmg", *YAML_SUFFIXES)
    output = output or spec.with_suffix(".scmg" if spec.suffix in YAML_SUFFIXES else ".yaml")
    for path in (spec, output):
        if path.suffix not in forms:
            raise SpecError(f"`{path}` is neither a .scmg nor a .yaml spec",
                            hint="scmgc convert SPEC.yaml -o SPEC.scmg, or SPEC.scmg -o SPEC.yaml")
    ast = moved_includes(parse_file(spec), spec.parent, output.parent)
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text((to_dsl if output.suffix == ".scmg" else to_yaml)(ast), encoding="utf-8")
    parse_file(output)
    return output
