"""Pass ``to-mdp``: a concurrent game (csg) as an MDP of joint moves, all players one coalition.

Every combination of one action per player — a *joint move*, with ``idle`` for a player with no
enabled action, as in PRISM-games — becomes one synchronising label, the players' actions joined
by ``__`` (``[r1_up__r2_down]``). Each module gets commands on that label for its own part of the
joint move, following PRISM-games' CSG semantics (``simulator/Updater.java``):

- a player's module: the commands of its chosen action whose labels the move contains
  (``[a1]``, or a joint ``[a1,b2]`` when b2 is chosen too); for an idling player, a command
  ``[move] <no action of the player enabled> -> true``. These commands carry the move's
  enabledness: PRISM's synchronous product fires the label only if every player's part is enabled.
- any other module (e.g. rps2's ``recorder``): its commands whose labels the move contains, and
  its unlabelled commands, which take part in every move; a more specific command overrides a
  less specific one (``[a1,b2]`` over ``[a1]``, any labelled one over an unlabelled one), and a
  ``-> true`` command keeps the module still when none applies. A module with no command for a
  move is left out of the label's synchronisation.

Probabilities multiply across modules, as in both PRISM-games' CSG and PRISM's synchronous
product, so the MDP's transitions are exactly the csg's joint moves. Rewards on actions go to the
labels of the moves containing them (an unlabelled ``[]`` reward of a csg is earned on every move).
Properties: ``<<all players>>`` (or ``<<*>>``) becomes the MDP's own ``Pmax``/``Pmin`` (``<<C>>
P>=q`` — "C can ensure ≥ q" — becomes ``!(P<q [...])``, i.e. Pmax ≥ q), ``<<>>`` the opposite
optimum. Any other coalition cannot be kept in an MDP: such a property is dropped and recorded in
``game.notes``, which both emitted files print as comments.

>>> from scmgc.prism_import import parse_model
>>> rps = parse_model('''csg
... player p1 m1 endplayer
... player p2 m2 endplayer
... module m1 [r1] true -> true; [p1] true -> true; endmodule
... module m2 = m1 [r1=r2, p1=p2] endmodule
... module rec w : [0..2]; [r1,p2] true -> (w'=2); [p1,r2] true -> (w'=1); endmodule''', "rps.prism")
>>> mdp = to_mdp(rps)
>>> mdp.model_type, mdp.players, sorted(mdp.actions())
('mdp', (), ['p1__p2', 'p1__r2', 'r1__p2', 'r1__r2'])
>>> [(c.actions, print_expr(c.guard)) for c in mdp.module("rec").commands]
[(('r1__p2',), 'true'), (('p1__r2',), 'true')]
"""

from __future__ import annotations

import itertools
import re
from dataclasses import replace

from scmgc.diagnostics import SpecError
from scmgc.ir import props as P
from scmgc.ir.expr import FALSE, Expr, Lit, Unary, conj, disj, neg, transform
from scmgc.ir.game import Command, Game, Module, RewardItem, RewardStructure, Update
from scmgc.ir.players import Players, csg_players
from scmgc.ir.printer import print_expr, print_property  # noqa: F401 - print_expr: the doctest
from scmgc.passes import register

#: A joint move: for each player (in game order), its action, or None when it idles.
Move = tuple[str | None, ...]
JOINT_SEPARATOR = "__"
#: The most joint moves the derived targets enumerate (6 robots with 5 actions and idling: 46,656).
MAX_JOINT_MOVES = 100_000


def joint_moves(game: Game, players: Players) -> list[Move]:
    """Every joint move: one action (or idle, None) per player; the all-idle move only where a
    module outside the players moves on its own (otherwise such a state is a deadlock, as in
    PRISM-games)."""
    options = [
        players.actions[p] + ((None,) if players.can_idle(game, p) else ())
        for p in players.names
    ]
    count = 1
    for o in options:
        count *= len(o)
    if count > MAX_JOINT_MOVES:  # refused before the product is built: 19 robots' 6^19 would exhaust memory
        raise SpecError(f"deriving the mdp or smg target enumerates every joint move: {count:,} for "
                        f"{len(options)} players, past the {MAX_JOINT_MOVES:,} it can build",
                        hint="keep the csg target for this many players (targets csg), or check it "
                             "at runtime on a snapshot (check --init SNAPSHOT --horizon K)")
    moves = list(itertools.product(*options))
    free_running = any(not c.actions for m in game.modules if players.owner(m.name) is None for c in m.commands)
    return [m for m in moves if any(a is not None for a in m) or free_running]


def joint_label(move: Move, players: Players) -> str:
    """``r1_up__r2_idle``: the players' parts joined by ``__`` (players without actions left out)."""
    return JOINT_SEPARATOR.join(
        a if a is not None else f"{p}_idle" for p, a in zip(players.names, move) if players.actions[p]
    )


def idle_guard(game: Game, players: Players, player: str) -> Expr:
    return conj(*(neg(c.guard) for c in players.commands(game, player)))


def module_part(module: Module, move: Move, owner: str | None) -> list[tuple[Command, Expr]]:
    """The commands of ``module`` taking part in ``move``, each with its guard narrowed so that a
    more specific command overrides it (PRISM-games' rule)."""
    chosen = {a for a in move if a is not None}
    candidates = [c for c in module.commands
                  if (c.actions and set(c.actions) <= chosen) or (not c.actions and owner is None)]
    part = []
    for c in candidates:
        overriding = [d.guard for d in candidates if d is not c and d.actions and (
            not c.actions or (d.actions[0] == c.actions[0] and len(d.actions) > len(c.actions)))]
        part.append((c, conj(c.guard, neg(disj(*overriding)))))
    return part


def enabled_guard(game: Game, players: Players, player: str, move: Move) -> Expr:
    """``player``'s part of ``move`` is possible: its action has an applicable command, or, idling,
    none of its actions is enabled."""
    action = move[players.names.index(player)]
    if action is None:
        return idle_guard(game, players, player)
    chosen = {a for a in move if a is not None}
    return disj(*(c.guard for c in players.commands(game, player)
                  if c.actions[0] == action and set(c.actions) <= chosen))


def _move_commands(game: Game, players: Players, move: Move, label: str) -> dict[str, list[Command]]:
    """Per module, its commands on ``label`` for ``move``."""
    out: dict[str, list[Command]] = {}
    for module in game.modules:
        owner = players.owner(module.name)
        cmds: list[Command] = []
        if owner is not None and move[players.names.index(owner)] is None:
            cmds.append(Command((label,), idle_guard(game, players, owner), (Update(_ONE),),
                                origin=f"player {owner} idles in joint move {label}"))
        else:
            part = module_part(module, move, owner)
            for c, guard in part:
                if guard != FALSE:
                    cmds.append(Command((label,), guard, c.updates, origin=_origin(c, label), span=c.span))
            single_owner = owner is not None and len(players.modules[owner]) == 1
            if part and not single_owner:
                stay = neg(disj(*(g for _, g in part)))
                if owner is not None:
                    stay = conj(stay, enabled_guard(game, players, owner, move))
                if stay != FALSE:
                    cmds.append(Command((label,), stay, (Update(_ONE),),
                                        origin=f"module {module.name} stays still in joint move {label}"))
        if cmds:
            out[module.name] = cmds
    return out


def _origin(c: Command, label: str) -> str:
    return f"{c.origin + '; ' if c.origin else ''}part of joint move {label}"


def merge_commands(game: Game, players: Players) -> tuple[Module, ...]:
    """The modules of ``game`` with their commands replaced by joint-move commands."""
    per_module: dict[str, list[Command]] = {m.name: [] for m in game.modules}
    labels = joint_labels(game, players)
    for move, label in labels.items():
        for name, cmds in _move_commands(game, players, move, label).items():
            per_module[name].extend(cmds)
    return tuple(replace(m, commands=tuple(per_module[m.name])) for m in game.modules)


def joint_labels(game: Game, players: Players, reserved: set[str] = frozenset(), prefix: str = "") -> dict[Move, str]:
    """The label of every joint move; none may be a variable's name or one of ``reserved``."""
    labels = {move: prefix + joint_label(move, players) for move in joint_moves(game, players)}
    taken = set(reserved) | {v.name for v in game.all_variables()}
    clashes = sorted(set(labels.values()) & taken) or sorted(
        {lab for lab in labels.values() if list(labels.values()).count(lab) > 1})
    if clashes:
        raise SpecError(f"joint-move label `{clashes[0]}` clashes with a name of the game",
                        hint=f"rename actions so that none contains `{JOINT_SEPARATOR}`")
    return labels


def joint_rewards(game: Game, players: Players, labels: dict[Move, str]) -> tuple[RewardStructure, ...]:
    """Reward items on actions moved to the labels of the joint moves containing them."""
    out = []
    for r in game.rewards:
        items: list[RewardItem] = []
        for item in r.items:
            if item.actions is None:
                items.append(item)
                continue
            for move, label in labels.items():
                if set(item.actions) <= {a for a in move if a is not None}:
                    items.append(replace(item, actions=(label,)))
        out.append(replace(r, items=tuple(items)))
    return tuple(out)


# --- properties -------------------------------------------------------------------------------------


class NotPreserved(Exception):
    """A property whose meaning the derived model cannot express."""


def merge_coalitions(formula: Expr, players: tuple[str, ...]) -> Expr:
    """``formula`` with every ``<<C>>`` of all players (or none) turned into plain MDP P/R."""

    def rewrite(node: Expr) -> Expr | None:
        if not isinstance(node, (P.ProbOp, P.RewardOp)) or node.coalition is None:
            return None
        side = coalition_side(node.coalition, players)
        if side is None:
            raise NotPreserved(f"coalition {_coalition_text(node.coalition)} is not all players")
        plain = replace(node, coalition=None)
        if node.bound is None:
            if side == "none" and node.optimum is not None:
                return replace(plain, optimum="max" if node.optimum == "min" else "min")
            return plain
        if side == "none":  # "whatever everyone does": PRISM's own universal P~q
            return replace(plain, optimum=None)
        # "the players can ensure ~q": some scheduler meets the bound, i.e. not all schedulers miss it
        return Unary("!", replace(plain, optimum=None, bound=P.Bound(P.NEGATED_BOUND[node.bound.op], node.bound.value)))

    merged = transform(P.without_bounded_optimum(formula), rewrite)
    return transform(merged, lambda n: n.operand.operand if _is_not(n) and _is_not(n.operand) else None)


def _is_not(e: Expr) -> bool:
    return isinstance(e, Unary) and e.op == "!"


def coalition_side(c: P.Coalition, players: tuple[str, ...]) -> str | None:
    """``"all"`` when ``c`` holds every player, ``"none"`` when empty, else None."""
    if c.everyone:
        return "all"
    members = {players[m - 1] if isinstance(m, int) and 1 <= m <= len(players) else m for m in c.players}
    if not members:
        return "none"
    return "all" if members == set(players) else None


def _coalition_text(c: P.Coalition) -> str:
    return "<<*>>" if c.everyone else "<<" + ",".join(map(str, c.players)) + ">>"


def merge_properties(game: Game, players: tuple[str, ...], pass_name: str) -> tuple[tuple[P.Property, ...], tuple[str, ...]]:
    """The properties that survive merging all players into one, and notes on the others."""
    kept, notes = [], []
    for prop in game.properties:
        try:
            kept.append(replace(prop, formula=merge_coalitions(prop.formula, players)))
        except NotPreserved as why:
            notes.append(f"not preserved by {pass_name} ({why}): {print_property(prop)}")
    return tuple(kept), tuple(notes)


_NOT_PRESERVED = re.compile(r"^not preserved by (?P<by>[\w-]+) \((?P<why>.*)\): (?P<text>.*)$")


def dropped_properties(game: Game) -> list[tuple[str, str]]:
    """``(property text, reason)`` for each property a derivation pass dropped (from its notes).

    >>> dropped_properties(Game("g", "mdp", notes=("not preserved by to-mdp (a coalition): <<r1>> Pmax=? [ F x=1 ]",)))
    [('<<r1>> Pmax=? [ F x=1 ]', 'the to-mdp target cannot express it: a coalition')]
    """
    found = [m for note in game.notes if (m := _NOT_PRESERVED.match(note))]
    return [(m["text"], f"the {m['by']} target cannot express it: {m['why']}") for m in found]


_ONE = Lit(1)


@register("to-mdp")
def to_mdp(game: Game) -> Game:
    """All players of a csg (or smg) as one coalition: an MDP over joint moves."""
    if game.model_type == "mdp":
        return game
    properties, notes = merge_properties(game, tuple(p.name for p in game.players), "to-mdp")
    header = ("derived by to-mdp: all players form one coalition; each transition is one joint move",)
    if game.model_type == "smg":
        return replace(game, model_type="mdp", players=(), properties=properties, notes=game.notes + header + notes)
    if not game.players:
        raise SpecError("to-mdp: a csg without players has no joint moves", hint="declare players (`player p m endplayer`)")
    players = csg_players(game)
    labels = joint_labels(game, players)
    return replace(
        game,
        model_type="mdp",
        players=(),
        modules=merge_commands(game, players),
        rewards=joint_rewards(game, players, labels),
        properties=properties,
        notes=game.notes + (header[0] + f" ([{next(iter(labels.values()))}], ...: actions joined by `__`)",) + notes,
    )
