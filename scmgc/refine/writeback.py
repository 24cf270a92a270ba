"""Writing forbid rules back into a spec: the original text, byte for byte, then one marker
comment line, then one ``forbid`` rule per line with a comment naming where it came from.

>>> from scmgc.ir.expr import Binary, Lit, Ref
>>> from scmgc.analysis.rewrite import ForbidRule
>>> rule = ForbidRule(1, "robot2", "left2", Binary("=", Ref("r1_x"), Lit(3)), "S1", ("right1", "left2"),
...                   note="refine: S1, counterexample 1, step 4 (right1, left2)")
>>> print(append_rules("scmg s\\n", [rule], SpecNames()), end="")
scmg s
<BLANKLINE>
// --- scmgc refine: forbid rules from counterexamples (edit or delete them like any rule) ---
forbid robot2.left2 when r1_x = 3  // refine: S1, counterexample 1, step 4 (right1, left2)
"""

from __future__ import annotations

from scmgc.analysis.rewrite import ForbidRule
from scmgc.refine.generalise import QuantifiedRule
from scmgc.refine.spec_text import SpecNames

MARKER = "// --- scmgc refine: forbid rules from counterexamples (edit or delete them like any rule) ---"


def forbid_line(rule: ForbidRule | QuantifiedRule, names: SpecNames) -> str:
    if isinstance(rule, QuantifiedRule):
        return rule.line()
    owner, action = names.owner(rule.module, rule.action)
    line = f"forbid {owner}.{action} when {names.expression(rule.condition)}"
    return f"{line}  // {rule.note}" if rule.note else line


def append_rules(text: str, rules: list[ForbidRule] | list[QuantifiedRule], names: SpecNames) -> str:
    """``text`` with ``rules`` appended under the marker (added once, the first time)."""
    if not rules:
        return text
    out = text if text.endswith("\n") or not text else text + "\n"
    if MARKER not in text:
        out += "\n" + MARKER + "\n"
    return out + "".join(forbid_line(r, names) + "\n" for r in rules)
