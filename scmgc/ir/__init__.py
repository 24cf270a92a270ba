"""The game IR (see :mod:`scmgc.ir.game`), its expressions, properties, printer and validator."""

from scmgc.ir.expr import (  # noqa: F401
    Binary, Call, Expr, FALSE, Ite, LabelRef, Lit, Primed, Ref, TRUE, Unary,
    as_expr, conj, disj, eq, free_names, neg, substitute, transform,
)
from scmgc.ir.game import (  # noqa: F401
    Assignment, BoolType, Command, Constant, Formula, Game, IntType, Label, MODEL_TYPES,
    ModelType, Module, Player, RewardItem, RewardStructure, Update, Variable,
)
from scmgc.ir.props import (  # noqa: F401
    Bound, Coalition, CumulativeReward, Eventually, Filter, Globally, InstantReward, Next,
    ProbOp, Property, ReachReward, RewardOp, Until,
)
