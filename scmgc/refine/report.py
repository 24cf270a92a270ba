"""The refinement report (markdown and JSON) and the files a refinement writes: the refined
spec, and the refined PRISM-games model and properties next to it."""

from __future__ import annotations

import json
from pathlib import Path

from scmgc.backends.prism import emit_prism
from scmgc.refine.loop import Iteration, ModelSummary, RefineResult
from scmgc.syntax.includes import relocated
from scmgc.verify.results import format_value


def _model(m: ModelSummary) -> str:
    return (f"{m.states} states, {m.choices} joint actions, {m.transitions} transitions; "
            f"joint actions per state: mean {m.joint_mean:.2f}, min {m.joint_min}")


def _iteration_md(it: Iteration, first: ModelSummary) -> list[str]:
    out = [f"## Iteration {it.index}", "", f"Model: {_model(it.model)}", "",
           "| property | value |", "|---|---|"]
    out += [f"| {name} | {format_value(v)}{' (violated)' if name in it.violated else ''} |" for name, v in it.values.items()]
    out.append("")
    for cx in it.counterexamples:
        out += [f"### Counterexample {cx.number} ({cx.goal}, {cx.witness.length} steps)", "", cx.witness.to_table(), ""]
    if it.lines:
        out += [f"### Rewrite: {len(it.lines)} forbid rule(s)", "", "```", *it.lines, "```", ""]
    for r in it.rejected:
        out += [f"- rejected: {r}"]
    if it.rejected:
        out.append("")
    if it.after is not None:
        out += [f"After: {_model(it.after)} (unrefined: mean {first.joint_mean:.2f}, min {first.joint_min} "
                f"joint actions per state)", ""]
    return out


def to_markdown(result: RefineResult) -> str:
    verdict = "refined" if result.ok and result.changed else ("unchanged" if result.ok else "FAILED")
    out = [f"# Refinement of {result.spec}: {verdict}", "", result.message, "",
           (f"Rules quantified over robots (fallback passes: {', '.join(result.passes)})" if result.generalised
            else f"Passes: {', '.join(result.passes)}") + f"; {len(result.iterations)} model check(s); "
           f"{len(result.rules)} forbid rule(s) added; {result.time_s:.1f} s.", ""]
    first = result.iterations[0].model if result.iterations else None
    for it in result.iterations:
        out += _iteration_md(it, first)  # type: ignore[arg-type]
    if result.permissiveness is not None:
        out += ["## Permissiveness", "", result.permissiveness.summary() + ".", ""]
    return "\n".join(out).rstrip() + "\n"


def to_dict(result: RefineResult) -> dict:
    def model(m: ModelSummary | None):
        return None if m is None else {"states": m.states, "choices": m.choices, "transitions": m.transitions,
                                       "joint_actions_per_state": {"mean": m.joint_mean, "min": m.joint_min}}

    return {
        "spec": str(result.spec), "ok": result.ok, "changed": result.changed, "message": result.message,
        "exit_code": result.exit_code, "time_s": result.time_s, "passes": list(result.passes),
        "conflict": None if result.conflict is None else
        {"safety": list(result.conflict[0]), "functional": list(result.conflict[1])},
        "iterations": [{
            "index": it.index, "model": model(it.model), "values": it.values, "violated": list(it.violated),
            "counterexamples": [{"number": cx.number, "property": cx.goal, **cx.witness.to_dict()} for cx in it.counterexamples],
            "rules": list(it.lines), "rejected": list(it.rejected), "after": model(it.after),
        } for it in result.iterations],
        "permissiveness": None if result.permissiveness is None else {
            "quantified": model(result.permissiveness.quantified), "per_state": model(result.permissiveness.per_state),
            "per_state_rules": result.permissiveness.per_state_rules, "loss": result.permissiveness.loss},
    }


def to_json(result: RefineResult) -> str:
    return json.dumps(to_dict(result), indent=2, default=_plain)


def _plain(value):
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"cannot serialise {type(value).__name__}")


def write_refined(result: RefineResult, output: Path) -> list[Path]:
    """Write the refined spec to ``output`` and its PRISM-games model and properties beside it
    (``<stem>.prism``, ``<stem>.props``); returns the paths written."""
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    # Includes are relative to the file that includes them: a spec written elsewhere names them anew.
    text = relocated(result.refined_text, str(result.spec), Path(result.spec).parent, output.parent)
    output.write_text(text, encoding="utf-8")
    paths = [output]
    if result.game is not None:
        model, props = emit_prism(result.game)
        for suffix, text in ((".prism", model), (".props", props)):
            path = output.with_suffix(suffix)
            path.write_text(text, encoding="utf-8")
            paths.append(path)
    return paths


def default_output(spec: Path) -> Path:
    """``specs/x.scmg`` → ``specs/x.refined.scmg``."""
    return spec.with_name(spec.stem + ".refined" + spec.suffix)
