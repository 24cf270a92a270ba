"""The game IR's printer and validator, as fixture tables."""

from __future__ import annotations

import pytest

from scmgc.ir import (
    Assignment, Binary, Bound, Call, Coalition, Command, CumulativeReward, Eventually, Game, Globally,
    IntType, Ite, Label, LabelRef, Lit, Module, Next, Player, ProbOp, Property, Ref, RewardItem,
    RewardOp, RewardStructure, Unary, Until, Update, Variable, conj, disj, neg, substitute,
)
from scmgc.ir.dump import dump_game
from scmgc.ir.expr import Primed, transform
from scmgc.ir.printer import print_expr, print_property
from scmgc.ir.validate import validate

x, y, a, b = Ref("x"), Ref("y"), Ref("a"), Ref("b")

PRINT_CASES = [
    (Binary("+", x, Binary("*", y, Lit(2))), "x + y * 2"),
    (Binary("*", Binary("+", x, y), Lit(2)), "(x + y) * 2"),
    (Binary("-", x, Binary("-", y, Lit(1))), "x - (y - 1)"),
    (Binary("-", Binary("-", x, y), Lit(1)), "x - y - 1"),
    (Binary("+", Binary("-", x, y), Lit(1)), "x - y + 1"),
    (Binary("-", Binary("+", x, y), Binary("-", a, b)), "x + y - (a - b)"),
    (Binary("&", Binary("&", Binary("|", a, b), a), Binary("&", b, a)), "(a | b) & a & (b & a)"),
    (Binary("=", Binary("+", x, Lit(1)), y), "x + 1 = y"),
    (Binary("&", Binary("|", a, b), Unary("!", Binary("=", x, Lit(1)))), "(a | b) & !(x = 1)"),
    (Unary("!", a), "!a"),
    (Unary("-", Binary("+", x, y)), "-(x + y)"),
    (Binary("=>", a, Binary("=>", b, a)), "a => b => a"),
    (Binary("=>", Binary("=>", a, b), a), "(a => b) => a"),
    (Binary("<=>", a, Binary("|", a, b)), "a <=> a | b"),
    (Ite(a, Lit(1), Ite(b, Lit(2), Lit(3))), "a ? 1 : b ? 2 : 3"),
    (Binary("+", Ite(a, Lit(1), Lit(2)), Lit(1)), "(a ? 1 : 2) + 1"),
    (Call("max", (x, Lit(0))), "max(x, 0)"),
    (Lit(0.25), "0.25"),
    (Lit(False), "false"),
    (ProbOp(Eventually(LabelRef("goal")), Coalition(("p1", "p2")), "max"), '<<p1, p2>> Pmax=? [ F "goal" ]'),
    (ProbOp(Eventually(x, Lit(5)), Coalition((1,)), bound=Bound(">=", Lit(0.99))), "<<1>> P>=0.99 [ F<=5 x ]"),
    (ProbOp(Until(Binary("!=", x, Lit(2)), Binary("=", x, Lit(1)))), "P=? [ x != 2 U x = 1 ]"),
    (ProbOp(Globally(Unary("!", a), Lit(3)), Coalition(everyone=True), "min"), "<<*>> Pmin=? [ G<=3 !a ]"),
    (ProbOp(Next(Binary("|", a, b)), optimum="max"), "Pmax=? [ X (a | b) ]"),
    (RewardOp(CumulativeReward(), "collisions", Coalition(("p1",)), "min"), '<<p1>> R{"collisions"}min=? [ C ]'),
    (RewardOp(CumulativeReward(Ref("k")), 2, optimum="max"), "R{2}max=? [ C<=k ]"),
]


@pytest.mark.parametrize(("expr", "text"), PRINT_CASES, ids=[t for _, t in PRINT_CASES])
def test_print_expr(expr, text):
    assert print_expr(expr) == text


def test_a_long_chain_prints_without_exhausting_the_stack():
    """rware-large-19ag's init: 171 pairwise-distinct conjuncts, each a few frames deep when recursed."""
    links = [Binary("!=", Ref(f"x{i}"), Lit(i)) for i in range(5000)]
    chain = links[0]
    for link in links[1:]:
        chain = Binary("&", chain, link)
    assert print_expr(chain) == " & ".join(f"x{i} != {i}" for i in range(5000))


def test_print_named_property():
    prop = Property(ProbOp(Eventually(LabelRef("t")), optimum="max"), name="P1")
    assert print_property(prop) == '"P1": Pmax=? [ F "t" ]'


def test_builders_simplify_constants():
    assert conj(True, x, True) == x
    assert disj(False, False) == Lit(False)
    assert neg(neg(a)) == a
    assert substitute(Binary("+", x, y), {"x": Lit(3)}) == Binary("+", Lit(3), y)


def test_transform_with_a_memo_rewrites_a_node_object_once():
    shared = Binary("&", x, Lit(True))  # one object in two places, as a forbid condition in two guards
    e = Binary("|", shared, Unary("!", shared))
    seen = []

    def fold(n):
        seen.append(n)
        return n.left if isinstance(n, Binary) and n.op == "&" and n.right == Lit(True) else None

    plain = transform(e, fold)
    rewrites_plain, seen[:] = len(seen), []
    memo = {}
    assert transform(e, fold, memo) == plain == Binary("|", x, Unary("!", x))
    assert (rewrites_plain, len(seen)) == (8, 5)  # shared's three nodes once, not twice
    seen[:] = []
    assert transform(e, fold, memo) is transform(e, fold, memo) and not seen  # a later call reads the memo


def _module(commands, variables=(Variable("x", IntType(Lit(0), Lit(3)), Lit(0)),), name="m"):
    return Module(name, tuple(variables), tuple(commands))


def _cmd(actions=("go",), guard=Lit(True), *updates):
    return Command(tuple(actions), guard, tuple(updates) or (Update(Lit(1), ()),))


def _game(modules, players=(Player("p", ("m",), ("go",)),), model_type="csg", **kw):
    return Game("t", model_type, modules=tuple(modules), players=tuple(players), **kw)


SHARED_BAD = Binary("&", Binary("<", x, Lit(3)), Binary("=", Ref("z"), Lit(1)))
SHARED_PRIMED = Binary("-", Primed("x"), Lit(0))
GOOD = _game([_module([_cmd(("go",), Binary("<", x, Lit(3)), Update(Lit(1), (Assignment("x", Binary("+", x, Lit(1))),)))])])

VALIDATE_CASES = [
    ("valid", GOOD, []),
    ("init out of range", _game([_module([_cmd()], [Variable("x", IntType(Lit(0), Lit(3)), Lit(5))])]),
     ["variable `x` starts at 5, outside its range [0..3]"]),
    ("empty range", _game([_module([_cmd()], [Variable("x", IntType(Lit(3), Lit(1)))])]),
     ["variable `x` has an empty range [3..1]"]),
    ("unknown name", _game([_module([_cmd(("go",), Ref("z"))])]), ["command [go] of module `m`: unknown name `z`"]),
    ("probabilities", _game([_module([_cmd(("go",), Lit(True), Update(Lit(0.5), ()), Update(Lit(0.4), ()))])]),
     ["command [go] of module `m`: probabilities 0.5, 0.4 do not sum to 1"]),
    ("foreign write", _game([
        _module([_cmd(("go",), Lit(True), Update(Lit(1), (Assignment("y", Lit(1)),)))]),
        _module([_cmd(("stay",))], [Variable("y", IntType(Lit(0), Lit(1)))], name="n"),
    ], players=(Player("p", ("m",), ("go",)), Player("q", ("n",), ("stay",)))),
     ["command [go] of module `m` assigns `y`, which belongs to module `n`"]),
    ("double assign", _game([_module([_cmd(("go",), Lit(True), Update(Lit(1), (Assignment("x", Lit(1)), Assignment("x", Lit(2)))))])]),
     ["command [go] of module `m` assigns `x` 2 times in one update"]),
    ("joint label outside csg", _game([_module([_cmd(("go", "stay"))])], players=(), model_type="mdp"),
     ["command [go,stay] of module `m`: joint labels like [go,stay] exist only in csg models"]),
    ("players in mdp", _game([_module([_cmd()])], model_type="mdp"), ["an mdp has no player blocks"]),
    ("unknown module in player", _game([_module([_cmd()])], players=(Player("p", ("mm",), ("go",)),)),
     ["player `p` lists unknown module `mm`"]),
    ("action of two players", _game([_module([_cmd()])], players=(Player("p", ("m",), ("go",)), Player("q", (), ("go",)))),
     ["action `go` belongs to players `p` and `q`"]),
    ("duplicate label", _game([_module([_cmd()])], labels=(Label("l", Lit(True)), Label("l", Lit(False)))),
     ["label `l` is defined 2 times"]),
    ("label in guard", _game([_module([_cmd(("go",), LabelRef("l"))])]),
     ['command [go] of module `m`: label "l" can only be used in properties']),
    ("warehouse call left", _game([_module([_cmd(("go",), Call("at", (Ref("x"), Ref("x"))))])]),
     ["command [go] of module `m`: `at(...)` is not a PRISM function"]),
    ("unknown reward", _game([_module([_cmd()])], properties=(Property(RewardOp(CumulativeReward(), "r", optimum="min")),)),
     ['property R{"r"}min=? [ C ]: unknown reward structure "r"']),
    ("unknown player in property", _game([_module([_cmd()])], properties=(
        Property(ProbOp(Eventually(Lit(True)), Coalition(("pp",)), "max")),)),
     ["property <<pp>> Pmax=? [ F true ]: unknown player `pp`"]),
    ("player index", _game([_module([_cmd()])], properties=(
        Property(ProbOp(Eventually(Lit(True)), Coalition((2,)), "max")),)),
     ["property <<2>> Pmax=? [ F true ]: player index 2 out of range 1..1"]),
    ("unknown label in property", _game([_module([_cmd()])], properties=(
        Property(ProbOp(Eventually(LabelRef("goal")), optimum="max")),)),
     ['property Pmax=? [ F "goal" ]: unknown label "goal"']),
    # One condition object in several commands (as a refined spec's forbid conditions): each node
    # object is checked once when clean, and a problem is still reported at each of its places.
    ("shared condition with a problem", _game([_module([_cmd(("go",), SHARED_BAD), _cmd(("go",), conj(x, SHARED_BAD))])]),
     ["command [go] of module `m`: unknown name `z`"] * 2),
    ("shared value, primes allowed in an update only", _game([_module([
        _cmd(("go",), Lit(True), Update(Lit(1), (Assignment("x", SHARED_PRIMED),))), _cmd(("go",), SHARED_PRIMED)])]),
     ["command [go] of module `m`: `x'` (a successor value) is allowed only inside an update's value"]),
]


@pytest.mark.parametrize(("case", "game", "messages"), VALIDATE_CASES, ids=[c[0] for c in VALIDATE_CASES])
def test_validate(case, game, messages):
    assert [d.message for d in validate(game)] == messages


def test_dump_names_owners_limits_and_origins():
    game = _game(
        [_module([Command(("go",), Lit(True), (Update(Lit(1), (Assignment("x", Lit(1)),)),), origin="spec.scmg:3")])],
        rewards=(RewardStructure("bump", (RewardItem(Lit(True), Lit(1), ("go",)),), kind="cost", limit=0.0, agent="r1"),),
    )
    assert dump_game(game) == (
        "game t : csg\n"
        "  player p: modules [m] actions [go]\n"
        "  module m\n"
        "    var x : [0..3] init 0\n"
        "    [go] true -> 1 : (x'=1)  // spec.scmg:3\n"
        '  cost "bump" limit 0.0 agent r1\n'
        "    [go] true : 1\n"
    )
