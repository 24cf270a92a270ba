"""What the engine adapters need to know about PRISM model and properties text, read as text.

The external engines get the files scmgc wrote (or a user's own PRISM-games files); these helpers
read just enough of them to route each property: the model type, the player names, the coalitions
and names of properties, and the properties of a ``.props`` file one by one.
"""

from __future__ import annotations

import re
from pathlib import Path

#: PRISM's model-type keywords (and their old synonyms) mapped to the name scmgc reports.
MODEL_TYPES = {
    "dtmc": "dtmc",
    "probabilistic": "dtmc",
    "ctmc": "ctmc",
    "stochastic": "ctmc",
    "mdp": "mdp",
    "nondeterministic": "mdp",
    "pomdp": "pomdp",
    "pta": "pta",
    "popta": "popta",
    "ma": "ma",
    "smg": "smg",
    "csg": "csg",
    "tptg": "tptg",
}

_LINE_COMMENT = re.compile(r"//[^\n]*")
_MODEL_TYPE = re.compile(r"^\s*(" + "|".join(MODEL_TYPES) + r")\b", re.MULTILINE)
_PLAYER = re.compile(r"^\s*player\s+(\w+)", re.MULTILINE)
_COALITION = re.compile(r"<<\s*([^<>]*?)\s*>>")
_NAME = re.compile(r'^\s*"([^"]+)"\s*:\s*')
#: A coalition, the operator after it, and the operator's bound relation when it has one.
_BOUNDED_COALITION = re.compile(r'<<[^<>]*>>\s*(P|R(?:\{[^}]*\})?)(?:(?=\s*(>=|>|<=|<)))?')


def strip_comments(text: str) -> str:
    """Drop ``//`` comments (PRISM has no other kind).

    >>> strip_comments('mdp // a comment\\nmodule m')
    'mdp \\nmodule m'
    """
    return _LINE_COMMENT.sub("", text)


def model_type(text: str) -> str | None:
    """The model type a PRISM model declares, e.g. ``"smg"``; None if it declares none.

    >>> model_type('// csg of two robots\\ncsg\\nplayer p1 r1 endplayer')
    'csg'
    """
    match = _MODEL_TYPE.search(strip_comments(text))
    return MODEL_TYPES[match.group(1)] if match else None


def player_names(text: str) -> tuple[str, ...]:
    """The players of a PRISM-games model, in declaration order (rPATL index 1 is the first).

    >>> player_names('smg\\nplayer p1 [a] endplayer\\nplayer p2\\n  m2\\nendplayer')
    ('p1', 'p2')
    """
    return tuple(_PLAYER.findall(strip_comments(text)))


def split_name(prop: str) -> tuple[str | None, str]:
    """A property's name (``"name": ...``) and the formula after it.

    >>> split_name('"safe": <<p1>> P>=1 [ G !"crash" ]')
    ('safe', '<<p1>> P>=1 [ G !"crash" ]')
    >>> split_name('Pmax=? [ F "goal" ]')
    (None, 'Pmax=? [ F "goal" ]')
    """
    match = _NAME.match(prop)
    if match is None:
        return None, prop.strip()
    return match.group(1), prop[match.end() :].strip()


def coalitions(prop: str) -> list[tuple[str, ...]]:
    """The members of every coalition operator in a property, as written (names or 1-based indices).

    >>> coalitions('<<p1, 2>> Pmax=? [ F <<>> P>0 [ X "a" ] ]')
    [('p1', '2'), ()]
    """
    return [tuple(m.strip() for m in group.split(",") if m.strip()) for group in _COALITION.findall(prop)]


def drop_coalitions(prop: str) -> str:
    """The property for a model seen as one MDP whose every choice belongs to the coalition.

    A coalition with a bound asks whether *some* joint strategy meets it, while a bound without
    coalition means *every* scheduler of an MDP does; so ``<<C>> P>=b`` becomes ``Pmax>=b`` and
    ``<<C>> P<=b`` becomes ``Pmin<=b`` (likewise ``R``). ``min``/``max`` already written stay.

    >>> drop_coalitions('"P1": <<player1,player2>> Pmax=? [ F "goal" ]')
    '"P1": Pmax=? [ F "goal" ]'
    >>> drop_coalitions('<<p1,p2>> P>=0.9 [ F "goal" ] & <<p1,p2>> R{"cost"}<=2 [ C<=5 ]')
    'Pmax>=0.9 [ F "goal" ] & R{"cost"}min<=2 [ C<=5 ]'
    """
    return _BOUNDED_COALITION.sub(_optimise_for_bound, prop).strip()


def _optimise_for_bound(match: re.Match[str]) -> str:
    operator, relation = match.group(1), match.group(2)
    if relation is None:
        return operator
    return operator + ("max" if relation.startswith(">") else "min")


def is_constant_declaration(item: str) -> bool:
    """Whether a properties-file item declares a constant (``const int k;``) rather than a property."""
    return re.match(r"\s*const\b", item) is not None


def is_label_declaration(item: str) -> bool:
    """Whether a properties-file item declares a label (``label "near" = x<2;``)."""
    return re.match(r"\s*label\b", item) is not None


def split_properties(text: str) -> list[str]:
    """The items of a PRISM properties file: properties and ``const`` declarations, comments dropped.

    Items end at ``;`` or at a line break outside brackets, as in PRISM's own parser.

    >>> split_properties('const int k;\\n// RESULT: 0.5\\nPmax=? [ F<=k "a" ]\\n\\nP>=1 [ G\\n  "safe" ];')
    ['const int k', 'Pmax=? [ F<=k "a" ]', 'P>=1 [ G\\n  "safe" ]']
    """
    items: list[str] = []
    current: list[str] = []
    depth = 0
    for char in strip_comments(text):
        depth += (char in "([{") - (char in ")]}")
        if char == ";" or (char == "\n" and depth <= 0):
            items.append("".join(current).strip())
            current = []
        else:
            current.append(char)
    items.append("".join(current).strip())
    return [item for item in items if item]


def read_properties_file(path: Path) -> list[str]:
    """The items of a properties file on disk (see :func:`split_properties`)."""
    return split_properties(Path(path).read_text(encoding="utf-8"))
