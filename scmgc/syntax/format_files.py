"""``scmgc fmt`` on files: rewrite in place as black does, ``--check``, ``--diff``, ``-`` for
standard input; YAML specs are left alone with a note (their layout is YAML's). Text is read and
written as bytes decoded from UTF-8, never through universal newlines, so a file's line endings
(CRLF, LF, a lone CR) reach the formatter, which keeps them."""

from __future__ import annotations

import difflib
import sys
from pathlib import Path
from typing import Callable, Sequence

from scmgc.diagnostics import SpecError
from scmgc.syntax.format import format_checked
from scmgc.syntax.source import YAML_SUFFIXES, read_source

EXIT_WOULD_CHANGE = 1


def format_paths(paths: Sequence[Path], *, check: bool = False, diff: bool = False,
                 echo: Callable[..., None] = print) -> int:
    """Format every file; the exit status: 0, or 1 when ``check`` finds a file to reformat.
    Every file that does not parse is reported, then one :class:`SpecError` holds them all."""
    changed: list[str] = []
    errors = []
    for path in paths:
        try:
            if str(path) == "-":
                text = _read_stdin()
                formatted = format_checked(text, "<stdin>")
                if diff:
                    echo(_diff(text, formatted, "<stdin>"), nl=False)
                elif not check:
                    _write_stdout(formatted)
                if formatted != text:
                    changed.append("<stdin>")
                continue
            if path.suffix in YAML_SUFFIXES:
                echo(f"{path}: a YAML spec; left alone (scmgc fmt formats .scmg text)", err=True)
                continue
            text = read_source(path, newline="")
            formatted = format_checked(text, str(path))
        except SpecError as err:
            errors.extend(err.diagnostics)
            continue
        if formatted == text:
            continue
        changed.append(str(path))
        if diff:
            echo(_diff(text, formatted, str(path)), nl=False)
        if not check and not diff:
            path.write_text(formatted, encoding="utf-8", newline="")
            echo(f"reformatted {path}", err=True)
        elif check:
            echo(f"would reformat {path}", err=True)
    if errors:
        raise SpecError(tuple(errors))
    return EXIT_WOULD_CHANGE if check and changed else 0


def _read_stdin() -> str:
    data = sys.stdin.buffer.read() if hasattr(sys.stdin, "buffer") else sys.stdin.read().encode("utf-8")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise SpecError(f"standard input is not UTF-8 text (byte {err.start})") from None


def _write_stdout(text: str) -> None:
    if hasattr(sys.stdout, "buffer"):
        sys.stdout.flush()
        sys.stdout.buffer.write(text.encode("utf-8"))
        sys.stdout.buffer.flush()
    else:
        sys.stdout.write(text)


def _diff(before: str, after: str, name: str) -> str:
    return "".join(difflib.unified_diff(before.splitlines(True), after.splitlines(True),
                                        f"{name} (original)", f"{name} (formatted)"))
