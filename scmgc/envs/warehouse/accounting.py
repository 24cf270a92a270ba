"""The spec's costs and rewards, evaluated on a batch of steps with the lowering's own reading.

Each ``cost name(r) = expr`` and ``reward name(r) = cond : value`` is expanded per robot by
:func:`scmgc.warehouse.predicates.expand_predicates` (the same expansion the model's reward
structures come from) and compiled by :class:`scmgc.verify.compile.ExprCompiler` to numpy over a
matrix of per-copy columns, so env and model cannot read a cost differently:

- conditions about the step's actions (``does``, ``wall_bump``, ``shelf_bump``) read the state
  where the step starts, as the model's transition rewards do;
- conditions about states read the state the *model* reaches: robots where they meant to go
  before rware's conflict resolver cancelled moves, so ``collision`` (same cell or swap)
  counts the collisions rware prevented;
- ``delivered(r)`` is the concrete event: ``r`` brought a *requested* shelf to a goal (the model,
  which drops the requests, over-approximates it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.envs.warehouse.core import State, StepEvents
from scmgc.ir.expr import Call, Expr, Lit, Ref, transform
from scmgc.verify.compile import ExprCompiler
from scmgc.lower.warehouse import warehouse_formulas
from scmgc.warehouse.model import ACTIONS, RewardSpec, Warehouse
from scmgc.warehouse.predicates import does_atoms, expand_predicates, robot_pairs, swap_var

DELIVERY = RewardSpec("delivery", Call("delivered", (Ref("r"),)), Lit(1))  # rware's reward, if the spec has none


def _delivered_column(robot: str) -> str:
    return f"__delivered_{robot}"


def _action_column(robot: str) -> str:
    return f"__does_{robot}"


@dataclass(frozen=True)
class _Term:
    fn: object      # compiled: matrix -> values
    on_step: bool   # reads the state where the step starts


class Accounting:
    """Per-robot costs (``info["cost"]``) and rewards of B steps."""

    def __init__(self, wh: Warehouse, reward_type: str | None):
        self.wh = wh
        self.robots = [r.name for r in wh.robots]
        self.pairs = robot_pairs(wh)
        names = [f"{r}_{a}" for r in self.robots for a in ("x", "y", "load", "dir")]
        names += [swap_var(a, b) for a, b in self.pairs]
        names += [_action_column(r) for r in self.robots] + [_delivered_column(r) for r in self.robots]
        self.columns = {name: i for i, name in enumerate(names)}
        self.compiler = ExprCompiler(self.columns, formulas={f.name: f.expr for f in warehouse_formulas(wh)},
                                     extra=self._does, booleans=frozenset(swap_var(a, b) for a, b in self.pairs))
        self.costs = {c.name: [self._term(c.expr, {c.param: r} if c.param else {}) for r in self.robots]
                      for c in wh.costs}
        self.rewards = [self._reward(r, reward_type) for r in (wh.rewards or (DELIVERY,))]
        self.plain = self._plain(wh, reward_type)

    # --- compiling ---------------------------------------------------------------------------------

    def term(self, e: Expr, bindings: dict[str, str]) -> _Term:
        """``e`` expanded for ``bindings`` and compiled over :meth:`matrix` columns."""
        return self._term(e, bindings)

    def _term(self, e: Expr, bindings: dict[str, str]) -> _Term:
        def concrete(n: Expr) -> Expr | None:
            if isinstance(n, Call) and n.func == "delivered" and len(n.args) == 1 and isinstance(n.args[0], Ref):
                return Ref(_delivered_column(bindings.get(n.args[0].name, n.args[0].name)), span=n.span)
            return None

        expanded = expand_predicates(transform(e, concrete), self.wh, bindings, step=True)
        return _Term(self.compiler.compile(expanded), bool(does_atoms(expanded)))

    def _does(self, e: Expr):
        if isinstance(e, Call) and e.func == "does":
            col = self.columns[_action_column(e.args[0].name)]  # type: ignore[attr-defined]
            code = ACTIONS[self.wh.kinematics].index(e.args[1].name)  # type: ignore[attr-defined]
            return lambda S: S[:, col] == code
        return None

    def _reward(self, spec: RewardSpec, reward_type: str | None):
        scope = reward_type or spec.scope
        if scope == "two_stage" and not (isinstance(spec.condition, Call) and spec.condition.func == "delivered"):
            raise SpecError(Diagnostic(f"reward `{spec.name}`: the two-stage scope splits a delivery reward, so its "
                                       "condition must be `delivered(r)`", spec.span,
                                       hint="use `individual` or `global` scope for other rewards"))
        bind = (lambda r: {spec.param: r}) if spec.param else (lambda r: {})
        conds = [self._term(spec.condition, bind(r)) for r in self.robots]
        values = [self._term(spec.value, bind(r)) for r in self.robots]
        return scope, conds, values

    def _plain(self, wh: Warehouse, reward_type: str | None):
        """For the single env's fast path: the costs, if each is the built-in per-robot
        ``collision``, and the rewards, if each is ``delivered(r) : number``; else None."""
        def is_call(e: Expr, func: str, param: str | None, *rest: str) -> bool:
            return (isinstance(e, Call) and e.func == func and param is not None
                    and [getattr(a, "name", None) for a in e.args] == [param, *rest])

        if not all(is_call(c.expr, "collision", c.param, "others") for c in wh.costs):
            return None
        rewards = []
        for r in wh.rewards or (DELIVERY,):
            if not (is_call(r.condition, "delivered", r.param) and isinstance(r.value, Lit)):
                return None
            rewards.append((reward_type or r.scope, float(r.value.value)))
        return [c.name for c in wh.costs], rewards

    def evaluate_one(self, before: list[int], intended: list[int], delivered: list[float], returned: list[float]):
        """:meth:`evaluate` for one copy in plain Python, when :attr:`plain` holds (else None)."""
        if self.plain is None:
            return None
        cost_names, reward_specs = self.plain
        n = len(before)
        collided = tuple(float(any(intended[i] == intended[j] or (intended[i] == before[j] and intended[j] == before[i]
                                                                  and intended[i] != before[i])
                                   for j in range(n) if j != i)) for i in range(n))
        rewards = [0.0] * n
        for scope, worth in reward_specs:
            if scope == "global":
                total = worth * sum(delivered)
                rewards = [r + total for r in rewards]
            elif scope == "two_stage":
                rewards = [r + 0.5 * worth * (d + b) for r, d, b in zip(rewards, delivered, returned)]
            else:
                rewards = [r + worth * d for r, d in zip(rewards, delivered)]
        return tuple(rewards), {name: collided for name in cost_names}

    # --- evaluating --------------------------------------------------------------------------------

    def matrix(self, pos: np.ndarray, load: np.ndarray, heading: np.ndarray, actions: np.ndarray | None,
               width: int, delivered: np.ndarray | None = None) -> np.ndarray:
        """The column matrix (B, columns) of robots at ``pos`` (swap monitors false)."""
        B, n = pos.shape
        M = np.zeros((B, len(self.columns)), dtype=np.int64)
        M[:, 0:4 * n:4] = pos % width
        M[:, 1:4 * n:4] = pos // width
        M[:, 2:4 * n:4] = load
        M[:, 3:4 * n:4] = heading
        acts = 4 * n + len(self.pairs)
        if actions is not None:
            M[:, acts:acts + n] = actions
        if delivered is not None:
            M[:, acts + n:] = delivered
        return M

    def _matrices(self, s: State, ev: StepEvents, width: int) -> tuple[np.ndarray, np.ndarray]:
        """Column matrices for the start of the step and for the model's successor."""
        n = s.pos.shape[1]
        start = self.matrix(ev.before, self._load_before, self._heading_before, ev.actions, width, ev.delivered)
        after = self.matrix(ev.intended, s.load, s.heading, ev.actions, width, ev.delivered)
        for k, (a, b) in enumerate(self.pairs):
            i, j = self.robots.index(a), self.robots.index(b)
            after[:, 4 * n + k] = ((ev.intended[:, i] == ev.before[:, j]) & (ev.intended[:, j] == ev.before[:, i])
                                   & (ev.intended[:, i] != ev.before[:, i]))
        return start, after

    def remember(self, s: State) -> None:
        """Record the loads and headings at the start of a step (transition terms read them)."""
        self._load_before, self._heading_before = s.load.copy(), s.heading.copy()

    def evaluate_plain(self, ev: StepEvents) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
        """:meth:`evaluate` when :attr:`plain` holds, straight from positions (else None)."""
        if self.plain is None:
            return None
        cost_names, reward_specs = self.plain
        n = ev.before.shape[1]
        others = ~np.eye(n, dtype=bool)
        same = ev.intended[:, :, None] == ev.intended[:, None, :]
        swap = ((ev.intended[:, :, None] == ev.before[:, None, :]) & (ev.intended[:, None, :] == ev.before[:, :, None])
                & (ev.intended != ev.before)[:, :, None])
        collided = ((same | swap) & others).any(axis=2).astype(np.float64)
        rewards = np.zeros(ev.before.shape)
        for scope, worth in reward_specs:
            if scope == "global":
                rewards += worth * ev.delivered.sum(axis=1, keepdims=True)
            elif scope == "two_stage":
                rewards += 0.5 * worth * (ev.delivered + ev.returned)
            else:
                rewards += worth * ev.delivered
        return rewards, {name: collided.copy() for name in cost_names}

    def evaluate(self, s: State, ev: StepEvents, width: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Rewards (B, n) and costs {name: (B, n)} of the step just taken."""
        start, after = self._matrices(s, ev, width)
        B, n = s.pos.shape

        def value(term: _Term) -> np.ndarray:
            out = term.fn(start if term.on_step else after)
            return np.broadcast_to(np.asarray(out, dtype=np.float64), (B,))

        costs = {name: np.stack([value(t) for t in terms], axis=1) for name, terms in self.costs.items()}
        rewards = np.zeros((B, n))
        for scope, conds, values in self.rewards:
            earned = np.stack([value(c) * value(v) for c, v in zip(conds, values)], axis=1)
            if scope == "global":
                rewards += earned.sum(axis=1, keepdims=True)
            elif scope == "two_stage":
                worth = np.stack([value(v) for v in values], axis=1)
                rewards += 0.5 * earned + 0.5 * worth * ev.returned
            else:
                rewards += earned
        return rewards, costs
