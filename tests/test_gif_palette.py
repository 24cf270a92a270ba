"""A simulate GIF (scmgc/experiments/simulate.py) shows the frames it drew exactly: each frame of
at most 256 colours (the warehouse env's, with its title and robot names) is written with its own
colours as the palette (exact_palette) instead of going through PIL's quantisation; a frame of
more is left to PIL."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from scmgc.envs.warehouse import WarehouseVectorEnv
from scmgc.experiments.simulate import Trajectory, exact_palette, rendered_frames, write_gif

CORRIDOR = Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg"


def corridor_trajectory() -> Trajectory:
    """Three states drawn on the corridor's render: robots moving towards each other, a collision title."""
    env = WarehouseVectorEnv(CORRIDOR, 1)
    env.reset(seed=0)
    picture = env.render()
    rows = [{"step": k, "r1_x": k, "r1_y": 1, "r2_x": 4 - k, "r2_y": 1, "collision": k == 2} for k in range(3)]
    return Trajectory(["collision"], rows, [picture] * 3)


def test_a_gif_decodes_to_the_frames_drawn(tmp_path):
    trajectory = corridor_trajectory()
    drawn = [np.asarray(f) for f in rendered_frames(trajectory.rows, trajectory.pictures)]
    assert 20 < len(np.unique(drawn[2].reshape(-1, 3), axis=0)) <= 256  # anti-aliased names, a red title
    assert write_gif(trajectory, tmp_path / "run.gif") == 3
    gif = Image.open(tmp_path / "run.gif")
    for k, frame in enumerate(drawn):
        gif.seek(k)
        assert np.array_equal(np.asarray(gif.convert("RGB")), frame), k


def test_a_frame_of_more_colours_is_left_to_pil():
    noise = Image.fromarray(np.random.default_rng(0).integers(0, 256, (32, 32, 3), dtype=np.uint8), "RGB")
    assert exact_palette(noise) is noise
    few = Image.fromarray(np.array([[[255, 0, 0], [0, 0, 255]], [[0, 0, 255], [1, 2, 3]]], dtype=np.uint8), "RGB")
    image = exact_palette(few)
    assert image.mode == "P" and np.array_equal(np.asarray(image.convert("RGB")), np.asarray(few))
