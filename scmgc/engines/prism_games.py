"""PRISM-games as an external engine: run its command line, read its console output.

PRISM-games (https://www.prismmodelchecker.org/games/) is a Java tool, not a Python package; the
adapter finds the executable (``prism-games`` on PATH, or ``$PRISM_GAMES``), runs
``prism-games model.prism props.props -const k=3``, and parses what it prints:
``States: N (1 initial)``, ``Transitions: M``, one ``Model checking: ...`` block per property with
its ``Result: ...``, and ``Error: ...`` lines: before the first property (a bad model or file)
a SpecError, inside a property's block that property's "unsupported" reason.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import tempfile
from fractions import Fraction
from pathlib import Path

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.engines.prism_text import is_constant_declaration, is_label_declaration, read_properties_file, split_name
from scmgc.engines.result import EngineModelStats, EnginePropertyResult, EngineResult

ENGINE = "prism-games"
#: Environment variable naming the PRISM-games executable (or its install folder).
PRISM_GAMES_ENV = "PRISM_GAMES"
INSTALL_HINT = (
    "install PRISM-games from https://www.prismmodelchecker.org/games/download.php and put "
    "`prism-games` on PATH, or set PRISM_GAMES=/path/to/prism-games/bin/prism"
)

_ERROR = re.compile(r"^Error: (.*)$")
_PROPERTY_LIST = re.compile(r"^\((\d+)\) (.*)$")
_MODEL_CHECKING = re.compile(r"^Model checking: (.*)$")
_RESULT = re.compile(r"^Result(?: \([^)]*\))?: (\S+)")
_CHECK_TIME = re.compile(r"^Time for model checking: ([0-9.eE+-]+) seconds")
_BUILD_TIME = re.compile(r"^Time for model construction: ([0-9.eE+-]+) seconds")
_TYPE = re.compile(r"^Type:\s+(\w+)")
_STATES = re.compile(r"^States:\s+(\d+)")
_TRANSITIONS = re.compile(r"^Transitions:\s+(\d+)")
_CHOICES = re.compile(r"^Choices:\s+(\d+)")
_CRASH = re.compile(r"^(?:Exception in thread .*|[\w.]+(?:Exception|Error)\b.*)$")


def find_prism_games() -> Path | None:
    """The PRISM-games executable: ``$PRISM_GAMES`` (a file, or an install folder with
    ``bin/prism``) if set, else ``prism-games`` on PATH; None when neither is there."""
    configured = os.environ.get(PRISM_GAMES_ENV)
    if configured:
        path = Path(configured).expanduser()
        if path.is_dir():
            path = path / "bin" / "prism"
        return path if path.is_file() and os.access(path, os.X_OK) else None
    found = shutil.which("prism-games")
    return Path(found) if found else None


def check_with_prism_games(
    model_path: Path,
    properties: Path | list[str],
    constants: dict[str, str] | None = None,
    *,
    timeout_s: float = 600.0,
    executable: Path | None = None,
) -> EngineResult:
    """Run PRISM-games on a model and a properties file (or a list of properties file items).

    A property PRISM-games rejects is reported unsupported with its reason, the others answered
    (when the rejection stops the whole file, the properties are checked one at a time). Raises
    SpecError when PRISM-games is not installed, runs past ``timeout_s``, or reports an ``Error:``
    about the model or a constant.
    """
    executable = executable or find_prism_games()
    if executable is None:
        configured = os.environ.get(PRISM_GAMES_ENV)
        problem = f"{PRISM_GAMES_ENV}={configured} is not an executable" if configured else "PRISM-games not found"
        raise SpecError(Diagnostic(problem, hint=INSTALL_HINT))
    if isinstance(properties, (str, Path)):
        items = None
        returncode, output = _run_prism_games(executable, model_path, Path(properties), constants, timeout_s)
    else:
        items = list(properties)
        returncode, output = _run_items(executable, model_path, items, constants, timeout_s)
    try:
        result = parse_prism_games_output(output)
    except SpecError:
        if not _properties_rejected(output):
            raise
        # One property PRISM-games cannot read (e.g. `<<>>` on a csg) fails the whole file:
        # check them one at a time, so each such property is reported with the tool's reason.
        if items is None:
            items = read_properties_file(Path(properties))
        return _one_at_a_time(executable, model_path, items, constants, timeout_s)
    if returncode != 0 and not any(p.unsupported is None for p in result.properties):
        last = next((line.strip() for line in reversed(output.splitlines()) if line.strip()), "no output")
        raise SpecError(f"PRISM-games exited with status {returncode}: {last}")
    return result


def _run_prism_games(executable: Path, model_path: Path, props_path: Path, constants: dict[str, str] | None,
                     timeout_s: float) -> tuple[int, str]:
    command = [str(executable), str(model_path), str(props_path)]
    if constants:
        command += ["-const", ",".join(f"{name}={value}" for name, value in constants.items())]
    return _run(command, timeout_s, model_path, executable)


def _run_items(executable: Path, model_path: Path, items: list[str], constants: dict[str, str] | None,
               timeout_s: float) -> tuple[int, str]:
    with tempfile.TemporaryDirectory(prefix="scmgc-prism-games-") as scratch:
        props_path = Path(scratch) / "properties.props"
        props_path.write_text("".join(f"{p.rstrip(';')};\n" for p in items), encoding="utf-8")
        return _run_prism_games(executable, model_path, props_path, constants, timeout_s)


def _properties_rejected(output: str) -> bool:
    """Whether PRISM-games read the model but stopped at an error in the properties file."""
    lines = output.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("Parsing properties file")), None)
    return start is not None and not any(_MODEL_CHECKING.match(line) for line in lines) and any(
        _ERROR.match(line) for line in lines[start:])


def _one_at_a_time(executable: Path, model_path: Path, items: list[str], constants: dict[str, str] | None,
                   timeout_s: float) -> EngineResult:
    declarations = [i for i in items if is_constant_declaration(i) or is_label_declaration(i)]
    results: list[EnginePropertyResult] = []
    model, build_time = None, 0.0
    for prop in (i for i in items if i not in declarations):
        _, output = _run_items(executable, model_path, declarations + [prop], constants, timeout_s)
        try:
            single = parse_prism_games_output(output)
        except SpecError as error:
            if not _properties_rejected(output):
                raise
            reason = "; ".join(d.message for d in error.diagnostics)
            results.append(EnginePropertyResult(prop, split_name(prop)[0], None, reason, 0.0))
            continue
        model, build_time = single.model or model, build_time + single.build_time_s
        results.extend(single.properties)
    return EngineResult(ENGINE, model, tuple(results), build_time)


def _run(command: list[str], timeout_s: float, model_path: Path, executable: Path) -> tuple[int, str]:
    """Run PRISM-games in its own process group: its launcher is a shell script that starts a
    JVM, and a timeout must stop the JVM too, not only the script."""
    try:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   start_new_session=True)
    except OSError as error:
        raise SpecError(Diagnostic(f"cannot run {executable}: {error}", hint=INSTALL_HINT)) from None
    try:
        output, _ = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        raise SpecError(Diagnostic(f"PRISM-games ran past {timeout_s:g} s on {model_path}",
                                   hint="give it more time, or check a smaller model")) from None
    return process.returncode, output


def parse_prism_games_output(text: str) -> EngineResult:
    """An EngineResult from PRISM-games' console output; SpecError holding every ``Error:``.

    >>> out = parse_prism_games_output('''1 property:
    ... (1) <<p1>>Pmax=? [ F "goal" ]
    ... Model checking: <<p1>>Pmax=? [ F "goal" ]
    ... Time for model construction: 0.1 seconds.
    ... Type:        SMG
    ... States:      3 (1 initial)
    ... Transitions: 4
    ... Choices:     4
    ... Time for model checking: 0.01 seconds.
    ... Result: 44/45 (exact)''')
    >>> out.model
    EngineModelStats(states=3, transitions=4, choices=4, model_type='smg')
    >>> out.properties[0].value
    0.9777777777777777
    """
    lines = text.splitlines()
    first_block = next((i for i, line in enumerate(lines) if _MODEL_CHECKING.match(line)), len(lines))
    errors = _errors(lines[:first_block])  # before any property: the model or the file is bad
    if errors:
        raise SpecError(tuple(Diagnostic(f"PRISM-games: {message}") for message in errors))
    listed = [m.group(2) for line in lines if (m := _PROPERTY_LIST.match(line))]
    blocks = _property_blocks(lines)
    # An error in every property's block alike is the model's (PRISM-games could not build it);
    # an error in some is those properties' own, reported for them alone.
    block_errors = {tuple(_errors(block)) for _, block in blocks}
    if blocks and len(block_errors) == 1 and (model_errors := block_errors.pop()):
        raise SpecError(tuple(Diagnostic(f"PRISM-games: {message}") for message in model_errors))
    # PRISM-games checks the properties in the order it lists them, one block each.
    properties = [_property_result(prop, block) for prop, block in blocks]
    properties += [
        EnginePropertyResult(prop, split_name(prop)[0], None, "PRISM-games printed no result for this property", 0.0)
        for prop in listed[len(blocks):]
    ]
    build_times = [float(m.group(1)) for line in lines if (m := _BUILD_TIME.match(line))]
    return EngineResult(ENGINE, _model_stats(lines), tuple(properties), sum(build_times))


def _errors(lines: list[str]) -> list[str]:
    """Each ``Error:`` message, with the lines that continue it up to the next blank line."""
    errors: list[str] = []
    for index, line in enumerate(lines):
        match = _ERROR.match(line)
        if match is None:
            continue
        message = [match.group(1).strip()]
        for follow in lines[index + 1 :]:
            if not follow.strip() or _ERROR.match(follow):
                break
            message.append(follow.strip())
        errors.append(" ".join(message))
    return errors


def _property_blocks(lines: list[str]) -> list[tuple[str, list[str]]]:
    """Each ``Model checking:`` block: the property as printed, and the lines after it."""
    blocks: list[tuple[str, list[str]]] = []
    for line in lines:
        match = _MODEL_CHECKING.match(line)
        if match is not None:
            blocks.append((match.group(1).strip(), []))
        elif blocks:
            blocks[-1][1].append(line)
    return blocks


def _property_result(prop: str, block: list[str]) -> EnginePropertyResult:
    name, _ = split_name(prop)
    times = [float(m.group(1)) for line in block if (m := _CHECK_TIME.match(line))]
    time_s = times[0] if times else 0.0
    results = [m.group(1) for line in block if (m := _RESULT.match(line))]
    if not results:
        crashes = [line.strip() for line in block if _CRASH.match(line.strip())]
        errors = _errors(block)
        reason = (f"PRISM-games: {errors[0]}" if errors else f"PRISM-games failed: {crashes[0]}" if crashes
                  else "PRISM-games printed no result for this property")
        return EnginePropertyResult(prop, name, None, reason, time_s)
    value = parse_value(results[0])
    if value is None:
        reason = f"PRISM-games result {results[0]!r} is not a single value"
        return EnginePropertyResult(prop, name, None, reason, time_s)
    return EnginePropertyResult(prop, name, value, None, time_s)


def parse_value(token: str) -> float | bool | None:
    """A PRISM result token as a value: ``true``, ``0.5``, ``1.6E-7``, ``44/45``, ``Infinity``.

    >>> [parse_value(t) for t in ("true", "1.5772293325415632E-6", "1/4", "Infinity", "[0.1,0.2]")]
    [True, 1.5772293325415632e-06, 0.25, inf, None]
    """
    if token in ("true", "false"):
        return token == "true"
    if token in ("Infinity", "-Infinity", "NaN"):
        return float(token.replace("Infinity", "inf").replace("NaN", "nan"))
    try:
        return float(Fraction(token)) if "/" in token else float(token)
    except (ValueError, ZeroDivisionError):
        return None


def _model_stats(lines: list[str]) -> EngineModelStats | None:
    """The last model built (PRISM-games rebuilds when constants change between properties)."""
    stats: EngineModelStats | None = None
    model_type = "unknown"
    for index, line in enumerate(lines):
        if match := _TYPE.match(line):
            model_type = match.group(1).lower()
        elif match := _STATES.match(line):
            following = lines[index + 1 : index + 4]
            transitions = _first(following, _TRANSITIONS)
            choices = _first(following, _CHOICES)
            stats = EngineModelStats(int(match.group(1)), transitions if transitions is not None else 0,
                                     choices, model_type)
    return stats


def _first(lines: list[str], pattern: re.Pattern[str]) -> int | None:
    for line in lines:
        if match := pattern.match(line):
            return int(match.group(1))
    return None
