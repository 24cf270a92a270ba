"""The language server's fast check, run in a child process so that the next edit can kill it
and a time cap can stop it: the document's text on stdin (JSON ``{"path", "text"}``), the
properties whose ``expect`` fails on stdout (JSON), checked by the embedded engine.

Run by the server as ``python -m scmgc.lsp.expect_check``; anything that is not a failed
expectation (an unsupported property, a model the engine cannot build) yields no warning.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def failed_expectations(path: str, text: str) -> list[dict]:
    from scmgc.diagnostics import DiagnosticBag
    from scmgc.frontend import parse_file
    from scmgc.ir.validate import validate_or_raise
    from scmgc.lower.game import lower_spec
    from scmgc.sema.check import check_spec
    from scmgc.verify.results import format_value
    from scmgc.syntax.ast import PropertyDecl
    from scmgc.syntax.includes import resolve_includes
    from scmgc.syntax.parser import parse_text
    from scmgc.verify import check_explored, explore

    spec = resolve_includes(parse_text(text, path), Path(path), parse_file, DiagnosticBag())
    declared = {p.name: p for p in spec.of_type(PropertyDecl)}
    game = validate_or_raise(lower_spec(check_spec(spec, {})))
    out = []
    for result in check_explored(explore(game)):
        decl = declared.get(result.property.name)
        if result.satisfied is not False or decl is None or decl.expect is None or decl.span is None:
            continue
        s = decl.span
        out.append({"name": decl.name, "value": format_value(result.value), "expected": decl.expect,
                    "span": [s.file, s.line, s.column, s.end_line, s.end_column]})
    return out


def main() -> None:
    request = json.load(sys.stdin)
    try:
        found = failed_expectations(request["path"], request["text"])
    except Exception as err:  # noqa: BLE001 - the fast check is advisory: no warning, a reason
        json.dump({"error": f"{type(err).__name__}: {err}"}, sys.stdout)
        return
    json.dump({"failed": found}, sys.stdout, default=str)


if __name__ == "__main__":
    main()
