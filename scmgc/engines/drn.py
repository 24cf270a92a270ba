"""An explored ``mdp`` in Storm's explicit DRN format (``scmgc compile --target drn``).

Storm reads it with ``stormpy.build_model_from_drn`` (``storm --explicit-drn``) without parsing
or building the PRISM program: for a model of millions of choices that build is what costs, and
the states are already explored here. The file is what Storm's ``DirectEncodingParser`` reads::

    @type: MDP
    @parameters
    <empty line: no parameters>
    @reward_models
    cost
    @nr_states
    4
    @nr_choices
    6
    @model
    state 0 [0] init
    \taction fast [1]
    \t\t1 : 0.5
    \t\t3 : 0.5

States and choices come in scmgc's order (the states sorted as PRISM sorts them), so state i of
the file is ``explored.states[i]``. Each state line carries the state rewards of every reward
structure, then its labels: ``init``, ``deadlock`` and the model's own; each choice line its
action (``__NOLABEL__`` when it has none) and its transition rewards. Probabilities are written
with ``repr`` (the shortest text that reads back as the same double).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Iterable, TextIO

import numpy as np

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import LabelRef
from scmgc.ir.game import Game
from scmgc.verify.explored import ExploredGame

#: The action of a choice without one (Storm's own word for it).
NO_LABEL = "__NOLABEL__"
#: States written per chunk (a bound on the text held at once).
CHUNK = 20_000
_PLAIN_NAME = re.compile(r'[^\s"\[\],]+')


def write_drn_file(game: Game, outdir: Path) -> Path:
    """Explore ``game`` and write ``<outdir>/<game.name>.drn``; returns the path."""
    from scmgc.verify import explore

    if game.model_type != "mdp":
        raise _not_an_mdp(game.name, game.model_type)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / f"{game.name}.drn"
    with path.open("w", encoding="utf-8") as out:
        write_drn(explore(game), out)
    return path


def write_drn(explored: ExploredGame, out: TextIO) -> None:
    """Write ``explored`` (an ``mdp``) to ``out`` in DRN (module docstring)."""
    if explored.model_type != "mdp":
        raise _not_an_mdp(explored.game.name, explored.model_type)
    names, state_rewards, choice_rewards = _rewards(explored)
    labels = _labels(explored)
    out.write(f"// {explored.game.name}: explored by scmgc ({explored.n_states} states)\n"
              "@type: MDP\n@parameters\n\n")
    if names:
        out.write("@reward_models\n" + " ".join(names) + "\n")
    out.write(f"@nr_states\n{explored.n_states}\n@nr_choices\n{explored.n_choices}\n@model\n")
    for lines in _chunks(explored, labels, state_rewards, choice_rewards):
        out.write("".join(lines))


def _chunks(explored: ExploredGame, labels: list[tuple[str, np.ndarray]], state_rewards: np.ndarray | None,
            choice_rewards: np.ndarray | None) -> Iterable[list[str]]:
    """The ``@model`` section's lines, :data:`CHUNK` states at a time (the per-choice and
    per-transition text of one chunk only: a model of 10^7 choices stays a few hundred MB)."""
    shown = {p: repr(p) for p in np.unique(explored.probs).tolist()}  # few distinct probabilities: each once
    actions = _choice_actions(explored)
    state_labels = _state_label_text(explored.n_states, labels)
    for start in range(0, explored.n_states, CHUNK):
        stop = min(start + CHUNK, explored.n_states)
        co = explored.choice_offsets[start:stop + 1].tolist()
        to = explored.trans_offsets[co[0]:co[-1] + 1].tolist()
        c0, t0 = co[0], to[0]
        action = explored.choice_action[c0:co[-1]].tolist()
        targets = explored.targets[t0:to[-1]].tolist()
        probs = [shown[p] for p in explored.probs[t0:to[-1]].tolist()]
        state_reward = _reward_text(state_rewards, start, stop)
        choice_reward = _reward_text(choice_rewards, c0, co[-1])
        lines: list[str] = []
        for s in range(start, stop):
            lines.append(f"state {s}{state_reward.get(s, '')}{state_labels.get(s, '')}\n")
            for c in range(co[s - start], co[s - start + 1]):
                lines.append(f"\taction {actions[action[c - c0]]}{choice_reward.get(c, '')}\n")
                lines.extend(f"\t\t{targets[t - t0]} : {probs[t - t0]}\n" for t in range(to[c - c0], to[c - c0 + 1]))
        yield lines


def _choice_actions(explored: ExploredGame) -> dict[int, str]:
    """A choice's action index -> its name on the ``action`` line (unlabelled ones, and names
    DRN cannot hold: ``__NOLABEL__``)."""
    names = {i: n if _PLAIN_NAME.fullmatch(n) else NO_LABEL for i, n in enumerate(explored.action_names)}
    return _NoLabel(names)


class _NoLabel(dict):
    def __missing__(self, key):
        return NO_LABEL


def _labels(explored: ExploredGame) -> list[tuple[str, np.ndarray]]:
    """(name, states) of ``init``, ``deadlock`` and each label of the model."""
    init = np.zeros(explored.n_states, bool)
    init[explored.initial] = True
    own = [(label.name, explored.evaluate(LabelRef(label.name)).astype(bool)) for label in explored.game.labels
           if label.name not in ("init", "deadlock")]
    return [("init", init), ("deadlock", explored.deadlock.astype(bool)), *own]


def _state_label_text(n_states: int, labels: list[tuple[str, np.ndarray]]) -> dict[int, str]:
    """State -> the labels on its line (states without any left out)."""
    text: dict[int, str] = {}
    for name, where in labels:
        shown = f" {name}" if _PLAIN_NAME.fullmatch(name) else f' "{name}"'
        for s in np.flatnonzero(where).tolist():
            text[s] = text.get(s, "") + shown
    return text


def _rewards(explored: ExploredGame) -> tuple[list[str], np.ndarray | None, np.ndarray | None]:
    """Reward structure names (unnamed ones ``r<i>``) and their state rewards (states x
    structures) and transition rewards (choices x structures), as the embedded engine reads them."""
    structures = explored.game.rewards
    if not structures:
        return [], None, None
    from scmgc.verify.properties import Evaluator

    evaluator = Evaluator(explored)
    per_structure = [evaluator.rewards(rs) for rs in structures]
    names = [rs.name if rs.name and _PLAIN_NAME.fullmatch(rs.name) else f"r{i + 1}" for i, rs in enumerate(structures)]
    return (names, np.column_stack([s for s, _ in per_structure]), np.column_stack([t for _, t in per_structure]))


def _reward_text(rewards: np.ndarray | None, start: int, stop: int) -> dict[int, str]:
    """Row (``start <= row < stop``) -> `` [r1,r2]`` (no spaces: Storm splits at commas), rows
    whose rewards are all 0 (Storm's default) left out."""
    if rewards is None:
        return {}
    part = rewards[start:stop]
    return {start + row: " [" + ",".join(repr(r) for r in part[row].tolist()) + "]"
            for row in np.flatnonzero((part != 0).any(axis=1)).tolist()}


def _not_an_mdp(name: str, model_type: str) -> SpecError:
    return SpecError(f"`{name}` is a {model_type}; DRN (Storm's explicit format) is written for an mdp only: Storm "
                     f"reads no games from it", hint="compile with --model-type mdp (the robots as one coalition)")
