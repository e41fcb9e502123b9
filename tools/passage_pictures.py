#!/usr/bin/env python3
"""The pictures of a close passage in README and docs/viewers.md, from a recorded run.

    python tools/passage_pictures.py LOG.mcap [--out-dir docs/results] [--offset 80]

Exports LOG.mcap to rerun with a close camera (export_rerun.py --eye-distance 7), renders
the 3D view headless (render_rrd.py) at the closest approach and --offset steps before
and after it, and writes `rerun_close_passage.png` (the closest approach) and
`rerun_passage_strip.png` (the three moments side by side, labelled with their steps).
Membranes are coloured by tension as in Foxglove: blue low, light grey middle, red high,
over the range of the run's first state (so the close passage, whose tension rises above
it, is red).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

from PIL import Image, ImageDraw

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from export_rerun import closest_step, convert  # noqa: E402
from render_rrd import render  # noqa: E402

EYE = 7.0  # camera distance (a): the pair near the origin fills the view
STRIP_HEIGHT = 320  # px of each moment in the strip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("log", help="vesipair MCAP log of a pair run")
    parser.add_argument("--out-dir", default="docs/results", help="where the PNGs go (default docs/results)")
    parser.add_argument("--offset", type=int, default=80, help="steps before and after the closest approach (default 80)")
    args = parser.parse_args()
    closest = closest_step(args.log)
    steps = [closest - args.offset, closest, closest + args.offset]
    with tempfile.TemporaryDirectory() as tmp:
        rrd = os.path.join(tmp, "run.rrd")
        convert(args.log, rrd, wrong_colours=False, eye=EYE)
        views = []
        for step in steps:
            view = os.path.join(tmp, f"view_{step}.png")
            render(rrd, os.path.join(tmp, f"window_{step}.png"), view, step, "1200x750", 1.0)
            views.append(Image.open(view).convert("RGB"))
    os.makedirs(args.out_dir, exist_ok=True)
    close = os.path.join(args.out_dir, "rerun_close_passage.png")
    views[1].save(close, optimize=True)
    scaled = [v.resize((round(v.width * STRIP_HEIGHT / v.height), STRIP_HEIGHT)) for v in views]
    strip = Image.new("RGB", (sum(v.width for v in scaled), STRIP_HEIGHT), (13, 13, 13))
    x = 0
    for step, v in zip(steps, scaled):
        strip.paste(v, (x, 0))
        ImageDraw.Draw(strip).text((x + 10, 8), f"step {step}", fill=(230, 230, 230))
        x += v.width
    path = os.path.join(args.out_dir, "rerun_passage_strip.png")
    strip.save(path, optimize=True)
    print(f"{close}, {path}: steps {steps} (closest approach at {closest})")


if __name__ == "__main__":
    main()
