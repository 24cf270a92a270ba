"""``include "other.scmg"``: splice the included file's declarations where the include stands.

Paths are relative to the including file; a file that includes itself, directly or through
others, is a diagnostic (the chain is in the hint), as is a file that cannot be read.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Callable

from scmgc.diagnostics import DiagnosticBag, SpecError
from scmgc.syntax import ast as A

Reader = Callable[[Path], A.Spec]


def resolve_includes(spec: A.Spec, path: Path, read: Reader, bag: DiagnosticBag,
                     chain: tuple[Path, ...] = ()) -> A.Spec:
    """``spec`` (read from ``path``) with every include replaced by the included items."""
    chain = chain + (path.resolve(),)
    items: list[A.Item] = []
    included: list[str] = []
    for item in spec.items:
        if not isinstance(item, A.IncludeDecl):
            items.append(item)
            continue
        target = (path.parent / item.path)
        if target.resolve() in chain:
            cycle = " -> ".join(p.name for p in chain + (target.resolve(),))
            bag.error(f"include cycle: `{item.path}` includes itself", item.span,
                      hint=f"the chain is {cycle}; remove one of the includes", code="include-cycle")
            continue
        if not target.is_file():
            bag.error(f"cannot read included file `{item.path}`", item.span,
                      hint=f"paths are relative to the including file; looked for {target}", code="include")
            continue
        try:
            sub = read(target)
        except SpecError as err:
            bag.extend(err.diagnostics)
            continue
        if sub.name is not None:
            bag.error(f"included file `{item.path}` has its own `scmg {sub.name}` header", item.span,
                      hint="an included file holds declarations only; the header belongs to the main spec",
                      code="include")
        sub = resolve_includes(sub, target, read, bag, chain)
        items.extend(sub.items)
        included.append(str(target))
        included.extend(sub.includes)
    return replace(spec, items=tuple(items), includes=tuple(included))


def moved_include(path: str, source_dir: Path, target_dir: Path) -> str:
    """The include path that names, from ``target_dir``, what ``path`` names from ``source_dir``.

    >>> moved_include("parts/a.scmg", Path("/w/examples"), Path("/w/out"))
    '../examples/parts/a.scmg'
    """
    import os

    source = Path(os.path.abspath(source_dir)) / path
    try:
        return Path(os.path.relpath(source, os.path.abspath(target_dir))).as_posix()
    except ValueError:  # another drive: only an absolute path reaches it
        return source.as_posix()


def moved_includes(spec: A.Spec, source_dir: Path, target_dir: Path) -> A.Spec:
    """``spec`` (read from ``source_dir``) with its include paths valid from ``target_dir``."""
    return replace(spec, items=tuple(replace(i, path=moved_include(i.path, source_dir, target_dir))
                                     if isinstance(i, A.IncludeDecl) else i for i in spec.items))


def relocated(text: str, file: str, source_dir: Path, target_dir: Path) -> str:
    """``text`` (a ``.scmg`` spec read from ``source_dir``) with each ``include`` path rewritten
    so that it names the same file when the text is written into ``target_dir``; the rest of the
    text is kept byte for byte.

    >>> print(relocated('scmg s\\ninclude "parts/a.scmg"\\n', "s.scmg", Path("/w/examples"), Path("/w/out/refine")), end="")
    scmg s
    include "../../examples/parts/a.scmg"
    """
    import os

    from scmgc.syntax.parser import parse_text

    if Path(os.path.abspath(source_dir)) == Path(os.path.abspath(target_dir)):
        return text
    lines = text.splitlines(keepends=True)
    for item in parse_text(text, file).of_type(A.IncludeDecl):
        new = moved_include(item.path, source_dir, target_dir)
        i = item.span.line - 1
        head, quoted, tail = lines[i].partition(f'"{item.path}"')
        lines[i] = f'{head}"{new}"{tail}'
    return "".join(lines)
