"""The specs that ship inside the package (``specs/`` → ``scmgc.specs``), so that ``scmgc
pipeline`` and the doctests find the paper's case study wherever scmgc is installed, not only
in a checkout.

>>> bundled_spec("paper-warehouse.scmg").name
'paper-warehouse.scmg'
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

DEFAULT_SPEC = "paper-warehouse.scmg"


def bundled_spec(name: str = DEFAULT_SPEC) -> Path:
    """The path of a bundled spec; relative to the working directory when it lies below it
    (so that messages read ``specs/paper-warehouse.scmg`` in a checkout)."""
    path = Path(str(resources.files("scmgc.specs").joinpath(name)))
    relative = os.path.relpath(path)
    return Path(relative) if not relative.startswith("..") else path
