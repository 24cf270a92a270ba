"""Where every name of a spec is declared and used, across its includes: the index behind
go-to-definition, references, rename, hover, the outline and semantic tokens.

Declarations come from the AST (each item's span says where it starts; its name is the first
name after the keyword). Uses come from the tokens of each file: every name, quoted label
(``"safe"``, ``R{"collision"}``) or primed variable (``x'``) that names a declaration, except
the attribute after a dot (``r1.x``), a call's function (``at(...)``) and names bound by a
quantifier (``any r: ...``) or a cost's parameter (``cost c(r) = ...``) inside their scope.

>>> from scmgc.syntax.parser import parse_text
>>> text = "scmg m\\nconst n = 2\\nlabel big = n > 1\\nproperty p: P=? [F big]\\n"
>>> index = build_index(parse_text(text, "m.scmg"), {"m.scmg": text})
>>> [(o.line, o.column, o.is_definition) for o in index.occurrences_of("n")]
[(2, 7, True), (3, 13, False)]
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass

from scmgc.ir.expr import Expr
from scmgc.syntax import ast as A
from scmgc.syntax.tokens import Token, tokenize

#: The outline's kind of each declaration.
KIND_OF_ITEM: dict[type, str] = {
    A.ConstDecl: "constant", A.LayoutGrid: "layout", A.LayoutParametric: "layout", A.ZoneDecl: "zone",
    A.RobotDecl: "robot", A.PlayerDecl: "player", A.PlayerBlock: "player", A.CostDecl: "cost",
    A.RewardDecl: "reward", A.RewardsBlock: "reward", A.LabelDecl: "label", A.FormulaDecl: "formula",
    A.PropertyDecl: "property", A.ModuleDecl: "module", A.RenamedModuleDecl: "module",
}
_TYPE_WORDS = ("int", "double", "bool")


@dataclass(frozen=True)
class Occurrence:
    """One place a name is written; ``column``/``end_column`` 1-based, end exclusive."""

    name: str
    file: str
    line: int
    column: int
    end_column: int
    is_definition: bool = False


@dataclass(frozen=True)
class Definition:
    name: str
    kind: str  # constant robot player zone cost reward label formula property module variable layout
    item: object  # the AST node
    at: Occurrence  # the name in the declaration


@dataclass
class Index:
    definitions: dict[str, Definition] = field(default_factory=dict)
    occurrences: list[Occurrence] = field(default_factory=list)
    #: Tokens per file, for position lookups and semantic tokens.
    tokens: dict[str, list[Token]] = field(default_factory=dict)

    def occurrences_of(self, name: str) -> list[Occurrence]:
        return [o for o in self.occurrences if o.name == name]

    def at(self, file: str, line: int, column: int) -> Occurrence | None:
        """The occurrence under (1-based) ``line``/``column`` (the position just after it counts)."""
        for o in self.occurrences:
            if o.file == file and o.line == line and o.column <= column <= o.end_column:
                return o
        return None

    def outline(self) -> list[Definition]:
        return [d for d in self.definitions.values() if d.kind != "variable"]


def build_index(spec: A.Spec, texts: dict[str, str]) -> Index:
    """The index of ``spec`` (includes spliced in); ``texts`` holds each file's text by name
    (YAML files among them are not read: their names are inside YAML strings)."""
    index = Index(tokens={file: tokenize(text) for file, text in texts.items() if not file.endswith((".yaml", ".yml"))})
    by_position = {file: {(t.line, t.column): i for i, t in enumerate(toks)} for file, toks in index.tokens.items()}
    binders: list[tuple[str, str, tuple[int, int], tuple[int, int]]] = []  # name, file, start, end
    for item in spec.items:
        for node, kind in _declared(item):
            span = getattr(node, "span", None)
            if span is None or span.file not in index.tokens:
                continue
            tok = _name_token(index.tokens[span.file], by_position[span.file].get((span.line, span.column)), node)
            if tok is None:
                continue
            name = tok.text.strip('"')
            if name in index.definitions:
                continue  # a duplicate: sema reports it; the first declaration stays the target
            start = tok.column + (1 if tok.kind == "string" else 0)
            at = Occurrence(name, span.file, tok.line, start, start + len(name), True)
            index.definitions[name] = Definition(name, kind, node, at)
            index.occurrences.append(at)
        binders.extend(_binders(item))
    for item in spec.of_type(A.RenamedModuleDecl):
        _declare_renamed(item, index, by_position)
    for file, toks in index.tokens.items():
        index.occurrences.extend(_uses(file, toks, index.definitions, binders))
    index.occurrences.sort(key=lambda o: (o.file, o.line, o.column))
    return index


def _declare_renamed(item: A.RenamedModuleDecl, index: Index, by_position) -> None:
    """``module m2 = m1 [x1 = x2, ...]`` declares m2's variables: each ``x2`` renaming a variable."""
    span = item.span
    if span is None or span.file not in index.tokens:
        return
    toks = index.tokens[span.file]
    start = by_position[span.file].get((span.line, span.column))
    if start is None:
        return
    code = []
    for tok in _from(toks, start):
        if tok.kind not in ("space", "newline", "comment", "block_comment"):
            code.append(tok)
        if tok.text == "endmodule":
            break
    renames = dict(item.renames)
    for old, eq, new in zip(code, code[1:], code[2:]):
        if eq.text != "=" or renames.get(old.text) != new.text or new.text in index.definitions:
            continue
        if index.definitions.get(old.text) is not None and index.definitions[old.text].kind == "variable":
            at = Occurrence(new.text, span.file, new.line, new.column, new.column + len(new.text), True)
            index.definitions[new.text] = Definition(new.text, "variable", item, at)
            index.occurrences.append(at)


def _declared(item: object):
    kind = KIND_OF_ITEM.get(type(item))
    if kind is not None and getattr(item, "name", None) is not None:
        yield item, kind
    if isinstance(item, A.ModuleDecl):
        for v in item.variables:
            yield v, "variable"
    if isinstance(item, A.GlobalDecl):
        yield item.variable, "variable"


def _name_token(toks: list[Token], i: int | None, node: object) -> Token | None:
    """The token naming ``node``, searching from its first token ``toks[i]``."""
    if i is None:
        return None
    if isinstance(node, A.VarDecl):
        return toks[i]
    for tok in _from(toks, i + 1):
        if tok.kind in ("space", "newline", "comment", "block_comment"):
            continue
        if tok.kind == "name" and tok.text in _TYPE_WORDS and isinstance(node, A.ConstDecl):
            continue
        if tok.kind == "name" and tok.text in ("property", "safety", "functional"):
            continue
        return tok if tok.kind in ("name", "string") else None
    return None


def _from(toks: list[Token], start: int):
    """``toks[start:]`` without the copy (or islice's skipping): per declaration, either is
    quadratic in the file's length (minutes for a 20,000-line spec)."""
    for i in range(start, len(toks)):
        yield toks[i]


def _binders(item: object) -> list[tuple[str, str, tuple[int, int], tuple[int, int]]]:
    """Names bound inside ``item``: quantifier variables and cost/reward parameters, with scope."""
    out = []
    span = getattr(item, "span", None)
    param = getattr(item, "param", None)
    if param and span is not None and span.end_line is not None:
        out.append((param, span.file, (span.line, span.column), (span.end_line, span.end_column)))
    if isinstance(item, A.ForbidDecl) and item.for_all and span is not None and span.end_line is not None:
        out.append((item.robot, span.file, (span.line, span.column), (span.end_line, span.end_column)))
    for node in _nodes(item):
        if isinstance(node, A.Quantifier) and node.span is not None and node.span.end_line is not None:
            s = node.span
            out.append((node.var, s.file, (s.line, s.column), (s.end_line, s.end_column)))
    return out


def _nodes(node: object):
    """Every dataclass node under ``node`` (expressions included)."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, tuple):
            stack.extend(n)
        elif is_dataclass(n) and not isinstance(n, type):
            yield n
            if isinstance(n, Expr):
                stack.extend(n.children())
            stack.extend(getattr(n, f.name) for f in fields(n) if f.name not in ("span", "text_span"))


def _uses(file: str, toks: list[Token], defs: dict[str, Definition], binders) -> list[Occurrence]:
    out = []
    previous: Token | None = None
    code = [t for t in toks if t.kind not in ("space", "newline", "comment", "block_comment")]
    for i, tok in enumerate(code):
        before, previous = previous, tok
        if tok.kind == "name":
            name, start = tok.text, tok.column
        elif tok.kind == "primed":
            name, start = tok.text[:-1], tok.column
        elif tok.kind == "string":
            name, start = tok.text[1:-1], tok.column + 1
        else:
            continue
        if name not in defs or (before is not None and before.text in (".", "include")):
            continue
        if tok.kind == "name" and i + 1 < len(code) and code[i + 1].text == "(":
            continue  # a call: `collision(r, others)` is the predicate, not the cost named collision
        d = defs[name].at
        if d.file == file and d.line == tok.line and d.column == start:
            continue  # the declaration itself
        if any(b == name and f == file and lo <= (tok.line, tok.column) < hi for b, f, lo, hi in binders):
            continue
        out.append(Occurrence(name, file, tok.line, start, start + len(name)))
    return out
