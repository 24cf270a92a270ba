"""Reading ``shield.npz`` as untrusted data: every array checked before a shield is made of it.

A shield file is shared and downloaded like a run folder; a corrupt or tampered one must be a
:class:`SpecError` naming the file and the array, never a raw ``BadZipFile``, ``KeyError`` or
``IndexError``, and never a shield that answers wrongly (bounds out of order, states unsorted,
offsets past the joint actions). What is checked, in order:

1. the container: a zip of ``.npy`` members (no pickles), each member's header read first, so a
   declared size past :data:`MAX_SHIELD_BYTES` is refused before anything is decompressed;
2. each array: present, of its kind (integers or text), of its number of dimensions, of the size
   the others fix (``lows`` one per variable, ``offsets`` one more than the states, ...);
3. their ranges and order: ``lows <= highs``, the state space's codes within int64, every state
   inside the bounds, states sorted and distinct, offsets starting at 0, monotone and ending at
   the number of joint actions, every joint action an action of its player or -1 (idle), the
   horizon -1 or more, names distinct;
4. with a game (:func:`check_against_game`): the same variables with the same bounds, the same
   players with the same actions, in the same order.

5. the optional ``provenance`` (scmgc/shield/provenance.py): one JSON text, its fields checked, and
   the digest it records equal to that of the arrays read (an edited array is refused).

Arrays the format does not name are ignored (a later format may add some).
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from scmgc.diagnostics import SpecError
from scmgc.shield.provenance import PROVENANCE_ARRAY, Provenance, arrays_sha256, parse

#: The most bytes a shield file's arrays may declare (a whole-warehouse shield is a few MB).
MAX_SHIELD_BYTES = 4 * 2**30

#: Every array the format names: (kind, number of dimensions); kinds "int" or "text".
ARRAYS: dict[str, tuple[str, int]] = {
    "variables": ("text", 1), "lows": ("int", 1), "highs": ("int", 1), "states": ("int", 2),
    "offsets": ("int", 1), "joint": ("int", 2), "players": ("text", 1), "action_names": ("text", 1),
    "action_offsets": ("int", 1), "horizon": ("int", 0), "properties": ("text", 1),
}


#: The .npy header versions numpy writes, by their public readers.
HEADER_READERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    """The file's arrays, each checked (1-3 of the module docstring); a SpecError otherwise."""
    where = f"shield `{path}`"
    _check_headers(path, where)
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [name for name in ARRAYS if name not in data.files]
            if missing:
                raise SpecError(f"{where} lacks the array{'s' if len(missing) > 1 else ''} {', '.join(missing)}",
                                hint="a shield file is what `scmgc shield` writes (docs/refinement.md, Shields)")
            arrays = {name: data[name] for name in ARRAYS}
            if PROVENANCE_ARRAY in data.files:
                arrays[PROVENANCE_ARRAY] = data[PROVENANCE_ARRAY]
    except SpecError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, MemoryError) as err:
        raise SpecError(f"cannot read {where}: {_first_line(err)}",
                        hint="the file is corrupt or not a shield; write it again with `scmgc shield`") from None
    for name, (kind, ndim) in ARRAYS.items():
        _check_kind(where, name, arrays[name], kind, ndim)
    _check_consistency(where, arrays)
    if PROVENANCE_ARRAY in arrays:
        _check_kind(where, PROVENANCE_ARRAY, arrays[PROVENANCE_ARRAY], "text", 0)
    return arrays


def read_provenance(arrays: dict[str, np.ndarray], where: str) -> Provenance | None:
    """The file's provenance (None when it has none), checked against the arrays it describes."""
    if PROVENANCE_ARRAY not in arrays:
        return None
    prov = parse(str(arrays[PROVENANCE_ARRAY]), where)
    if prov.arrays_sha256 != arrays_sha256(arrays, ARRAYS):
        raise SpecError(f"{where}: its arrays do not have the sha256 its provenance records (an array was edited "
                        f"after the file was written)", hint="write it again with `scmgc shield SPEC -o FILE`")
    return prov


def _first_line(err: BaseException) -> str:
    return (str(err).splitlines() or [type(err).__name__])[0][:200]


def _check_headers(path: Path, where: str) -> None:
    """Each member's declared shape and dtype, read from its ``.npy`` header before anything is
    decompressed: a member declaring more than :data:`MAX_SHIELD_BYTES` is refused."""
    try:
        with zipfile.ZipFile(path) as archive:
            total = 0
            for info in archive.infolist():
                with archive.open(info) as member:
                    version = np.lib.format.read_magic(member)
                    if version not in HEADER_READERS:
                        raise ValueError(f"member {info.filename[:60]} is a .npy of version {version}")
                    shape, _, dtype = HEADER_READERS[version](member)
                if dtype.hasobject:
                    raise SpecError(f"{where}: array `{info.filename.removesuffix('.npy')[:60]}` holds Python "
                                    f"objects; a shield holds integers and text only (no pickles)")
                total += int(np.prod(shape, dtype=object)) * dtype.itemsize
            if total > MAX_SHIELD_BYTES:
                raise SpecError(f"{where} declares {total:,} bytes of arrays; scmgc reads shields of at most "
                                f"{MAX_SHIELD_BYTES:,} bytes")
    except SpecError:
        raise
    except FileNotFoundError:
        raise SpecError(f"cannot read {where}: the file does not exist") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, RuntimeError) as err:
        raise SpecError(f"cannot read {where}: {_first_line(err)}",
                        hint="the file is corrupt or not a shield; write it again with `scmgc shield`") from None


def _check_kind(where: str, name: str, a: np.ndarray, kind: str, ndim: int) -> None:
    ok = a.dtype.kind in "iu" if kind == "int" else a.dtype.kind == "U"
    if not ok or a.ndim != ndim:
        want = ("integers" if kind == "int" else "text") + ("" if ndim == 0 else f" in {ndim} dimension{'s' * (ndim > 1)}")
        shape = "a scalar" if a.ndim == 0 else f"shape {a.shape}"
        raise SpecError(f"{where}: array `{name}` holds {want}, not {a.dtype} of {shape}")


def _fail(where: str, name: str, message: str) -> None:
    raise SpecError(f"{where}: array `{name}` {message}", hint="the file is corrupt or was edited; write it again "
                                                               "with `scmgc shield`")


def _check_consistency(where: str, a: dict[str, np.ndarray]) -> None:
    n_vars, n_players = len(a["variables"]), len(a["players"])
    for name in ("lows", "highs"):
        if len(a[name]) != n_vars:
            _fail(where, name, f"has {len(a[name])} entries, but there are {n_vars} variables")
    for name in ("variables", "players"):
        if len(set(a[name].tolist())) != len(a[name]):
            _fail(where, name, "names one twice")
    lows, highs = a["lows"].astype(np.int64), a["highs"].astype(np.int64)
    bad = np.flatnonzero(lows > highs)
    if len(bad):
        i = int(bad[0])
        _fail(where, "lows", f"puts `{a['variables'][i]}`'s lower bound {lows[i]} above its upper bound {highs[i]}")
    size = 1
    for lo, hi in zip(lows.tolist(), highs.tolist()):
        size *= hi - lo + 1
    if size >= 2**63:
        _fail(where, "highs", "spans more states than int64 codes can number")
    S = a["states"]
    if S.shape[1] != n_vars:
        _fail(where, "states", f"has {S.shape[1]} columns, but there are {n_vars} variables")
    outside = np.flatnonzero(((S < lows) | (S > highs)).any(axis=1)) if len(S) else []
    if len(outside):
        _fail(where, "states", f"row {int(outside[0])} lies outside the variables' bounds")
    radix = highs - lows + 1
    strides = np.array([int(np.prod(radix[i + 1:], dtype=object)) for i in range(n_vars)], dtype=np.int64)
    codes = ((S.astype(np.int64) - lows) * strides).sum(axis=1)
    if len(codes) > 1 and not (np.diff(codes) > 0).all():
        _fail(where, "states", "is not sorted lexicographically without repeats (lookups would miss states)")
    offsets, joint = a["offsets"], a["joint"]
    if len(offsets) != len(S) + 1:
        _fail(where, "offsets", f"has {len(offsets)} entries, but there are {len(S)} states (it needs {len(S) + 1})")
    if offsets[0] != 0 or offsets[-1] != len(joint) or (np.diff(offsets) < 0).any():
        _fail(where, "offsets", f"must rise from 0 to the {len(joint)} joint actions without falling")
    if joint.shape[1] != n_players:
        _fail(where, "joint", f"has {joint.shape[1]} columns, but there are {n_players} players")
    ao = a["action_offsets"]
    if (len(ao) != n_players + 1 or ao[0] != 0 or ao[-1] != len(a["action_names"]) or (np.diff(ao) < 0).any()):
        _fail(where, "action_offsets", f"must rise from 0 to the {len(a['action_names'])} action names without "
                                       f"falling, one entry per player and one more")
    for i in range(n_players):
        n_actions = int(ao[i + 1] - ao[i])
        column = joint[:, i]
        wrong = np.flatnonzero((column < -1) | (column >= n_actions))
        if len(wrong):
            _fail(where, "joint", f"gives player {a['players'][i]} action {int(column[wrong[0]])} (row "
                                  f"{int(wrong[0])}); it has {n_actions} actions (-1: idle)")
    if int(a["horizon"]) < -1:
        _fail(where, "horizon", f"is {int(a['horizon'])}; a horizon is -1 (forever) or a number of steps")


def check_against_game(shield: Any, game, where: str) -> None:
    """``shield`` is one of ``game``: the same variables and bounds, players and actions, in order."""
    from scmgc.verify.kernel import Kernel

    k = Kernel(game)
    if game.model_type != "csg":
        raise SpecError(f"{where} is a csg's shield; the game is a {game.model_type}")
    problems = []
    if tuple(shield.variables) != tuple(k.variables):
        problems.append(f"its variables ({', '.join(shield.variables)}) are not the game's ({', '.join(k.variables)})")
    elif not (np.array_equal(shield.lows, k.lows) and np.array_equal(shield.highs, k.highs)):
        i = int(np.flatnonzero((shield.lows != k.lows) | (shield.highs != k.highs))[0])
        problems.append(f"`{k.variables[i]}` ranges over [{shield.lows[i]}..{shield.highs[i]}] in the shield but "
                        f"[{k.lows[i]}..{k.highs[i]}] in the game")
    if tuple(shield.players) != tuple(k.agents):
        problems.append(f"its players ({', '.join(shield.players)}) are not the game's ({', '.join(k.agents)})")
    elif tuple(shield.player_actions) != tuple(k.agent_actions):
        i = next(i for i, (x, y) in enumerate(zip(shield.player_actions, k.agent_actions)) if x != y)
        problems.append(f"player {k.agents[i]}'s actions ({', '.join(shield.player_actions[i])}) are not the game's "
                        f"({', '.join(k.agent_actions[i])})")
    if problems:
        raise SpecError(f"{where} is not a shield of `{game.name}`: {problems[0]}",
                        hint="build the shield from this spec with `scmgc shield`")
