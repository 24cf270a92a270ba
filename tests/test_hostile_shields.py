"""Shield files a hostile or careless user hands over: corrupt, truncated, tampered or foreign.
Each is refused by ``Shield.load`` (the run-time entry point: ``train``, ``verify-policy`` and
``simulate`` read a file given with ``--shield-file`` through it) with one ShieldError line naming the file and the array, never a raw BadZipFile, KeyError or
IndexError, and never a shield that answers wrongly."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from scmgc.frontend import load_game
from scmgc.refine.examples import SMALL_GENERIC_SPEC, write_example
from scmgc.shield import Shield, ShieldError, shield_for_game
from scmgc.shield.provenance import provenance_of


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> tuple[Path, dict[str, np.ndarray], object]:
    """A real shield of the 4x3 two-robot example, its file, its arrays and its game."""
    folder = tmp_path_factory.mktemp("shield")
    game = load_game(write_example(folder))
    path = shield_for_game(game).save(folder / "good.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return path, arrays, game


def _tampered(tmp_path: Path, arrays: dict[str, np.ndarray], edit: Callable[[dict], None]) -> Path:
    changed = {k: v.copy() for k, v in arrays.items()}
    edit(changed)
    path = tmp_path / "tampered.npz"
    np.savez_compressed(path, **changed)
    return path


def _swap_rows(a: dict) -> None:
    a["states"][[0, 1]] = a["states"][[1, 0]]


def _set(name: str, index, value) -> Callable[[dict], None]:
    def edit(a: dict) -> None:
        a[name][index] = value
    return edit


TAMPERED = [
    ("missing joint", lambda a: a.pop("joint"), "lacks the array joint"),
    ("missing two", lambda a: (a.pop("lows"), a.pop("offsets")), "lacks the arrays lows, offsets"),
    ("bounds out of order", lambda a: a.update(lows=a["highs"] + 1), "array `lows` puts `r1_x`'s lower bound 4 above"),
    ("states as floats", lambda a: a.update(states=a["states"].astype(float)),
     "array `states` holds integers in 2 dimensions, not float64"),
    ("variables as numbers", lambda a: a.update(variables=np.arange(7)), "array `variables` holds text in 1 dimension"),
    ("horizon as a list", lambda a: a.update(horizon=np.array([3])), "array `horizon` holds integers, not int64 of shape (1,)"),
    ("a variable short", lambda a: a.update(lows=a["lows"][:-1]), "array `lows` has 6 entries, but there are 7 variables"),
    ("a state column short", lambda a: a.update(states=a["states"][:, :-1]), "array `states` has 6 columns, but there are 7"),
    ("a state off the grid", _set("states", (3, 0), 99), "array `states` row 3 lies outside the variables' bounds"),
    ("states unsorted", _swap_rows, "array `states` is not sorted lexicographically without repeats"),
    ("offsets short", lambda a: a.update(offsets=a["offsets"][:-1]), "array `offsets` has 264 entries, but there are 264 states"),
    ("offsets past the joint actions", _set("offsets", -1, 10**6), "array `offsets` must rise from 0 to the"),
    ("offsets falling", _set("offsets", 5, 0), "array `offsets` must rise from 0"),
    ("a joint action past the player's", _set("joint", (2, 1), 6), "array `joint` gives player player2 action 6 (row 2); it has 6 actions"),
    ("a joint action below idle", _set("joint", (0, 0), -7), "array `joint` gives player player1 action -7 (row 0)"),
    ("action offsets off", _set("action_offsets", 1, 40), "array `action_offsets` must rise from 0 to the 12 action names"),
    ("a player named twice", lambda a: a.update(players=np.array(["player1", "player1"])), "array `players` names one twice"),
    ("horizon below -1", lambda a: a.update(horizon=np.int64(-5)), "array `horizon` is -5"),
    ("a state space past int64", lambda a: a.update(highs=a["highs"] + 2**40),
     "array `highs` spans more states than int64 codes can number"),
]


@pytest.mark.parametrize("name, edit, expected", TAMPERED, ids=[c[0] for c in TAMPERED])
def test_a_tampered_shield_is_refused_naming_the_array(tmp_path, saved, name, edit, expected):
    _, arrays, _ = saved
    path = _tampered(tmp_path, arrays, edit)
    before = path.read_bytes()
    with pytest.raises(ShieldError) as info:
        Shield.load(path)
    (diag,) = info.value.diagnostics
    assert diag.message.startswith(f"shield `{path}`"), diag.message
    assert expected in diag.message, diag.message
    assert path.read_bytes() == before


@pytest.fixture(scope="module")
def recorded(saved, tmp_path_factory) -> dict[str, np.ndarray]:
    """The arrays of the same shield saved with its provenance, as `scmgc shield` writes it."""
    path, _, game = saved
    target = tmp_path_factory.mktemp("recorded") / "recorded.npz"
    Shield.load(path).save(target, provenance_of("ab" * 32, {}, game, "full", None))
    with np.load(target, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _provenance(edit: Callable[[dict], object]) -> Callable[[dict], None]:
    def change(a: dict) -> None:
        fields = json.loads(str(a["provenance"]))
        a["provenance"] = np.array(edit(fields) or json.dumps(fields))
    return change


def _drop_first_state(a: dict) -> None:
    first = int(a["offsets"][1])
    a.update(states=a["states"][1:], offsets=a["offsets"][1:] - first, joint=a["joint"][first:])


#: A shield whose arrays still look right, or whose record of its making was edited.
TAMPERED_RECORDED = [
    ("a joint action swapped for another valid one", _set("joint", (0, 0), 5),
     "its arrays do not have the sha256 its provenance records"),
    ("a state dropped, the other arrays made to fit", _drop_first_state,
     "its arrays do not have the sha256 its provenance records"),
    ("provenance as numbers", lambda a: a.update(provenance=np.arange(3)), "array `provenance` holds text"),
    ("provenance not JSON", lambda a: a.update(provenance=np.array("{spec")), "array `provenance` is not JSON"),
    ("provenance without a field", _provenance(lambda f: f.pop("game") and None),
     "array `provenance` is not a JSON object with the fields"),
    ("provenance with a bad digest", _provenance(lambda f: f.update(spec_sha256="../x")),
     "field `spec_sha256` is not 64 lowercase hex digits"),
    ("provenance with an unknown kind", _provenance(lambda f: f.update(kind="trusted")), "field `kind` is not one of"),
]


@pytest.mark.parametrize("name, edit, expected", TAMPERED_RECORDED, ids=[c[0] for c in TAMPERED_RECORDED])
def test_a_shield_tampered_behind_its_provenance_is_refused(tmp_path, recorded, name, edit, expected):
    path = _tampered(tmp_path, recorded, edit)
    with pytest.raises(ShieldError) as info:
        Shield.load(path)
    (diag,) = info.value.diagnostics
    assert diag.message.startswith(f"shield `{path}`") and expected in diag.message, diag.message


def test_the_recorded_file_loads_with_its_provenance(tmp_path, recorded):
    path = _tampered(tmp_path, recorded, lambda a: None)
    assert Shield.load(path).provenance.spec_sha256 == "ab" * 32


def _truncated(good: bytes) -> bytes:
    return good[: len(good) // 2]


def _flipped(good: bytes) -> bytes:
    """A byte of a compressed member changed: the zip's checksum (or inflate) notices."""
    body = bytearray(good)
    body[len(body) // 3] ^= 0xFF
    return bytes(body)


def _npy(good: bytes) -> bytes:
    out = io.BytesIO()
    np.save(out, np.arange(5))
    return out.getvalue()


def _member(name: str, header: dict, payload: bytes = b"") -> bytes:
    """A zip holding one .npy member with ``header`` (shape/dtype declared) and ``payload``."""
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(npy, header)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(name, npy.getvalue() + payload)
    return out.getvalue()


CORRUPT = [
    ("empty", lambda good: b"", "cannot read shield"),
    ("text", lambda good: b"not a shield at all\n", "cannot read shield"),
    ("truncated", _truncated, "cannot read shield"),
    ("a flipped byte", _flipped, "cannot read shield"),
    ("a bare .npy", _npy, "cannot read shield"),
    ("a zip bomb's header", lambda good: _member("states.npy", {"descr": "<i8", "fortran_order": False,
                                                                "shape": (10**12, 7)}),
     "declares 56,000,000,000,000 bytes of arrays; scmgc reads shields of at most"),
    ("a pickled member", lambda good: _member("states.npy", {"descr": "|O", "fortran_order": False, "shape": (1,)},
                                              b"\x80\x04N."),
     "array `states` holds Python objects; a shield holds integers and text only"),
]


@pytest.mark.parametrize("name, content, expected", CORRUPT, ids=[c[0] for c in CORRUPT])
def test_a_corrupt_shield_file_is_refused_naming_the_file(tmp_path, saved, name, content, expected):
    good, _, _ = saved
    path = tmp_path / "corrupt.npz"
    path.write_bytes(content(good.read_bytes()))
    with pytest.raises(ShieldError) as info:
        Shield.load(path)
    (diag,) = info.value.diagnostics
    assert f"shield `{path}`" in diag.message and expected in diag.message, diag.message
    assert "\n" not in diag.message and len(diag.message) < 300


def test_a_missing_shield_file_is_named(tmp_path):
    with pytest.raises(ShieldError, match="cannot read shield `.*nothing.npz`: the file does not exist"):
        Shield.load(tmp_path / "nothing.npz")


def test_the_good_file_loads_and_fits_its_game(saved):
    path, _, game = saved
    shield = Shield.load(path, game=game)
    assert shield.n_states == 264 and shield.players == ("player1", "player2")


@pytest.mark.parametrize("change, expected", [
    # the same grid with a robot of capacity 2: `r1_load` ranges over [0..2]
    (lambda text: text.replace("robot r1 at (0, 0)", "robot r1 at (0, 0) capacity 2"),
     "`r1_load` ranges over [0..1] in the shield but [0..2] in the game"),
])
def test_a_shield_of_another_game_is_refused(tmp_path, saved, change, expected):
    from scmgc.refine.examples import SMALL_SPEC

    path, _, _ = saved
    other = load_game(write_example(tmp_path, change(SMALL_SPEC)))
    with pytest.raises(ShieldError) as info:
        Shield.load(path, game=other)
    assert f"shield `{path}` is not a shield of `{other.name}`: {expected}" in info.value.diagnostics[0].message


def test_a_shield_of_a_game_with_other_players_is_refused(tmp_path, saved):
    path, _, _ = saved
    generic = load_game(write_example(tmp_path, SMALL_GENERIC_SPEC))
    with pytest.raises(ShieldError, match="is not a shield of"):
        Shield.load(path, game=generic)
