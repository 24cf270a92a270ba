"""Which choices a transition reward item ``[labels] guard : value`` is earned on: one rule for
the evaluator (explored choices), the kernel (a step's joint action) and the gym backend (the
emitted env's numpy code), as PRISM-games reads it.

- mdp/smg: ``[a]`` on the choices of action ``a``, ``[]`` on those of unlabelled commands, never
  on a deadlock's self-loop; a joint label ``[a,b]`` is an error.
- csg: ``[a,b]`` on every joint move in which the players chose ``a`` and ``b``, ``[]`` on every
  joint move; never on the self-loop fixing a deadlock.
- An action no player (or no command) has: on no choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.verify.semantics.choice_labels import DEADLOCK_ACTION, UNLABELLED


@dataclass(frozen=True)
class RewardLabel:
    """The choices a reward item's labels select: ``never``; or (mdp/smg) those labelled
    ``action`` (an index into the action names, ``UNLABELLED`` for ``[]``); or (csg) those whose
    joint action has every ``(player, action index)`` of ``joint`` (none: every choice but a
    deadlock's loop)."""

    never: bool = False
    action: int | None = None
    joint: tuple[tuple[int, int], ...] = ()

    def matches(self, label: np.ndarray, joint: np.ndarray | None = None) -> np.ndarray:
        """Which of the choices (or steps) match: ``label`` their action index, ``UNLABELLED`` or
        ``DEADLOCK_ACTION``; ``joint`` (csg) their actions, one column per player."""
        if self.never:
            return np.zeros(len(label), bool)
        if self.action is not None:
            return label == self.action
        if not self.joint:
            return label != DEADLOCK_ACTION
        # a deadlock's loop has every player idle (-1), so a chosen action already excludes it
        match = joint[:, self.joint[0][0]] == self.joint[0][1]
        for player, action in self.joint[1:]:
            match &= joint[:, player] == action
        return match


def reward_label(model_type: str, labels: tuple[str, ...], action_names: tuple[str, ...],
                 player_actions: tuple[tuple[str, ...], ...]) -> RewardLabel:
    """The rule for a reward item labelled ``labels`` (``action_names``: an mdp/smg's actions;
    ``player_actions``: a csg's actions per player).

    >>> reward_label("csg", ("b1",), (), (("a1",), ("b0", "b1"))), reward_label("mdp", ("z",), ("a",), ())
    (RewardLabel(never=False, action=None, joint=((1, 1),)), RewardLabel(never=True, action=None, joint=()))
    """
    if model_type != "csg":
        if not labels:
            return RewardLabel(action=UNLABELLED)
        if len(labels) > 1:
            raise SpecError(Diagnostic(f"joint action [{','.join(labels)}] in a reward of a {model_type}"))
        if labels[0] not in action_names:
            return RewardLabel(never=True)
        return RewardLabel(action=action_names.index(labels[0]))
    joint = []
    for a in labels:
        owner = next((i for i, acts in enumerate(player_actions) if a in acts), None)
        if owner is None:
            return RewardLabel(never=True)
        joint.append((owner, player_actions[owner].index(a)))
    return RewardLabel(joint=tuple(joint))
