"""The spec's ``train`` blocks, read once: ``train { ... }`` (the default block, every algorithm's
settings) and ``train ALGO { ... }`` (that algorithm's, over the default). The one reader of
training settings in a spec: training's configs and the warehouse env both ask it.

>>> from scmgc.syntax.parser import parse_text
>>> spec = parse_text("scmg s\\ntrain { max_steps = 100  steps = 10 }\\ntrain scpo { steps = 20 }", "s.scmg")
>>> blocks = check_train_blocks(spec, DiagnosticBag())
>>> blocks.settings("scpo")[0], blocks.settings("seac")[0]
({'max_steps': 100, 'steps': 20}, {'max_steps': 100, 'steps': 10})
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from scmgc.diagnostics import DiagnosticBag, Span
from scmgc.syntax import ast as A

EMPTY = A.TrainBlock(())


@dataclass(frozen=True)
class TrainBlocks:
    """``default``: the ``train { ... }`` block (empty when the spec has none); ``by_algorithm``:
    each ``train ALGO { ... }`` block by the name written (``mappo_lag`` or ``mappo-lag``)."""

    default: A.TrainBlock = EMPTY
    by_algorithm: Mapping[str, A.TrainBlock] = field(default_factory=dict)

    def settings(self, algo: str | None = None, others: frozenset[str] = frozenset()) -> tuple[dict[str, Any], dict[str, Span]]:
        """``algo``'s settings (the default block's, the algorithm's over them; ``algo`` None: the
        default block's alone) and each setting's position, that of the block whose value won.
        ``others``: settings only other algorithms have, left out of the default block's (it
        serves them all: SEAC's ``lr`` there is no error for SCPO)."""
        blocks = [(self.default, others)]
        if algo is not None:
            blocks += [(b, frozenset()) for name, b in self.by_algorithm.items()
                       if name.replace("_", "-") == algo.replace("_", "-")]
        values: dict[str, Any] = {}
        spans: dict[str, Span] = {}
        for block, skipped in blocks:
            values.update({k: v for k, v in block.to_dict().items() if k not in skipped})
            spans.update({e.key: e.span for e in block.entries if e.span is not None and e.key not in skipped})
        return values, spans

    @property
    def algorithms(self) -> tuple[str, ...]:
        """The algorithms with a block of their own, in the spec's order (``mappo_lag`` read as ``mappo-lag``)."""
        return tuple(name.replace("_", "-") for name in self.by_algorithm)


def check_train_blocks(spec: A.Spec, bag: DiagnosticBag) -> TrainBlocks:
    """The spec's blocks; a block given twice, a setting set twice in one block, or a block named
    ``default`` (the default block has no name) is an error."""
    default, by_algorithm = None, {}
    for t in spec.of_type(A.TrainDecl):
        title = "train" if t.algorithm is None else f"train {t.algorithm}"
        if t.algorithm == A.DEFAULT_TRAIN_KEY:
            bag.error("`train default` names no algorithm", t.span, code="train-default",
                      hint="the default block of every algorithm is written without a name: `train { ... }`")
            continue
        if (default is not None) if t.algorithm is None else t.algorithm in by_algorithm:
            bag.error(f"two `{title}` sections", t.span, code="duplicate",
                      hint="write each block once; `train { ... }` holds what every algorithm shares")
        keys: set[str] = set()
        for e in t.body.entries:
            if e.key in keys:
                bag.error(f"`{e.key}` is set twice in `{title}`", e.span, code="duplicate")
            keys.add(e.key)
        if t.algorithm is None:
            default = t.body
        else:
            by_algorithm[t.algorithm] = t.body
    return TrainBlocks(default or EMPTY, by_algorithm)
