"""Hover on a name: its declaration as written (the first lines of it) and what the checker
resolved about it: a constant's value, a robot's kinematics."""

from __future__ import annotations

from scmgc.lsp.analysis import Analysis
from scmgc.lsp.index import Definition
from scmgc.syntax import ast as A

MAX_LINES = 6


def declaration_text(d: Definition, analysis: Analysis) -> str:
    span = getattr(d.item, "span", None)
    lines = analysis.texts.get(d.at.file, "").splitlines()
    if span is None or not lines:
        return d.name
    last = span.end_line if span.end_line is not None else span.line
    shown = lines[span.line - 1: min(last, span.line - 1 + MAX_LINES)]
    if last - span.line + 1 > MAX_LINES:
        shown.append("  ...")
    return "\n".join(shown).strip("\n")


def definition_markdown(d: Definition, analysis: Analysis) -> str:
    facts = [f"**{d.kind}** `{d.name}`"]
    checked = analysis.checked
    if d.kind == "constant" and checked is not None and d.name in checked.values:  # type: ignore[attr-defined]
        facts.append(f"value: `{checked.values[d.name]}`")  # type: ignore[attr-defined]
    warehouse = getattr(checked, "warehouse", None)
    if d.kind == "robot" and warehouse is not None:
        robot = next((r for r in warehouse.robots if r.name == d.name), None)
        if robot is not None:
            facts.append(f"starts at `{robot.start}`, capacity {robot.capacity}"
                         + (f", facing `{robot.facing}`" if robot.facing else ""))
        facts.append(f"kinematics: `{warehouse.kinematics}`")
    if d.kind == "cost" and warehouse is not None:
        cost = next((c for c in warehouse.costs if c.name == d.name), None)
        if cost is not None:
            facts.append(f"limit: `{cost.limit}`" + (f", charged to each robot `{cost.param}`" if cost.param else ""))
    if d.kind == "variable" and isinstance(d.item, A.VarDecl) and d.item.type == "bool":
        facts.append("type: `bool`")
    where = f"{d.at.file.rsplit('/', 1)[-1]}:{d.at.line}"
    return "\n\n".join(facts) + f" (declared at {where})\n\n```scmg\n{declaration_text(d, analysis)}\n```"
