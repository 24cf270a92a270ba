"""A spec as text, loaded to a game without writing it to disk, and the spec language's names
for the model's variables and actions (for writing ``forbid`` rules back).

Refinement appends rules to the text and reloads it through the whole front end (parse, check,
lower, validate), so every rule it keeps is one the spec language accepts.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Expr, Ref, transform
from scmgc.ir.printer import print_expr
from scmgc.models import LoadedSpec, loaded, spec_path
from scmgc.models import load_spec as load_model_file
from scmgc.sema.check import CheckedSpec
from scmgc.syntax.source import YAML_SUFFIXES
from scmgc.warehouse.predicates import ATTRIBUTES, module_name, swap_var, var


def refinable(spec: Path | LoadedSpec, defines: dict[str, str] | None = None, text: str | None = None) -> LoadedSpec:
    """The spec refinement works on: ``spec`` loaded (a ``.scmg`` spec: refinement writes rules
    into its text; ``text``: that text as if it were the file at ``spec``), checked and lowered
    now, so a rule the front end does not accept is an error here."""
    path = spec_path(spec)
    if path.suffix in YAML_SUFFIXES:
        raise SpecError(f"refinement writes forbid rules back into `.scmg` specs; `{path}` is YAML",
                        hint=f"convert it first: `scmgc convert {path} -o {path.with_suffix('.scmg')}`, then refine that")
    out = load_model_file(path, defines, text) if text is not None else loaded(spec, defines)
    _ = out.base_game  # checked, lowered and validated now: a rule the front end refuses fails here
    return out


def load_spec_text(path: Path, text: str, defines: dict[str, str] | None = None) -> LoadedSpec:
    """``text`` as if it were the file at ``path`` (includes resolve relative to ``path``)."""
    return refinable(path, defines, text)


@dataclass(frozen=True)
class SpecNames:
    """How the spec language names the model's pieces: a warehouse robot's variables are its
    attributes (``r1.x``), its swap monitor is ``swap(r1, r2)``, its module and action labels
    (``robot_r1``, ``r1_up``) are ``r1.up``; a generic module's are its own names."""

    robots: tuple[str, ...] = ()
    kinematics: str = "absolute"

    @staticmethod
    def of(checked: CheckedSpec) -> "SpecNames":
        wh = checked.warehouse
        if wh is None:
            return SpecNames()
        return SpecNames(tuple(r.name for r in wh.robots), wh.kinematics)

    def _variables(self) -> dict[str, str]:
        out = {}
        attrs = {suffix: attr for attr, suffix in reversed(list(ATTRIBUTES.items()))}
        for r in self.robots:
            for suffix, attr in attrs.items():
                out[var(r, suffix)] = f"{r}.{attr}"
        for i, a in enumerate(self.robots):
            for b in self.robots[i + 1:]:
                out[swap_var(a, b)] = f"swap({a}, {b})"
        return out

    def expression(self, e: Expr) -> str:
        """``e`` (over model variables) in the spec's expression syntax."""
        names = self._variables()
        return print_expr(transform(e, lambda n: Ref(names[n.name]) if isinstance(n, Ref) and n.name in names else None))

    def owner(self, module: str, label: str) -> tuple[str, str]:
        """``(robot or module, action)`` as a forbid rule names them."""
        for r in self.robots:
            if module == module_name(r) and label.startswith(f"{r}_"):
                return r, label[len(r) + 1:]
        return module, label

    def action(self, label: str) -> str:
        """A model action label as people read it: ``r1 right`` for ``r1_right``."""
        for r in self.robots:
            if label.startswith(f"{r}_"):
                return f"{r} {label[len(r) + 1:]}"
        return label





def profile_text(names: SpecNames, profile: tuple[str, ...]) -> str:
    """``(r1 right, r2 left)``: a joint action as people read it."""
    return "(" + ", ".join(names.action(a) for a in profile) + ")"


__all__ = ["SpecNames", "load_spec_text", "profile_text", "refinable"]
