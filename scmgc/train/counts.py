"""Counts (env steps, env copies, episodes) written as numbers: ``50000``, ``5e4``, ``2.5e5``,
``200_000``. Only whole values are counts: ``5.5`` or ``1e-3`` is refused, never rounded.

>>> [parse_count(v) for v in ("5e4", "2.5E5", "200_000", 64, 2e6)]
[50000, 250000, 200000, 64, 2000000]
>>> parse_count("5.5")
Traceback (most recent call last):
...
ValueError: `5.5` is not a whole number (a count such as 50000, 5e4 or 2.5e5)
"""

from __future__ import annotations

import math
import re
from decimal import Decimal

#: A decimal number as the spec language and YAML write it (``_`` between digits allowed).
NUMBER = re.compile(r"[+-]?(?:\d(?:_?\d)*(?:\.\d+)?|\.\d+)(?:[eE][+-]?\d{1,4})?")

#: Counts are stored as 64-bit integers (torch's seeds, numpy's counters).
LIMIT = 2 ** 63 - 1

EXAMPLES = "a count such as 50000, 5e4 or 2.5e5"


def parse_count(value: object) -> int:
    """``value`` (an int, a float or text) as an int, or a ValueError saying what is wrong."""
    shown = str(value)[:40]
    if isinstance(value, bool):
        raise ValueError(f"`{shown}` is not a number ({EXAMPLES})")
    if isinstance(value, int):
        number = Decimal(value)
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"`{shown}` is not a finite number ({EXAMPLES})")
        number = Decimal(value)
    elif isinstance(value, str) and value.strip() and NUMBER.fullmatch(value.strip()):
        number = Decimal(value.strip().replace("_", ""))
    else:
        raise ValueError(f"`{shown}` is not a number ({EXAMPLES})")
    if number != number.to_integral_value():
        raise ValueError(f"`{shown}` is not a whole number ({EXAMPLES})")
    if abs(number) > LIMIT:
        raise ValueError(f"`{shown}` is more than {LIMIT:,}, the largest count")
    return int(number)
