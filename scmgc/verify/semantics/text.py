"""How the semantics names a state and a command in its messages (one wording for the explorer
and the kernel)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from scmgc.ir.game import BoolType, Command, Game
from scmgc.ir.printer import print_expr


def state_dict(game: Game, names: Sequence[str], row: np.ndarray) -> dict[str, int | bool]:
    """One state as ``{variable: value}``, booleans as bools."""
    out: dict[str, int | bool] = {}
    for name, v in zip(names, row):
        var = game.variable(name)
        out[name] = bool(v) if var is not None and isinstance(var.type, BoolType) else int(v)
    return out


def describe_state(game: Game, names: Sequence[str], row: np.ndarray) -> str:
    """``(x=1, b=true)``: a state as the messages show it."""
    return "(" + ", ".join(f"{k}={str(v).lower() if isinstance(v, bool) else v}"
                           for k, v in state_dict(game, names, row).items()) + ")"


def command_name(module: str, c: Command) -> str:
    """``command [a] x < 2 -> ... of module m (origin)``: a command as the messages show it."""
    label = ",".join(c.actions)
    where = c.origin or (str(c.span) if c.span else None)
    return f"command [{label}] {print_expr(c.guard)} -> ... of module {module}" + (f" ({where})" if where else "")
