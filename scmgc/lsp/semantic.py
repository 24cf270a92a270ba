"""Semantic tokens: what each word is, from the index (a robot, a label, a constant...) rather
than from its spelling, so that `collision` the cost and `collision(r, others)` the predicate
look different. Layout grids are left to the TextMate grammar.

>>> from scmgc.syntax.parser import parse_text
>>> from scmgc.lsp.index import build_index
>>> text = "const n = 2\\nlabel big = n > 1\\n"
>>> data = semantic_tokens(text, "m.scmg", build_index(parse_text(text, "m.scmg"), {"m.scmg": text}))
>>> [(data[i], data[i + 1], data[i + 2], TOKEN_TYPES[data[i + 3]]) for i in range(0, len(data), 5)]
[(0, 0, 5, 'keyword'), (0, 6, 1, 'variable'), (0, 4, 1, 'number'), (1, 0, 5, 'keyword'), (0, 6, 3, 'macro'), (0, 6, 1, 'variable'), (0, 4, 1, 'number')]
"""

from __future__ import annotations

from lsprotocol import types as T

from scmgc.lsp.index import Index
from scmgc.syntax.tokens import KEYWORDS, OPERATORS, tokenize
from scmgc.warehouse.model import BUILTIN_PREDICATES

TOKEN_TYPES = ["keyword", "variable", "function", "property", "number", "string", "comment", "operator",
               "enumMember", "namespace", "class", "event", "struct", "macro", "parameter"]
TOKEN_MODIFIERS = ["declaration", "readonly", "defaultLibrary"]
LEGEND = T.SemanticTokensLegend(token_types=TOKEN_TYPES, token_modifiers=TOKEN_MODIFIERS)
_OF_KIND = {"constant": "variable", "variable": "variable", "formula": "function", "label": "macro",
            "robot": "struct", "player": "class", "zone": "enumMember", "cost": "event", "reward": "event",
            "module": "namespace", "layout": "namespace", "property": "property"}


def semantic_tokens(text: str, file: str, index: Index | None) -> list[int]:
    defs = index.definitions if index is not None else {}
    occurrences = {(o.line, o.column): o for o in index.occurrences if o.file == file} if index is not None else {}
    spans: list[tuple[int, int, int, str, int]] = []  # line0, col0, length, type, modifiers
    for tok in tokenize(text):
        kind, mods = None, 0
        if tok.kind in ("comment", "block_comment"):
            for n, part in enumerate(tok.text.split("\n")):
                if part:
                    spans.append((tok.line - 1 + n, tok.column - 1 if n == 0 else 0, len(part), "comment", 0))
            continue
        if tok.kind == "number":
            kind = "number"
        elif tok.kind == "string":
            occ = occurrences.get((tok.line, tok.column + 1))
            kind = _OF_KIND[defs[occ.name].kind] if occ is not None else "string"
        elif tok.kind in ("name", "primed"):
            occ = occurrences.get((tok.line, tok.column))
            if occ is not None:
                kind = _OF_KIND[defs[occ.name].kind]
                mods = 1 if occ.is_definition else 0
                mods |= 2 if defs[occ.name].kind == "constant" else 0
            elif tok.text in BUILTIN_PREDICATES:
                kind, mods = "function", 4
            elif tok.text in OPERATORS:
                kind = "operator"
            elif tok.text in KEYWORDS:
                kind = "keyword"
            else:
                kind = "variable"
        elif tok.kind == "op" and tok.text in ("<<", ">>"):
            kind = "operator"
        if kind is not None:
            spans.append((tok.line - 1, tok.column - 1, len(tok.text), kind, mods))
    return _encoded(spans)


def _encoded(spans: list[tuple[int, int, int, str, int]]) -> list[int]:
    data: list[int] = []
    line = col = 0
    for ln, c, length, kind, mods in spans:
        data += [ln - line, c - col if ln == line else c, length, TOKEN_TYPES.index(kind), mods]
        line, col = ln, c
    return data
