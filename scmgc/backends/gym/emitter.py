"""The gym backend: a game IR (and, for a warehouse spec, its warehouse) -> ``<name>_env.py``.

The template (``templates/env.py.j2``) lays out constants, numpy functions and env classes.
Everything taken from the spec enters the module as data printed with ``repr`` (names,
strings, numbers, the IR as a literal) or as numpy code printed by
:class:`scmgc.ir.numpy_printer.NumpyPrinter`, which refers to variables by column index and to
constants by value. Python names in the module are the backend's own (``_structure_3``) except
the class names, derived from the model name, which must be an identifier.
"""

from __future__ import annotations

import keyword
import pprint
from functools import cache

import jinja2

from scmgc import __version__
from scmgc.diagnostics import SpecError
from scmgc.envs.literal import table_source, to_table
from scmgc.envs.model_dynamics import DEFAULT_MAX_STEPS, attribution
from scmgc.ir.game import Game, RewardItem
from scmgc.ir.numpy_printer import NumpyPrinter
from scmgc.ir.printer import print_expr
from scmgc.verify.compile import ExprCompiler
from scmgc.verify.kernel import Kernel
from scmgc.lower.warehouse import robot_agents
from scmgc.verify.semantics import DEADLOCK_ACTION, reward_label

LAYOUT_CODES = {"corridor": 0, "shelf": 1, "goal": 2, "wall": 3}


def class_stem(name: str) -> str:
    """``paper_warehouse`` -> ``PaperWarehouse``; the model name must be a Python identifier.

    >>> class_stem("rware_tiny_2ag")
    'RwareTiny2ag'
    """
    if not (name.isidentifier() and name.isascii()) or keyword.iskeyword(name):
        raise SpecError(f"the model name `{name}` is not a Python identifier; the gym target names its module "
                        f"and classes after it", hint="rename the model (`scmg my_warehouse`, or the PRISM file)")
    stem = "".join(part[:1].upper() + part[1:] for part in name.split("_") if part) or "Model"
    return stem if stem[0].isalpha() else "M" + stem


def emit_env(game: Game, warehouse=None, source: str | None = None, max_steps: int | None = None) -> str:
    """The text of ``<game.name>_env.py``."""
    stem = class_stem(game.name)
    kernel = Kernel(game, compiler_type=_Deferred)
    c = kernel.compiler
    printer = NumpyPrinter(c.columns, c.constants, c.formulas, c.labels, c.booleans, "S")
    structures = [_structure(kernel, printer, i, rs) for i, rs in enumerate(game.rewards)]
    labels = [{"function": f"_label_{i}", "code": printer.print(lab.expr), "comment": _comment(f"label {lab.name}")}
              for i, lab in enumerate(game.labels)]
    return _templates().get_template("env.py.j2").render(
        name=game.name, env_id=f"scmgc/{game.name}-v0", model_env_id=f"scmgc/{game.name}-model-v0",
        source=source, version=__version__,
        model_type=game.model_type, max_steps=max_steps or DEFAULT_MAX_STEPS,
        variables=kernel.variables, lows=kernel.lows.tolist(), highs=kernel.highs.tolist(),
        agents=(warehouse is not None and robot_agents(game, warehouse)) or kernel.agents, players=kernel.agents,
        actions=kernel.agent_actions,
        warehouse=None if warehouse is None else _warehouse(warehouse),
        costs=_groups(game, kernel.agents, "cost"), rewards=_groups(game, kernel.agents, "reward"),
        structures=structures, labels=labels,
        structure_table=_table([(rs.name, s["function"]) for rs, s in zip(game.rewards, structures)]),
        label_table=_table([(lab.name, d["function"]) for lab, d in zip(game.labels, labels)]),
        game=table_source(to_table(game)),
        env_class=f"{stem}Env", parallel_class=f"{stem}ParallelEnv", stem=stem,
        warehouse_env_id=f"scmgc/{game.name}-warehouse-v0",
        warehouse_literal=None if warehouse is None else table_source(to_table(warehouse)))


class _Deferred(ExprCompiler):
    """Compiles an expression when it is first evaluated: the backend reads the kernel's layout
    (variables, ranges, agents, actions), not its guards, and compiling a refined spec's guards
    was most of ``compile --target gym`` (the env module compiles them itself, when it steps)."""

    def compile(self, e):
        compiled = None

        def deferred(S):
            nonlocal compiled
            if compiled is None:
                compiled = ExprCompiler.compile(self, e)
            return compiled(S)
        return deferred


def _structure(kernel: Kernel, printer: NumpyPrinter, index: int, rs) -> dict:
    entered = printer.over("S2")
    lines = []
    for item in rs.items:
        if item.actions is None:  # a state reward, earned on entering the state
            guard, value = entered.print(item.guard), entered.print(item.value)
        else:
            guard = f"np.logical_and({printer.print(item.guard)}, {_match(kernel, item)})"
            value = printer.print(item.value)
        lines.append({"guard": guard, "value": value, "comment": _comment(_item_text(item))})
    kind = f"{rs.kind}" + (f" of agent {rs.agent}" if rs.agent else "")
    return {"function": f"_structure_{index}", "lines": lines, "comment": _comment(f"{rs.name}: {kind}")}


def _match(kernel: Kernel, item: RewardItem) -> str:
    """numpy code: the joint action taken matches ``item``'s label, by the one rule
    (:func:`scmgc.verify.semantics.reward_label`) the kernel and the evaluator apply."""
    rule = reward_label(kernel.model_type, item.actions, kernel.action_names, kernel.agent_actions)
    if rule.never:
        return "False"
    if rule.action is not None:
        return f"np.equal(taken, {rule.action})"
    if not rule.joint:  # every joint move, not a deadlock's self-loop (the kernel's label)
        return f"np.not_equal(taken, {DEADLOCK_ACTION})"
    parts = [f"np.equal(A[:, {player}], {action})" for player, action in rule.joint]
    code = parts[0]
    for p in parts[1:]:
        code = f"np.logical_and({code}, {p})"
    return code


def _item_text(item: RewardItem) -> str:
    label = "" if item.actions is None else f"[{','.join(item.actions)}] "
    return f"{label}{print_expr(item.guard)} : {print_expr(item.value)}"


def _comment(text: str) -> str | None:
    """``text`` as a one-line comment, or nothing when it could break out of one."""
    return text if text.isprintable() else None


def _groups(game: Game, agents: tuple[str, ...], kind: str) -> dict:
    out = {}
    for g in attribution(game, agents, kind):
        members = [g.shared] if g.shared is not None else [rs for p in g.per_agent for rs in p]
        out[g.name] = {"per_agent": None if g.shared is not None else tuple(tuple(rs.name for rs in p) for p in g.per_agent),
                       "shared": None if g.shared is None else g.shared.name,
                       "limit": next((rs.limit for rs in members if rs.limit is not None), None)}
    return out


def _warehouse(wh) -> dict:
    lay = wh.layout
    grid = [[LAYOUT_CODES["corridor"]] * lay.width for _ in range(lay.height)]
    for cells, code in ((lay.shelves, "shelf"), (lay.goals, "goal"), (lay.walls, "wall")):
        for x, y in cells:
            grid[y][x] = LAYOUT_CODES[code]
    return {"kinematics": wh.kinematics, "width": lay.width, "height": lay.height, "layout": grid,
            "shelves": sorted(lay.shelves, key=lambda c: (c[1], c[0])), "goals": tuple(lay.goals),
            "robots": {r.name: (r.start, r.facing, r.capacity) for r in wh.robots},
            "requests": None if wh.requests is None else wh.requests.size}


def _table(pairs: list[tuple[str, str]]) -> str:
    """A dict literal name -> function: names printed with repr, functions the backend's own."""
    if not pairs:
        return "{}"
    return "{\n" + "".join(f"    {name!r}: {fn},\n" for name, fn in pairs) + "}"


@cache
def _templates() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.PackageLoader("scmgc.backends.gym", "templates"), keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True, undefined=jinja2.StrictUndefined, autoescape=False)
    env.filters["py"] = _py
    return env


def _py(value) -> str:
    """A constant as Python source: ``repr`` of data only (strings, numbers, tuples, lists, dicts)."""
    _check_data(value)
    return pprint.pformat(value, width=110, sort_dicts=False)


def _check_data(value) -> None:
    if isinstance(value, (list, tuple)):
        for v in value:
            _check_data(v)
    elif isinstance(value, dict):
        for k, v in value.items():
            _check_data(k)
            _check_data(v)
    elif value is not None and not isinstance(value, (bool, int, float, str)):
        raise TypeError(f"the gym backend prints only data as constants, not a {type(value).__name__}")
