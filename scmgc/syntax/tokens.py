"""A lossless tokenizer of ``.scmg`` text for editor tooling (formatter, semantic tokens, name
index). The Lark parser's contextual lexer drops comments and needs parser states; editors need
every character, comments included, with positions, and must work on text that does not parse.
The token classes mirror ``grammars/scmg.lark``'s terminals.

>>> [(t.kind, t.text) for t in tokenize('label a = r1.x >= 2 // c') if t.kind != "space"]
[('name', 'label'), ('name', 'a'), ('op', '='), ('name', 'r1'), ('op', '.'), ('name', 'x'), ('op', '>='), ('number', '2'), ('comment', '// c')]
>>> tokenize('x\\n  "s"')[2].line, tokenize('x\\n  "s"')[3].column
(2, 3)
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_TOKEN = re.compile(
    r'(?P<grid>"""(?:.|\n)*?""")'
    r'|(?P<string>"[^"\n]*")'
    r"|(?P<comment>//[^\n]*)"
    r"|(?P<block_comment>/\*(?:.|\n)*?\*/)"
    r"|(?P<primed>[A-Za-z_][A-Za-z0-9_]*')"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<number>[0-9]+\.[0-9]+(?:[eE][+-]?[0-9]+)?|[0-9]+[eE][+-]?[0-9]+|[0-9]+)"
    r"|(?P<newline>\n)"
    r"|(?P<space>[ \t\r\f]+)"
    r"|(?P<op><<|>>|->|=>|<=>|<=|>=|!=|=\?|\.\.|[-+*/=<>!&|?:;,.()\[\]{}])"
    r"|(?P<error>.)",
    re.DOTALL,
)

#: Words the grammar treats as keywords somewhere (the contextual lexer lets most double as names).
KEYWORDS = frozenset(
    "scmg const int double bool targets include layout parametric zone robot at facing capacity kinematics "
    "player shelves requests cost limit reward discount model keep drop forbid when train label formula "
    "property safety functional expect module endmodule global init endinit endplayer rewards endrewards "
    "any all true false and or not min max".split()
)
#: The words that start a top-level declaration.
ITEM_KEYWORDS = frozenset(
    "scmg const targets include layout zone robot kinematics player shelves requests cost reward discount "
    "label formula property safety functional model forbid train module global init rewards".split()
)
#: Blocks that span lines, by opening keyword: the keyword that closes them.
BLOCK_CLOSERS = {"module": "endmodule", "player": "endplayer", "rewards": "endrewards", "init": "endinit"}
#: Bracket depth change of each bracket token.
BRACKETS = {"(": 1, "[": 1, "{": 1, "<<": 1, ")": -1, "]": -1, "}": -1, ">>": -1}
#: rPATL operator words.
OPERATORS = frozenset("P Pmin Pmax R Rmin Rmax X U F G C I".split())


@dataclass(frozen=True)
class Token:
    """One token; ``line``/``column`` 1-based, ``offset`` 0-based into the text."""

    kind: str  # grid string comment block_comment primed name number newline space op error
    text: str
    offset: int
    line: int
    column: int

    @property
    def end_line(self) -> int:
        return self.line + self.text.count("\n")

    @property
    def end_column(self) -> int:
        """The column just after the token (on ``end_line``)."""
        if "\n" in self.text:
            return len(self.text) - self.text.rfind("\n")
        return self.column + len(self.text)


def tokenize(text: str) -> list[Token]:
    """Every token of ``text``, whitespace and comments included, in order (total: never fails)."""
    out: list[Token] = []
    line, line_start = 1, 0
    for m in _TOKEN.finditer(text):
        kind = m.lastgroup or "error"
        start = m.start()
        out.append(Token(kind, m.group(), start, line, start - line_start + 1))
        newlines = m.group().count("\n")
        if newlines:
            line += newlines
            line_start = start + m.group().rfind("\n") + 1
    return out


def significant(tokens: list[Token]) -> list[Token]:
    """The tokens the parser sees (no whitespace, no comments)."""
    return [t for t in tokens if t.kind not in ("space", "newline", "comment", "block_comment")]


def block_closer(code: list[Token]) -> str | None:
    """The closing keyword when ``code`` (a line's significant tokens) opens a multi-line
    ``module``/``player``/``rewards``/``init`` block, else None.

    >>> block_closer(significant(tokenize("module robot1"))), block_closer(significant(tokenize("player p = r1")))
    ('endmodule', None)
    """
    if not code or code[0].text not in BLOCK_CLOSERS:
        return None
    if code[0].text in ("module", "player") and len(code) > 2 and code[2].text == "=":
        return None  # `module m2 = m1 [...] endmodule`, `player p = r1, r2`: not blocks
    if code[0].text == "init" and code[-1].text == ";":
        return None  # `init 0;`: a variable's initial value continued from the line above
    closer = BLOCK_CLOSERS[code[0].text]
    return None if any(t.text == closer for t in code) else closer


def bracket_change(code: list[Token]) -> int:
    return sum(BRACKETS.get(t.text, 0) for t in code if t.kind == "op")
