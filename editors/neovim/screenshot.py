"""Render a terminal capture with colours (``tmux capture-pane -p -e``) to a PNG: how
docs/editors-neovim.png was taken, headless. Needs Pillow (not a dependency of scmgc)::

    tmux new-session -d -s shot -x 100 -y 24 "nvim -u editors/neovim/scmg.lua spec.scmg"
    tmux send-keys -t shot ':lua vim.diagnostic.open_float()' Enter
    tmux capture-pane -p -e -t shot > pane.ansi
    python editors/neovim/screenshot.py pane.ansi docs/editors-neovim.png
"""

from __future__ import annotations

import re
import sys

from PIL import Image, ImageDraw, ImageFont

FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf"
BOLD = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono-Bold.ttf"
FG, BG = (220, 220, 220), (24, 24, 28)
BASIC = [(0, 0, 0), (205, 49, 49), (13, 188, 121), (229, 229, 16), (36, 114, 200), (188, 63, 188), (17, 168, 205),
         (229, 229, 229), (102, 102, 102), (241, 76, 76), (35, 209, 139), (245, 245, 67), (59, 142, 234),
         (214, 112, 214), (41, 184, 219), (255, 255, 255)]
SGR = re.compile(r"\x1b\[([0-9;]*)m")


def xterm(n: int) -> tuple[int, int, int]:
    if n < 16:
        return BASIC[n]
    if n < 232:
        n -= 16
        steps = [0, 95, 135, 175, 215, 255]
        return steps[n // 36], steps[n // 6 % 6], steps[n % 6]
    v = 8 + 10 * (n - 232)
    return v, v, v


def cells(line: str, state: dict) -> list[tuple[str, dict]]:
    out, pos = [], 0
    for m in SGR.finditer(line):
        out += [(ch, dict(state)) for ch in line[pos:m.start()]]
        codes = [int(c) if c else 0 for c in m.group(1).split(";")]
        i = 0
        while i < len(codes):
            c = codes[i]
            if c == 0:
                state.clear()
            elif c == 1:
                state["bold"] = True
            elif c == 7:
                state["reverse"] = True
            elif 30 <= c <= 37 or 90 <= c <= 97:
                state["fg"] = BASIC[c - 30 if c < 90 else c - 82]
            elif 40 <= c <= 47 or 100 <= c <= 107:
                state["bg"] = BASIC[c - 40 if c < 100 else c - 92]
            elif c in (38, 48) and i + 1 < len(codes):
                key = "fg" if c == 38 else "bg"
                if codes[i + 1] == 5:
                    state[key], i = xterm(codes[i + 2]), i + 2
                elif codes[i + 1] == 2:
                    state[key], i = tuple(codes[i + 2:i + 5]), i + 4
            elif c == 39:
                state.pop("fg", None)
            elif c == 49:
                state.pop("bg", None)
            i += 1
        pos = m.end()
    out += [(ch, dict(state)) for ch in line[pos:]]
    return out


def render(ansi: str, path: str, size: int = 15) -> None:
    font, bold = ImageFont.truetype(FONT, size), ImageFont.truetype(BOLD, size)
    w, h = font.getbbox("M")[2], int(size * 1.35)
    state: dict = {}
    rows = [cells(line, state) for line in ansi.rstrip("\n").split("\n")]
    width = max(len(r) for r in rows)
    image = Image.new("RGB", (w * width + 16, h * len(rows) + 16), BG)
    draw = ImageDraw.Draw(image)
    for y, row in enumerate(rows):
        for x, (ch, st) in enumerate(row):
            fg, bg = st.get("fg", FG), st.get("bg", BG)
            if st.get("reverse"):
                fg, bg = bg, fg
            left, top = 8 + x * w, 8 + y * h
            if bg != BG:
                draw.rectangle([left, top, left + w, top + h], fill=bg)
            if ch.strip():
                draw.text((left, top), ch, fill=fg, font=bold if st.get("bold") else font)
    image.save(path)


if __name__ == "__main__":
    render(open(sys.argv[1], encoding="utf-8").read(), sys.argv[2])
