"""Reading one spec file: refused early when too large, UTF-8 only, every failure a
:class:`SpecError` naming the file. The front end, includes and ``scmgc fmt`` read through here."""

from __future__ import annotations

from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.syntax.limits import check_file_size

YAML_SUFFIXES = (".yaml", ".yml")


def read_source(path: Path, newline: str | None = None) -> str:
    """The file's text; ``newline=""`` keeps its line endings as written (``scmgc fmt``), the
    default reads every ending as ``\\n`` (Python's universal newlines)."""
    check_file_size(path)
    try:
        with path.open(encoding="utf-8", newline=newline) as file:
            return file.read()
    except FileNotFoundError:
        raise SpecError(f"spec file `{path}` does not exist") from None
    except UnicodeDecodeError as err:
        raise SpecError(f"spec file `{path}` is not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise SpecError(f"cannot read spec file `{path}`: {err.strerror}") from None
