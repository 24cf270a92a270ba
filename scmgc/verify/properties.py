"""Evaluation of rPATL properties (the AST of :mod:`scmgc.ir.props`) on an explored game.

Every state formula is evaluated in *all* states at once (a boolean or float vector), so nested
operators (``<<1>> Pmax=? [F <<2>> P>0 [...]]``) are just vectors feeding the outer one. Who
optimises what:

- no coalition: the game is read as an MDP over all choices (PRISM-games does the same):
  ``Pmax``/``Pmin`` as written, a bound ``P>=q`` means "for all strategies" (the minimum);
- ``<<C>>``: the coalition maximises for ``max=?``, ``>``, ``>=`` and minimises for ``min=?``,
  ``<``, ``<=``; all other players do the opposite. ``<<*>>`` (or every player) and ``<<>>``
  reduce to MDPs again; in an ``smg`` a state's owner decides; in a ``csg`` the coalition and the
  others play a matrix game in every state. In an ``mdp`` every choice is the coalition's, whoever
  is named (``<<>>``: no one's).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError, did_you_mean
from scmgc.ir.expr import Expr, LabelRef
from scmgc.ir import props as P
from scmgc.ir.game import RewardStructure
from scmgc.ir.printer import print_expr
from scmgc.verify import csg_qualitative, solve_mdp as vi
from scmgc.verify.compile import Compiled, ExprCompiler
from scmgc.verify.errors import Unsupported
from scmgc.verify.explored import ExploredGame
from scmgc.verify.filters import Filtered, apply_filter
from scmgc.verify.results import ValueRange
from scmgc.verify.rewards_zero import zero_reach_reward
from scmgc.verify.semantics import reward_label
from scmgc.verify.solve_csg import Concurrent
from scmgc.verify.solve_smg import TurnBased, infinite_reward, prob_one, prob_positive
from scmgc.verify.sound import Precision, certify_once, sound_reach_reward, sound_until, total_reward_target
from scmgc.verify.sound_filters import SoundFiltered, sound_filter

class Evaluator:
    """Evaluates state formulas of one explored game; results are cached per formula."""

    def __init__(self, game: ExploredGame, convergence: vi.Convergence = vi.DEFAULT, sound: Precision | None = None):
        self.game = game
        self.convergence = convergence
        #: ``--sound``: P operators get a lower and an upper bound within this precision
        #: (:mod:`scmgc.verify.sound`); their value is the midpoint.
        self.sound = sound
        self._intervals: dict[Expr, tuple[np.ndarray, np.ndarray]] = {}
        #: Bounded operators (``P>=q``) whose interval straddles the bound: in which states.
        self._undecided: dict[Expr, np.ndarray] = {}
        base = game.compiler
        self.compiler = ExprCompiler(base.columns, base.constants, base.formulas, base.labels,
                                     self._operator, base.undefined, base.booleans)
        self._base_extra = base.extra
        self._cache: dict[Expr, np.ndarray | float | bool] = {}
        self._filtered: dict[Expr, SoundFiltered] = {}
        #: The property being answered: under ``--sound`` its own operator needs the precision in
        #: the initial states only (what the answer reads), a nested one in every state.
        self._focus: Expr | None = None
        #: Operators bounded to the precision in the initial states only (as the property
        #: answered): a later reader of their values in other states has them bounded again.
        self._initial_only: set[Expr] = set()

    # --- entry points ---

    def value(self, formula: Expr) -> float | bool | ValueRange:
        """A property's value as PRISM-games reports it: a filter's result, else over the
        initial states a boolean's conjunction (``filter(forall, .., "init")``) and a number's
        value, or its range when there are several (``filter(range, .., "init")``)."""
        if isinstance(formula, P.Filter) and self.sound is not None:
            if (bounded := self.sound_filtered(formula)).lo is not None:
                return bounded.value()
        elif isinstance(formula, P.Filter) and (scalar := self._filter(formula).scalar) is not None:
            return scalar
        v = self.initial_values(formula)
        if v.dtype == bool:
            return bool(v.all())
        if len(v) == 1:
            return float(v[0])
        return ValueRange(float(v.min()), float(v.max()))

    def initial_values(self, formula: Expr) -> np.ndarray:
        """``formula``'s value in each initial state (in ``game.initial``'s order)."""
        self._focus = formula
        try:
            return self.states(formula)[self.game.initial]
        finally:
            self._focus = None

    def _relevant(self, op: Expr) -> np.ndarray | None:
        """Where a sound operator's bounds must meet: the initial states if ``op`` is the property
        answered (its bounds hold everywhere, but only the initial ones are read), else all (None)."""
        if op != self._focus:
            return None
        self._initial_only.add(op)
        mask = np.zeros(self.game.n_states, bool)
        mask[self.game.initial] = True
        return mask

    def states(self, e: Expr) -> np.ndarray:
        """``e`` in every state."""
        if e in self._initial_only and e != self._focus:
            self._initial_only.discard(e)
            for cache in (self._cache, self._intervals, self._undecided):
                cache.pop(e, None)
        if e not in self._cache:
            out = self.compiler.compile(e)(self.game.states)
            self._cache[e] = np.broadcast_to(np.asarray(out), (self.game.n_states,)).copy()
        return self._cache[e]

    def truth(self, e: Expr) -> np.ndarray:
        v = self.states(e)
        if v.dtype != bool:
            raise SpecError(Diagnostic(f"`{_show(e)}` is a number where a condition is needed", getattr(e, "span", None)))
        return v

    # --- operators ---

    def _operator(self, e: Expr) -> Compiled | None:
        if isinstance(e, LabelRef):
            return self._base_extra(e) if self._base_extra else None
        if isinstance(e, P.ProbOp):
            v = self._prob(e)
        elif isinstance(e, P.RewardOp):
            v = self._reward(e)
        elif isinstance(e, P.Filter) and self.sound is not None:
            v = self._nested_sound_filter(e)
            return lambda S: v
        elif isinstance(e, P.Filter):
            v = self._filter(e).vector
            return lambda S: v
        else:
            return None
        if e.bound is not None:
            threshold = float(self.game.compiler.evaluate(e.bound.value))
            compare = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}[e.bound.op]
            if e in self._intervals:
                lo, hi = self._intervals[e]
                v, other = compare(lo, threshold), compare(hi, threshold)
                if (v != other).any():
                    self._undecided[e] = v != other
            else:
                v = compare(v, threshold)
        return lambda S: v

    def _filter(self, f: P.Filter) -> Filtered:
        where = self.truth(f.states) if f.states is not None else np.ones(self.game.n_states, bool)
        try:
            return apply_filter(f.op, self.states(f.operand), where)
        except SpecError as error:
            raise SpecError([replace(d, message=f"{d.message} (in `{_show(f)}`)") for d in error.diagnostics]) from None

    # --- filters under --sound (scmgc.verify.sound_filters) ---

    def sound_filtered(self, f: P.Filter) -> SoundFiltered:
        """The bounds of a filter's value from its operand's bounds in every state. A ``sum``
        adds up to one precision per state: where its interval comes out wider than asked, the
        operand is bounded again to the precision divided by the number of states summed."""
        if f in self._filtered:
            return self._filtered[f]
        where = self.truth(f.states) if f.states is not None else np.ones(self.game.n_states, bool)
        try:
            out = sound_filter(f.op, *self._operand_bounds(f.operand), where)
            n = int(where.sum())
            if f.op == "sum" and n > 1 and np.isfinite(out.hi - out.lo) and \
                    not self.sound.met(np.array([out.lo]), np.array([out.hi])):
                finer = Evaluator(self.game, self.convergence, replace(self.sound, precision=self.sound.precision / n))
                out = sound_filter(f.op, *finer._operand_bounds(f.operand), where)
                finer._refuse_undecided_nested(f.operand)
        except Unsupported:
            raise
        except SpecError as error:
            raise SpecError([replace(d, message=f"{d.message} (in `{_show(f)}`)") for d in error.diagnostics]) from None
        self._filtered[f] = out
        return out

    def _operand_bounds(self, operand: Expr) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of a filter's operand in every state (conditions: surely /
        possibly true): a P or R operator's interval, a bounded one's decided states, or the
        values of a formula whose operators all came out exact (none, bounded ones decided in
        every state, a determined argmin); operators with a width inside arithmetic or logic have
        no bounds the engine derives."""
        v = self.states(operand)
        if operand in self._intervals:
            if v.dtype != bool:
                return self._intervals[operand]
            undecided = self._undecided.get(operand, np.zeros(len(v), bool))
            return v & ~undecided, v | undecided
        inexact = self._inexact(operand)
        if inexact is None:
            return v, v
        raise Unsupported(f"--sound: `{_show(inexact)}` inside `{_show(operand)}` is undecided or inexact in some "
                          f"states; a filter's operand may be one P or R operator, or a formula whose operators "
                          f"are exact (bounded ones decided in every state)")

    def _inexact(self, e: Expr) -> Expr | None:
        """The first operator or filter in ``e`` (not looking inside them) that is evaluated
        with a width: undecided in some state (a condition) or with bounds apart (a number)."""
        if isinstance(e, (P.ProbOp, P.RewardOp, P.Filter)):
            if e in self._undecided and self._undecided[e].any():
                return e
            if getattr(e, "bound", None) is None and e in self._intervals:
                lo, hi = self._intervals[e]
                return None if np.array_equal(lo, hi) else e
            return None
        return next((x for c in e.children() if (x := self._inexact(c)) is not None), None)

    def _nested_sound_filter(self, f: P.Filter) -> np.ndarray:
        """A filter inside another formula, under ``--sound``: its bounds are recorded as an
        operator's are (an interval, or the states where a condition is undecided)."""
        bounded = self.sound_filtered(f)
        lo, hi = bounded.vector_lo, bounded.vector_hi
        if lo.dtype == bool:
            if (lo != hi).any():
                self._undecided[f] = lo != hi
            return lo
        self._intervals[f] = (lo, hi)
        return np.where(lo == hi, lo, (lo + hi) / 2)

    def _optimiser(self, op: P.ProbOp | P.RewardOp):
        g = self.game
        c = op.coalition
        if op.optimum is None and op.bound is None:
            if (np.diff(g.choice_offsets) > 1).any():
                raise SpecError(Diagnostic(f"`{_show(op)}` asks for one value of a model with choices",
                                           op.span, hint="write min=? or max=?"))
            return TurnBased.uniform(g, True)  # no choices anywhere: a Markov chain
        if op.optimum is not None:
            maximise = op.optimum == "max"
        else:
            maximise = op.bound.op in (">", ">=")
            if c is None:  # MDP reading: the bound must hold for every strategy
                maximise = not maximise
        if c is None or c.everyone:
            return TurnBased.uniform(g, maximise)
        if g.model_type == "mdp":  # all choices are one coalition's; <<>> leaves them to the adversary
            return TurnBased.uniform(g, maximise if c.players else not maximise)
        members = frozenset(self._player_index(p) for p in c.players)
        if len(members) == len(g.players):
            return TurnBased.uniform(g, maximise)
        if not members:
            return TurnBased.uniform(g, not maximise)
        if g.model_type == "smg":
            in_c = np.isin(g.state_player, list(members))
            return TurnBased(g, np.where(in_c, maximise, not maximise))
        return Concurrent(g, members, maximise)

    def _player_index(self, p: str | int) -> int:
        names = self.game.players
        if isinstance(p, int):
            if not 1 <= p <= len(names):
                raise SpecError(Diagnostic(f"there is no player {p}", hint=f"players are 1..{len(names)}"))
            return p - 1
        if p not in names:
            close = did_you_mean(p, names)
            raise SpecError(Diagnostic(f"unknown player `{p}`",
                                       hint=(f"{close} " if close else "") + f"(players: {', '.join(names)})"))
        return names.index(p)

    def _bound(self, e: Expr | None) -> int | None:
        if e is None:
            return None
        k = self.game.compiler.evaluate(e)
        if isinstance(k, float) and not k.is_integer() or int(k) < 0:
            raise SpecError(Diagnostic(f"a step bound must be a non-negative integer, not {k}"))
        return int(k)

    def _prob(self, op: P.ProbOp) -> np.ndarray:
        if self.sound is not None:
            lo, hi = self._prob_bounds(op)
            self._intervals[op] = (lo, hi)
            return (lo + hi) / 2
        opt = self._optimiser(op)
        path = op.path
        everywhere = np.ones(self.game.n_states, bool)
        if isinstance(path, P.Next):
            return vi.next_step(opt, self.truth(path.operand))
        if isinstance(path, P.Until):
            return self._until(opt, self.truth(path.left), self.truth(path.right), self._bound(path.bound))
        if isinstance(path, P.Eventually):
            return self._until(opt, everywhere, self.truth(path.operand), self._bound(path.bound))
        if isinstance(path, P.Globally):
            avoid = ~self.truth(path.operand)
            return 1.0 - self._until(opt.flipped(), everywhere, avoid, self._bound(path.bound))
        raise Unsupported(f"path formula `{_show(path)}` is outside the supported fragment "
                          f"(X, U, U<=k, F, F<=k, G, G<=k over state formulas)")

    def _until(self, opt, allowed: np.ndarray, target: np.ndarray, k: int | None) -> np.ndarray:
        if k is not None:
            return vi.bounded_until(opt, target, allowed, k)
        yes, no = self._qualitative(opt, allowed, target)
        return vi.until(opt, target, allowed, yes, no, self.convergence)

    def _qualitative(self, opt, allowed: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The states of value 1 and of value 0 of ``allowed U target`` (graph algorithms)."""
        if isinstance(opt, TurnBased):
            return prob_one(opt, target, allowed), ~prob_positive(opt, target, allowed)
        groups = opt.groups(rows_are_coalition=opt.maximise)  # the side maximising the probability reaches
        no = ~csg_qualitative.positive(self.game, groups, target, allowed)
        return csg_qualitative.limit_sure(self.game, groups, target, allowed), no  # value 1 / value 0

    # --- sound bounds (--sound) ---

    def _prob_bounds(self, op: P.ProbOp) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of a P operator in every state. Bounded operators are exact
        after their k steps (up to float rounding): both bounds are the iterate."""
        opt = self._optimiser(op)
        path = op.path
        everywhere = np.ones(self.game.n_states, bool)
        relevant = self._relevant(op)
        if isinstance(path, P.Next):
            v = vi.next_step(opt, self.truth(path.operand))
            return v, v
        if isinstance(path, (P.Until, P.Eventually)):
            allowed = self.truth(path.left) if isinstance(path, P.Until) else everywhere
            right = path.right if isinstance(path, P.Until) else path.operand
            return self._until_bounds(opt, allowed, self.truth(right), self._bound(path.bound), relevant)
        if isinstance(path, P.Globally):
            lo, hi = self._until_bounds(opt.flipped(), everywhere, ~self.truth(path.operand), self._bound(path.bound),
                                        relevant)
            return 1.0 - hi, 1.0 - lo
        raise Unsupported(f"path formula `{_show(path)}` is outside the supported fragment "
                          f"(X, U, U<=k, F, F<=k, G, G<=k over state formulas)")

    def _until_bounds(self, opt, allowed: np.ndarray, target: np.ndarray, k: int | None,
                      relevant: np.ndarray | None = None):
        if k is not None:
            v = vi.bounded_until(opt, target, allowed, k)
            return v, v
        yes, no = self._qualitative(opt, allowed, target)
        return sound_until(opt, yes, no, self.sound, self.convergence.max_iters, relevant)

    def plain_bounds(self, formula: Expr, max_states: int) -> tuple[float, float] | None:
        """For a plain (not ``--sound``) result of an unbounded ``P..=? [U|F|G]``: bounds of its
        value over the initial states from one round of the sound certificates at the plain
        values (:func:`scmgc.verify.sound.certify_once`), or None (another operator, or more
        than ``max_states`` states left after the graph precomputation)."""
        if not (isinstance(formula, P.ProbOp) and formula.bound is None and formula.optimum is not None):
            return None
        path = formula.path
        if not isinstance(path, (P.Until, P.Eventually, P.Globally)) or path.bound is not None:
            return None
        opt = self._optimiser(formula)
        everywhere = np.ones(self.game.n_states, bool)
        x = self.states(formula)
        if isinstance(path, P.Globally):
            opt, allowed, target, x = opt.flipped(), everywhere, ~self.truth(path.operand), 1.0 - x
        else:
            allowed = self.truth(path.left) if isinstance(path, P.Until) else everywhere
            target = self.truth(path.right if isinstance(path, P.Until) else path.operand)
        yes, no = self._qualitative(opt, allowed, target)
        if (~(yes | no)).sum() > max_states:
            return None
        lo, hi = certify_once(opt, x, yes, no)
        if isinstance(path, P.Globally):
            lo, hi = 1.0 - hi, 1.0 - lo
        init = self.game.initial
        return float(lo[init].min()), float(hi[init].max())

    def _reward_bounds(self, opt, obj: Expr, per_choice: np.ndarray,
                       relevant: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``--sound`` bounds of ``R[F phi]`` (:func:`scmgc.verify.sound.sound_reach_reward`),
        and of ``R[C]`` / ``R[Fc phi]`` as the ``R[F T]`` of the same value where there is one
        (:func:`scmgc.verify.sound.total_reward_target`); ``R[F0]`` is unsupported."""
        g = self.game
        everywhere = np.ones(g.n_states, bool)
        if isinstance(obj, P.ReachReward) and obj.variant == "inf":
            target = self.truth(obj.target)
        elif isinstance(obj, P.CumulativeReward):
            target = total_reward_target(g, per_choice, ~everywhere)
        elif isinstance(obj, P.ReachReward) and obj.variant == "cumul":
            target = total_reward_target(g, per_choice, self.truth(obj.target))
        else:
            raise Unsupported(f"--sound: `{_show(obj)}` is an unbounded reward for which the engine has no sound "
                              "upper bound yet (R[F phi], R[C], R[Fc phi], C<=k and I=k are supported; the plain "
                              "engine, without --sound, answers it)")
        if isinstance(opt, TurnBased):
            infinite = ~prob_one(opt.flipped(), target, everywhere)
        else:
            infinite = ~csg_qualitative.almost_sure(g, opt.groups(rows_are_coalition=not opt.maximise), target,
                                                    everywhere)
        return sound_reach_reward(opt, per_choice, target, infinite, self.sound, self.convergence.max_iters, relevant)

    def sound_result(self, formula: Expr) -> tuple[tuple[float, float] | None, bool]:
        """Under ``--sound``: the interval of ``formula``'s value over the initial states (None
        for a formula without one) and whether its bound is undecided in an initial state.
        A nested bounded operator undecided in some state makes the outer value unknown:
        unsupported, with the advice to tighten the precision."""
        self._refuse_undecided_nested(formula, formula.operand if isinstance(formula, P.Filter) else None)
        if isinstance(formula, P.Filter) and (bounded := self.sound_filtered(formula)).lo is not None:
            return (bounded.lo, bounded.hi), not bounded.decided and not isinstance(bounded.lo, float)
        if formula not in self._intervals:  # a condition (print of P>=q): undecided where its bound is
            where = self._undecided.get(formula)
            return None, where is not None and bool(where[self.game.initial].any())
        lo, hi = (b[self.game.initial] for b in self._intervals[formula])
        undecided = formula in self._undecided and bool(self._undecided[formula][self.game.initial].any())
        return (float(lo.min()), float(hi.max())), undecided

    def _refuse_undecided_nested(self, formula: Expr, own: Expr | None = None) -> None:
        """Unsupported if a bounded operator evaluated for ``formula`` other than itself (and
        ``own``: a filter's operand, whose undecided states the filter reads) is undecided somewhere."""
        for e, where in self._undecided.items():
            if e != formula and e != own and where.any():
                raise Unsupported(f"--sound: the nested `{_show(e)}` is undecided in {int(where.sum())} states "
                                  f"(their interval straddles its bound); a smaller --precision may decide it")

    # --- rewards ---

    def structure(self, ref: str | int | None) -> RewardStructure:
        """The reward structure a property names (by name or 1-based index; None: the first)."""
        rs = self.game.game.rewards
        if not rs:
            raise SpecError(Diagnostic("the model has no reward structure"))
        if ref is None:
            return rs[0]
        if isinstance(ref, int):
            if not 1 <= ref <= len(rs):
                raise SpecError(Diagnostic(f"there is no reward structure {ref}", hint=f"structures are 1..{len(rs)}"))
            return rs[ref - 1]
        for r in rs:
            if r.name == ref:
                return r
        raise SpecError(Diagnostic(f'unknown reward structure "{ref}"', hint=did_you_mean(ref, [r.name for r in rs])))

    def rewards(self, rs: RewardStructure) -> tuple[np.ndarray, np.ndarray]:
        """(state rewards, transition rewards per choice) of a structure."""
        g = self.game
        cs = g.choice_state
        state = np.zeros(g.n_states)
        trans = np.zeros(g.n_choices)
        for item in rs.items:
            guard = self.truth(item.guard)
            value = self.states(item.value).astype(float)
            if item.actions is None:
                state += np.where(guard, value, 0.0)
                continue
            match = self._choices_labelled(item.actions)
            trans += np.where(guard[cs] & match, value[cs], 0.0)
        return state, trans

    def _choices_labelled(self, actions: tuple[str, ...]) -> np.ndarray:
        g = self.game
        rule = reward_label(g.model_type, actions, g.action_names, g.player_actions)
        return rule.matches(g.choice_action, g.choice_joint)

    def _reward(self, op: P.RewardOp) -> np.ndarray:
        opt = self._optimiser(op)
        g = self.game
        state, trans = self.rewards(self.structure(op.reward))
        per_choice = state[g.choice_state] + trans
        obj = op.objective
        v = None
        if isinstance(obj, P.CumulativeReward) and obj.bound is not None:
            v = vi.cumulative(opt, per_choice, self._bound(obj.bound))
        elif isinstance(obj, P.InstantReward):
            v = vi.instant(opt, state, self._bound(obj.step))
        if v is not None:
            if self.sound is not None:  # k steps: exact up to float rounding
                self._intervals[op] = (v, v)
            return v
        if self.sound is not None:
            lo, hi = self._reward_bounds(opt, obj, per_choice, self._relevant(op))
            self._intervals[op] = (lo, hi)
            return np.where(np.isinf(lo), lo, (lo + hi) / 2)
        if not isinstance(opt, TurnBased):
            return self._concurrent_reward(opt, obj, per_choice)
        nowhere = np.zeros(g.n_states, bool)
        if isinstance(obj, P.CumulativeReward):
            infinite = infinite_reward(opt, per_choice > 0, nowhere)
            return vi.total(opt, per_choice, nowhere, infinite, "the total reward C")
        if isinstance(obj, P.ReachReward):
            target = self.truth(obj.target)
            if obj.variant == "inf":
                finite = prob_one(opt.flipped(), target, np.ones(g.n_states, bool))
                return vi.total(opt, per_choice, target, ~finite, "a reachability reward F", must_reach=True)
            if obj.variant == "cumul":
                infinite = infinite_reward(opt, per_choice > 0, target)
                return vi.total(opt, per_choice, target, infinite, "a reachability reward Fc")
            return zero_reach_reward(opt, per_choice, target)
        raise Unsupported(f"reward objective `{_show(obj)}` is outside the supported fragment (F, Fc, F0, C, C<=k, I=k)")

    def _concurrent_reward(self, opt: Concurrent, obj: Expr, per_choice: np.ndarray) -> np.ndarray:
        """Unbounded rewards of a csg between a coalition and the others, as PRISM-games reads
        them. ``R[F phi]``: infinite where the reward-minimising side cannot reach phi almost
        surely; elsewhere value iteration, started from the value with every zero reward
        replaced by a small one (an upper bound) so that idling in a zero-reward cycle, which
        never reaches phi, is not mistaken for a cost of 0. ``R[Fc phi]``, ``R[C]``: infinite
        where the minimising side cannot make the play stay in zero-reward states (phi counts
        as one) from some point on almost surely; elsewhere value iteration from 0."""
        g = self.game
        everywhere = np.ones(g.n_states, bool)
        minimiser = opt.groups(rows_are_coalition=not opt.maximise)
        conv = self.convergence
        if isinstance(obj, P.ReachReward) and obj.variant == "zero":
            raise Unsupported("R[F0 ...] of a csg with a split coalition is not supported (nor by PRISM-games)")
        if not isinstance(obj, (P.ReachReward, P.CumulativeReward)):
            raise Unsupported(f"reward objective `{_show(obj)}` of a csg with a split coalition is outside the "
                              "supported fragment (F, Fc, C, C<=k, I=k)")
        target = self.truth(obj.target) if isinstance(obj, P.ReachReward) else ~everywhere
        if isinstance(obj, P.ReachReward) and obj.variant == "inf":
            infinite = ~csg_qualitative.almost_sure(g, minimiser, target, everywhere)
            if (per_choice < 0).any():
                return self._signed_reach_reward(opt, per_choice, target, infinite)
            positive = per_choice[~target[g.choice_state]]
            upper = None
            if (positive == 0).any() and (positive > 0).any():
                small = min(positive[positive > 0].min(), 0.01 * positive.max())
                upper = vi.total(opt, np.where(per_choice == 0, small, per_choice), target, infinite,
                                 "an upper bound of a reachability reward", conv=conv)
            return vi.total(opt, per_choice, target, infinite, "a reachability reward of a csg", conv=conv,
                            start=upper)
        if (per_choice < 0).any():
            raise Unsupported("R[C] / R[Fc] of a csg with a split coalition and negative rewards is not supported "
                              "(a total of positive and negative rewards need not exist); R[F phi] and C<=k are")
        cs = g.choice_state
        if (np.logical_or.reduceat(per_choice > 0, g.choice_offsets[:-1])
                != np.logical_and.reduceat(per_choice > 0, g.choice_offsets[:-1])).any():
            raise Unsupported("R[C] / R[Fc] of a csg with a split coalition needs every joint action of a state to "
                              "have a positive reward, or none (as PRISM-games requires)")
        rewarded = np.zeros(g.n_states, bool)
        rewarded[cs[per_choice > 0]] = True
        stay = ~rewarded | target
        infinite = ~csg_qualitative.almost_sure_eventually_always(g, minimiser, stay)
        what = "the total reward C of a csg" if isinstance(obj, P.CumulativeReward) else "a reachability reward Fc"
        return vi.total(opt, per_choice, target, infinite & ~target, what, conv=conv)


    def _signed_reach_reward(self, opt: Concurrent, per_choice: np.ndarray, target: np.ndarray,
                             infinite: np.ndarray) -> np.ndarray:
        """``R[F phi]`` of a csg with negative rewards (PRISM-games' rps2_rounds: utilities of
        +-1 per round). PRISM-games allows them and runs the same value iteration as for
        non-negative rewards; that is the value where the game is *stopping* on its finite part:
        every strategy profile that never moves into an infinite state reaches phi surely, so the
        Bellman equations have one solution, whatever the signs (iterated from 0). Elsewhere a
        cycle of negative rewards could be worth -infinity or no value at all, and iteration from
        a bound proves nothing: unsupported."""
        g = self.game
        every_profile = TurnBased.uniform(g, False)  # each choice an adversary's option
        into_infinite = every_profile.pattern @ infinite.astype(np.int32) > 0
        surely = prob_one(every_profile, target, np.ones(g.n_states, bool), ~into_infinite)
        if not (surely | infinite).all():
            raise Unsupported("R[F phi] of a csg with negative rewards is supported only where every strategy "
                              "profile that keeps the value finite reaches phi surely (else a negative cycle may "
                              "have no value)")
        return vi.total(opt, per_choice, target, infinite, "a reachability reward of a csg", stopping=True,
                        conv=self.convergence)


def _show(e: Expr) -> str:
    try:
        return print_expr(e)
    except TypeError:
        return type(e).__name__

