"""Pass ``to-smg``: a concurrent game (csg) as a turn-based game, one round per csg step.

A round has one step per player, in the order of the player blocks, then one resolution step:

1. ``turn = i``: player i picks one of its enabled actions (or idles when none is), which is
   recorded in ``<player>_choice`` (1, 2, ... in the order of ``player``'s actions; 0 = idle);
   the action keeps its csg name, so the player blocks list the players' own actions;
2. ``turn = N`` (N players): the recorded joint move is resolved exactly as ``to-mdp`` resolves
   it — one synchronising label per joint move (``[r1_up__r2_down]``), every module's part of it,
   probabilities multiplied across modules — and ``turn`` and the choices reset to 0. These steps
   have one choice each; they belong to an extra last player, ``resolution``.

What this preserves: the variables of the csg change only at resolution steps, and each round
makes exactly the csg transition of its joint move, so csg step k is smg step k·(N+1), and every
state of a round shows the values the csg state had. Collisions and swaps (any joint-move effect)
therefore appear exactly as in the csg, at the end of the round that causes them. Properties are
rewritten accordingly: step bounds ``F<=k``, ``U<=k``, ``G<=k``, ``C<=k``, ``I=k`` become k·(N+1);
state rewards are earned only at ``turn = 0`` (once per round), action rewards at resolution.
``X`` cannot be expressed (one csg step is N+1 smg steps): such properties are dropped and noted.

What changes: information. Within a round a player sees the choices made before its turn, so a
coalition moving first is weaker and one moving last stronger than in the csg: ``<<C>>`` values
of the smg are a lower bound of the csg's when C's players precede all others, an upper bound when
they follow all others (the bound that holds is noted per property), and exact for ``<<all>>`` and
``<<>>`` — where the game is one player against nature, as in the ``mdp``.

>>> from scmgc.prism_import import parse_model
>>> g = parse_model('''csg
... player p1 m1 endplayer
... player p2 m2 endplayer
... module m1 x : [0..1]; [a1] x=0 -> (x'=1); [b1] true -> true; endmodule
... module m2 y : [0..1]; [a2] true -> (y'=1); endmodule''', "two.prism")
>>> smg = to_smg(g)
>>> [(p.name, p.actions) for p in smg.players]
[('p1', ('a1', 'b1')), ('p2', ('a2',)), ('resolution', ('a1__a2', 'b1__a2'))]
>>> [c.actions[0] for c in smg.module("turns").commands]
['a1', 'b1', 'a2', 'a1__a2', 'b1__a2']
"""

from __future__ import annotations

from dataclasses import replace

from scmgc.diagnostics import SpecError
from scmgc.ir import props as P
from scmgc.ir.expr import FALSE, Binary, Expr, Lit, conj, disj, eq, neg, transform
from scmgc.ir.game import Assignment, Command, Game, IntType, Module, Player, Update, Variable
from scmgc.ir.players import Players, csg_players
from scmgc.ir.printer import print_property
from scmgc.passes import register
from scmgc.passes.to_mdp import (
    NotPreserved, coalition_side, idle_guard, joint_labels, joint_rewards, module_part,
)

TURN = "turn"
TURN_MODULE = "turns"
#: Owns the resolution steps (one choice each), last so that player indices `<<1,2>>` keep their meaning.
RESOLUTION_PLAYER = "resolution"


def choice_variable(player: str) -> str:
    return f"{player}_choice"


def idle_action(player: str) -> str:
    return f"{player}_idle"


def _one_update(*assignments: Assignment) -> tuple[Update, ...]:
    return (Update(Lit(1), assignments),)


def _turn_module(game: Game, players: Players, acting: list[str], labels: dict) -> Module:
    n = len(acting)
    init = None if game.init is not None else Lit(0)
    variables = [Variable(TURN, IntType(Lit(0), Lit(n)), init)] + [
        Variable(choice_variable(p), IntType(Lit(0), Lit(len(players.actions[p]))), init) for p in acting
    ]
    commands: list[Command] = []
    for i, p in enumerate(acting):
        at_turn = eq(TURN, i)
        for j, action in enumerate(players.actions[p], start=1):
            enabled = disj(*(c.guard for c in players.commands(game, p) if c.actions[0] == action))
            commands.append(Command((action,), conj(at_turn, enabled),
                                    _one_update(Assignment(choice_variable(p), Lit(j)), Assignment(TURN, Lit(i + 1))),
                                    origin=f"player {p} picks {action} (turn {i})"))
        if players.can_idle(game, p):
            commands.append(Command((idle_action(p),), conj(at_turn, idle_guard(game, players, p)),
                                    _one_update(Assignment(TURN, Lit(i + 1))),
                                    origin=f"player {p} has no enabled action and idles (turn {i})"))
    reset = (Assignment(TURN, Lit(0)),) + tuple(Assignment(choice_variable(p), Lit(0)) for p in acting)
    for move, label in labels.items():
        chosen = [eq(choice_variable(p), players.actions[p].index(a) + 1 if a is not None else 0)
                  for p, a in zip(players.names, move) if p in acting]
        commands.append(Command((label,), conj(eq(TURN, n), *chosen), _one_update(*reset),
                                origin=f"resolution of joint move {label}"))
    return Module(TURN_MODULE, tuple(variables), tuple(commands))


def _resolution_commands(game: Game, players: Players, labels: dict) -> tuple[Module, ...]:
    out = []
    for module in game.modules:
        owner = players.owner(module.name)
        cmds: list[Command] = []
        for move, label in labels.items():
            if owner is not None and move[players.names.index(owner)] is None:
                continue  # an idling player's modules sit the move out
            part = module_part(module, move, owner)
            for c, guard in part:
                if guard != FALSE:
                    origin = f"{c.origin + '; ' if c.origin else ''}resolution of joint move {label}"
                    cmds.append(Command((label,), guard, c.updates, origin=origin, span=c.span))
            # the chosen action was enabled when picked and nothing has changed since, so a
            # single-module player always has a command here; others may have to stay still
            if part and not (owner is not None and len(players.modules[owner]) == 1):
                stay = neg(disj(*(g for _, g in part)))
                if stay != FALSE:
                    cmds.append(Command((label,), stay, _one_update(),
                                        origin=f"module {module.name} stays still in joint move {label}"))
        out.append(replace(module, commands=tuple(cmds)))
    return tuple(out)


def _scaled(bound: Expr | None, factor: int) -> Expr | None:
    if bound is None:
        return None
    if isinstance(bound, Lit) and isinstance(bound.value, int) and not isinstance(bound.value, bool):
        return Lit(bound.value * factor)
    return Binary("*", bound, Lit(factor))


def stretch_steps(formula: Expr, factor: int) -> Expr:
    """``formula`` with every step bound multiplied by ``factor`` (smg steps per csg step)."""

    def rewrite(node: Expr) -> Expr | None:
        if isinstance(node, P.Next):
            raise NotPreserved("`X` is one csg step, several smg steps")
        if isinstance(node, (P.Eventually, P.Globally, P.Until, P.CumulativeReward)):
            return replace(node, bound=_scaled(node.bound, factor))
        if isinstance(node, P.InstantReward):
            return replace(node, step=_scaled(node.step, factor))
        return None

    return transform(formula, rewrite)


def _information_notes(prop: P.Property, acting: list[str], all_players: tuple[str, ...]) -> list[str]:
    notes = []
    for node in prop.formula.walk():
        if not isinstance(node, (P.ProbOp, P.RewardOp)) or node.coalition is None:
            continue
        if coalition_side(node.coalition, all_players) is not None:
            continue
        members = {all_players[m - 1] if isinstance(m, int) else m for m in node.coalition.players}
        order = [p in members for p in acting]
        if order == sorted(order, reverse=True):
            notes.append("a lower bound of the csg value for max, an upper bound for min (its players move first)")
        elif order == sorted(order):
            notes.append("an upper bound of the csg value for max, a lower bound for min (its players move last)")
        else:
            notes.append("no bound of the csg value (its players' turns interleave with the others')")
    return [f"to-smg: {print_property(prop)}: {n}" for n in dict.fromkeys(notes)]


@register("to-smg")
def to_smg(game: Game) -> Game:
    """A csg as a turn-based smg: players pick in turn, then the joint move is resolved."""
    if game.model_type != "csg":
        if game.model_type == "smg":
            return game
        raise SpecError(f"to-smg: derives an smg from a csg, not from an {game.model_type}")
    if not game.players:
        raise SpecError("to-smg: a csg without players has no moves", hint="declare players (`player p m endplayer`)")
    players = csg_players(game)
    for p in players.names:
        for c in players.commands(game, p):
            if len(c.actions) > 1:
                raise SpecError(f"to-smg: unsupported joint label [{','.join(c.actions)}] in a module of player `{p}`",
                                c.span, hint="put joint-label commands in a module of no player (like rps2's recorder)")
    acting = [p for p in players.names if players.actions[p]]
    taken = {v.name for v in game.all_variables()} | {m.name for m in game.modules}
    for name in [TURN, TURN_MODULE, RESOLUTION_PLAYER] + [choice_variable(p) for p in acting]:
        if name in taken | set(players.names):
            raise SpecError(f"to-smg: the game already has a name `{name}`, which the turn-based model needs")
    # the players' picks keep the actions' names: with one player, its joint moves need others
    labels = joint_labels(game, players, set(game.actions()), prefix="resolve_" if len(acting) == 1 else "")
    factor = len(acting) + 1
    properties, notes = [], []
    for prop in game.properties:
        try:
            properties.append(replace(prop, formula=stretch_steps(prop.formula, factor)))
            notes.extend(_information_notes(prop, acting, players.names))
        except NotPreserved as why:
            notes.append(f"not preserved by to-smg ({why}): {print_property(prop)}")
    rewards = tuple(
        replace(r, items=tuple(replace(i, guard=conj(i.guard, eq(TURN, 0))) if i.actions is None else i
                               for i in r.items))
        for r in joint_rewards(game, players, labels)
    )
    turn_init = conj(eq(TURN, 0), *(eq(choice_variable(p), 0) for p in acting))
    return replace(
        game,
        model_type="smg",
        players=tuple(Player(p, (), players.actions[p] + ((idle_action(p),) if players.can_idle(game, p) else ()),
                             span=game.players[i].span) for i, p in enumerate(players.names))
        + (Player(RESOLUTION_PLAYER, (), tuple(labels.values())),),
        modules=(_turn_module(game, players, acting, labels),) + _resolution_commands(game, players, labels),
        rewards=rewards,
        init=None if game.init is None else conj(game.init, turn_init),
        properties=tuple(properties),
        notes=game.notes + (f"derived by to-smg: players pick in turn ({', '.join(acting)}), then the joint move is "
                            f"resolved; one csg step is {factor} smg steps",) + tuple(notes),
    )

