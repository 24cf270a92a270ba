'''What may be written at the cursor: inside ``<< >>`` the players, in a built-in predicate's
argument the names of that argument's kind (``at(r, `` → zones), elsewhere keywords, names in
scope, predicates and rPATL operators. The context is read from the text before the cursor (it
need not parse: one is usually mid-word); the names come from the last index that parsed.

>>> from scmgc.syntax.parser import parse_text
>>> from scmgc.lsp.index import build_index
>>> text = 'scmg m\\nlayout g = """\\n.g\\n"""\\nzone dock = (0, 0)\\nrobot r1 at (0, 0)\\n'
>>> index = build_index(parse_text(text, "m.scmg"), {"m.scmg": text})
>>> [c.label for c in complete("label a = at(r1, ", index)]
['dock', 'goal', 'shelf', 'corridor']
>>> context("label x = <<p1, ")
('players', None)
'''

from __future__ import annotations

import re
from dataclasses import dataclass

from scmgc.lsp.docs import KEYWORD_DOCS, OPERATOR_DOCS, predicate_signature, word_doc
from scmgc.lsp.index import Index
from scmgc.sema.types import BUILTIN_ZONES
from scmgc.syntax.tokens import KEYWORDS, significant, tokenize
from scmgc.warehouse.model import BUILTIN_PREDICATES


#: Robot variables bound on the line: `any r:`, `all r:`, `any s != r:` (`<`, `>`), `forbid all r:`,
#: `cost c(r)`, `reward d(r)`.
_BOUND = re.compile(r"\b(?:any|all)\s+([A-Za-z_]\w*)\s*(?:(?:!=|<|>)\s*[A-Za-z_]\w*\s*)?:"
                    r"|\b(?:cost|reward)\s+\w+\s*\(\s*([A-Za-z_]\w*)\s*\)")


@dataclass(frozen=True)
class Completion:
    label: str
    kind: str  # keyword name predicate operator player zone robot
    detail: str | None = None
    documentation: str | None = None
    insert_text: str | None = None


def context(prefix: str) -> tuple[str, str | None]:
    """``("players", None)`` inside a coalition, ``("argument", kind)`` inside a predicate's
    argument of that kind, else ``("any", None)``; ``prefix`` is the line before the cursor."""
    code = significant(tokenize(prefix))
    if code and code[-1].kind == "name":
        code = code[:-1]  # the word being typed
    depth = 0
    commas = 0
    for i in range(len(code) - 1, -1, -1):
        tok = code[i].text
        if tok in (")", "]", "}", ">>"):
            depth += 1
        elif tok in ("(", "[", "{", "<<"):
            if depth:
                depth -= 1
                continue
            if tok == "<<":
                return "players", None
            if tok == "(" and i and code[i - 1].text in BUILTIN_PREDICATES:
                params = BUILTIN_PREDICATES[code[i - 1].text].params
                return "argument", params[commas] if commas < len(params) else None
            return "any", None
        elif tok == "," and depth == 0:
            commas += 1
    return "any", None


def complete(prefix: str, index: Index | None) -> list[Completion]:
    where, kind = context(prefix)
    defs = list(index.definitions.values()) if index is not None else []

    def names(*kinds: str) -> list[Completion]:
        return [Completion(d.name, d.kind, d.kind) for d in defs if d.kind in kinds]

    if where == "players":
        players = names("player")
        return players or names("robot")  # no coalitions declared: one player per robot
    if where == "argument":
        if kind == "zone":
            return names("zone") + [Completion(z, "zone", "built-in zone") for z in BUILTIN_ZONES]
        if kind in ("robot", "robots"):
            extra = [Completion(w, "keyword", KEYWORD_DOCS[w]) for w in ("others", "all")] if kind == "robots" else []
            bound = [Completion(v, "robot", "bound robot variable")
                 for v in dict.fromkeys(m.group(1) or m.group(2) for m in _BOUND.finditer(prefix))]
            return bound + names("robot") + extra
        return names("constant", "variable", "formula")
    out = [Completion(d.name, d.kind, d.kind) for d in defs]
    out += [Completion(p, "predicate", predicate_signature(p), word_doc(p), f"{p}(") for p in BUILTIN_PREDICATES]
    out += [Completion(op, "operator", None, doc) for op, doc in OPERATOR_DOCS.items() if op != "<<"]
    out += [Completion(w, "keyword", None, KEYWORD_DOCS.get(w)) for w in sorted(KEYWORDS)]
    return out
