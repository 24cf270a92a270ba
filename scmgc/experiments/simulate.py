"""``scmgc simulate``: the robots' states step by step under a learned or a random policy (the paper's
Figures 5 and 7), as a table (every model variable per step, costs per step, collisions marked) and
as a GIF with one frame per state (the initial state, then one per step).

A policy runs on the env it was trained on (``RUN/run.json``); a random policy on the spec's
default env (the warehouse env for a spec with a warehouse layer), or the one ``env`` names. On the
warehouse env a frame is its ``render()`` (rware's picture: shelves, requested shelves, goals,
robots with their headings under heading kinematics) under a title line, each robot labelled with
its name. The model env's ``render()`` is text, so there a
frame is drawn here: the grid with each robot at its ``<robot>_x``/``<robot>_y`` (a filled marker
when it carries a shelf, its name above it), and the state's text below; specs whose variables have no such
coordinates get the text alone.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from scmgc.train.policy import masked_log_probs
from scmgc.train.protocol import JointPolicy

COLLISION = "collision"


class RandomActors:
    """Uniform over each agent's allowed actions (the masks of the env and, if on, the shield): a
    :class:`scmgc.train.protocol.JointPolicy`."""

    def log_probs(self, obs: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return masked_log_probs(torch.zeros(mask.shape), mask)


def load_actors(run: Path, meta=None):
    """The actors of run folder ``run`` at its latest checkpoint (the folder left as it is)."""
    from scmgc.train.saved_policy import load_policy

    return load_policy(run, meta=meta).actors


def _base(env):
    while hasattr(env, "env"):
        env = env.env
    return env


@dataclass
class Trajectory:
    """What :func:`simulate` saw: the cost names, one row per state (``step``, the model variables,
    each cost of the step that led to it, ``collision`` yes/no) and, on an env that draws itself,
    one ``render()`` frame per state."""

    costs: list[str]
    rows: list[dict]
    pictures: list[np.ndarray] | None


def simulate(spec, actors: JointPolicy, steps: int, seed: int, shield: bool,
             env_kind: str = "model", guard=None) -> Trajectory:
    """``steps`` steps of one copy of ``spec``'s ``env_kind`` env under ``actors`` (``spec``: a
    path or a :class:`scmgc.models.LoadedSpec`), shielded by ``guard`` when given, else by a
    shield built here."""
    from scmgc.models import loaded
    from scmgc.train.collector import Collector, build_env, training_game
    from scmgc.train.costs import cost_info

    spec = loaded(spec)
    game = training_game(spec)
    costs = cost_info(game).names
    names = [v.name for v in game.all_variables()]
    env = build_env(spec, env_kind, 1, shield, max_steps=steps + 1, game=game, guard=guard)
    base = _base(env)
    draws = env_kind == "warehouse"
    collector = Collector(env, len(costs), seed)

    def state() -> dict:
        return dict(zip(names, base.model_states()[0].tolist()))

    rows = [{"step": 0, **state(), **{f"cost/{c}": 0.0 for c in costs}, COLLISION: ""}]
    pictures = [base.render()] if draws else None
    with torch.no_grad():
        for t in range(1, steps + 1):
            r = collector.rollout(actors, 1, costs)
            step_costs = {c: float(r.costs[0, 0, k].sum()) for k, c in enumerate(costs)}
            hit = any(v > 0 for c, v in step_costs.items() if c.startswith(COLLISION))
            rows.append({"step": t, **state(), **{f"cost/{c}": v for c, v in step_costs.items()},
                         COLLISION: "yes" if hit else ""})
            if draws:
                pictures.append(base.render())
    return Trajectory(list(costs), rows, pictures)


def table_text(rows: list[dict]) -> str:
    """A fixed-width table of the rows, collisions marked ``<- collision``."""
    cols = [c for c in rows[0] if c != COLLISION]
    width = {c: max(len(c), *(len(_fmt(r[c])) for r in rows)) for c in cols}
    lines = ["  ".join(c.rjust(width[c]) for c in cols)]
    for r in rows:
        lines.append("  ".join(_fmt(r[c]).rjust(width[c]) for c in cols) + ("  <- collision" if r[COLLISION] else ""))
    return "\n".join(lines)


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def write_csv(rows: list[dict], path: Path) -> None:
    with Path(path).open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: v if k == COLLISION else _fmt(v) for k, v in r.items()} for r in rows)


def robots(row: dict) -> list[str]:
    """Names ``R`` with ``R_x`` and ``R_y`` variables, in order.

    >>> robots({"r1_x": 0, "r1_y": 1, "r2_x": 3, "r2_y": 1, "req": 2})
    ['r1', 'r2']
    """
    return [m.group(1) for k in row if (m := re.fullmatch(r"(.+)_x", k)) and f"{m.group(1)}_y" in row]


def frames(rows: list[dict]):
    """One PIL image per row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    names = robots(rows[0])
    xs = [r[f"{n}_x"] for r in rows for n in names] or [0]
    ys = [r[f"{n}_y"] for r in rows for n in names] or [0]
    out = []
    for row in rows:
        fig = plt.figure(figsize=(4, 4.6), dpi=80)
        ax = fig.add_axes((0.1, 0.3, 0.85, 0.62))
        for k, n in enumerate(names):
            carrying = any(bool(row[v]) for v in row if v.startswith(n) and ("shelf" in v or "carr" in v or "load" in v))
            ax.scatter([row[f"{n}_x"]], [row[f"{n}_y"]], s=300, color=f"C{k}",
                       facecolors=f"C{k}" if carrying else "none", linewidths=2, label=n)
            ax.annotate(n, (row[f"{n}_x"], row[f"{n}_y"]), xytext=(0, 12), textcoords="offset points",
                        ha="center", fontsize=8, color=f"C{k}")
        ax.set_xlim(min(xs) - 0.5, max(xs) + 0.5)
        ax.set_ylim(max(ys) + 0.5, min(ys) - 0.5)  # row 0 at the top, as in the layout
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_title(f"step {row['step']}" + ("  COLLISION" if row[COLLISION] else ""),
                     color="red" if row[COLLISION] else "black")
        text = ", ".join(f"{k}={_fmt(v)}" for k, v in row.items() if k not in ("step", COLLISION)
                         and not k.startswith("cost/"))
        fig.text(0.02, 0.02, "\n".join(_wrap(text, 52)), fontsize=6, family="monospace")
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        plt.close(fig)
        buf.seek(0)
        out.append(Image.open(buf).convert("RGB"))
    return out


def _wrap(text: str, width: int) -> list[str]:
    return [text[i:i + width] for i in range(0, len(text), width)] or [""]


def rendered_frames(rows: list[dict], pictures: list[np.ndarray], scale: int = 2):
    """The env's own pictures, enlarged ``scale`` times, each under a title line (step, collision),
    each robot labelled with its name in its cell (at the row's ``<robot>_x``/``<robot>_y``)."""
    from PIL import Image, ImageDraw, ImageFont

    from scmgc.envs.warehouse.render import CELL

    font = ImageFont.load_default(size=7 * scale)  # a third of a cell: a name beside the robot's square
    out = []
    for row, picture in zip(rows, pictures):
        img = Image.fromarray(picture).resize((picture.shape[1] * scale, picture.shape[0] * scale), Image.NEAREST)
        frame = Image.new("RGB", (img.width, img.height + TITLE_HEIGHT), "white")
        frame.paste(img, (0, TITLE_HEIGHT))
        hit = bool(row[COLLISION])
        draw = ImageDraw.Draw(frame)
        draw.text((4, 4), f"step {row['step']}" + ("  COLLISION" if hit else ""), fill="red" if hit else "black")
        for name in robots(row):
            left, top = int(row[f"{name}_x"]) * CELL * scale, TITLE_HEIGHT + int(row[f"{name}_y"]) * CELL * scale
            draw.text((left + 2 * scale, top + scale), name, fill="black", font=font)
        out.append(frame)
    return out


TITLE_HEIGHT = 18


def write_gif(trajectory: Trajectory, path: Path, ms_per_frame: int = 300) -> int:
    """The animation of the trajectory (the env's ``render()`` where it draws itself); returns its
    frame count."""
    rows = trajectory.rows
    images = rendered_frames(rows, trajectory.pictures) if trajectory.pictures is not None else frames(rows)
    images = [exact_palette(image) for image in images]
    images[0].save(path, save_all=True, append_images=images[1:], duration=ms_per_frame, loop=0)
    return len(images)


def exact_palette(frame):
    """An RGB ``frame`` as a palette image of its own colours where it has at most 256 (a rendered
    warehouse frame has about 150): the GIF shows them exactly, as PIL's median-cut quantisation
    did, without that quantisation (two thirds of the time a 101-frame GIF of the paper warehouse
    took to write: 1.6 s of CPU, now 0.9 s). A frame of more colours is returned as it is, for
    PIL to quantise."""
    from PIL import Image

    colors = frame.getcolors(256)
    if colors is None:
        return frame
    rgb = np.asarray(frame, dtype=np.uint32)
    palette = np.sort(np.array([(r << 16) | (g << 8) | b for _, (r, g, b) in colors], dtype=np.uint32))
    indices = np.searchsorted(palette, (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]).astype(np.uint8)
    image = Image.fromarray(indices, "P")
    image.putpalette(np.stack([palette >> 16, (palette >> 8) & 255, palette & 255], axis=1).astype(np.uint8).tobytes())
    return image
