#!/usr/bin/env python3
"""Loose pixel checks on a headless rerun screenshot of a vesipair recording.

    python check_render.py VIEW3D.png [--colours] [--blobs N] [--rrd RUN.rrd] [--crop L,T,R,B]

VIEW3D.png is the 3D view alone (render_rrd.py --view-out), or a whole-window screenshot
with --crop giving the 3D view as fractions of the width and height. Checks:

1. not blank (always): some pixels stand out from the background and some are bright;
2. --colours: a share of the membrane pixels lies on the colour map of export_rerun.py
   (a blue or red colour of the map, times a shading factor), as at a close passage,
   where the tension varies most; an export painted one grey has none;
3. --blobs N: the bright pixels close to the map (the light middle included) form N
   separate connected regions of a reasonable size (two for a pair apart).

With --rrd, also a structural check of the recording (`rerun rrd print`): a Mesh3D with
positions, triangles and colours for each membrane, the R12 arrow and every scalar series.

Prints one line per check and exits 1 if any fails.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from collections import deque

import numpy as np
from PIL import Image

from export_rerun import tension_colours

MAP = tension_colours(np.linspace(0.0, 1.0, 101), 0.0, 1.0).astype(np.float32)  # (101, 3)
CHROMATIC = np.abs(np.linspace(0.0, 1.0, 101) - 0.5) > 0.15  # the map away from its grey middle
BRIGHT = 60  # brighter than the background (13) and the grid lines (<= 46) of rerun's dark theme
SHADING = (0.35, 1.15)  # accepted factor between a rendered pixel and the map colour
TOLERANCE = 15.0  # accepted RGB distance (0-255) from a scaled map colour for check 2
LOOSE = 25.0  # the same for the membrane mask of check 3 (colours blend across triangles)
MIN_CHROMATIC = 0.05  # check 2: fraction of the membrane pixels
MIN_BLOB = 0.005  # check 3: a membrane covers at least this fraction of the view
MESH = {"Mesh3D:vertex_positions", "Mesh3D:triangle_indices", "Mesh3D:vertex_colors"}
SERIES = ["r12/x", "r12/y", "r12/z", "min_gap", "tension_iterations"] + [
    f"{what}/{i}{end}" for i in (0, 1) for what, end in (("tension", "/min"), ("tension", "/max"), ("drift/area", ""), ("drift/volume", ""))
]


def map_match(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For pixels (N, 3): distance to the nearest scaled map colour and that colour's index."""
    scale = np.clip((rgb @ MAP.T) / (MAP * MAP).sum(1), *SHADING)  # (N, 101) best factor
    dist = np.linalg.norm(rgb[:, None, :] - scale[:, :, None] * MAP[None], axis=2)
    nearest = dist.argmin(1)
    return dist[np.arange(len(rgb)), nearest], nearest


def components(mask: np.ndarray) -> list[int]:
    """Sizes of the 4-connected regions of `mask`, largest first."""
    seen = np.zeros_like(mask)
    sizes = []
    h, w = mask.shape
    for start in zip(*np.nonzero(mask)):
        if seen[start]:
            continue
        seen[start] = True
        queue, size = deque([start]), 0
        while queue:
            y, x = queue.popleft()
            size += 1
            for ny, nx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                if 0 <= ny < h and 0 <= nx < w and mask[ny, nx] and not seen[ny, nx]:
                    seen[ny, nx] = True
                    queue.append((ny, nx))
        sizes.append(size)
    return sorted(sizes, reverse=True)


def check(image: np.ndarray, colours: bool, blobs: int | None) -> list[tuple[str, bool, str]]:
    """The checks asked for on an RGB image (H, W, 3) of the 3D view: (name, passed,
    detail)."""
    area = image.shape[0] * image.shape[1]
    rgb = image.reshape(-1, 3).astype(np.float32)
    values, counts = np.unique(image.reshape(-1, 3), axis=0, return_counts=True)
    background = values[counts.argmax()].astype(np.float32)
    standing_out = (np.abs(rgb - background).max(1) > 10).mean()
    bright = rgb.max(1) > BRIGHT
    results = [("not blank", standing_out > 0.02 and bright.any(), f"{standing_out:.1%} of pixels differ from the background")]

    dist = np.full(len(rgb), np.inf, dtype=np.float32)
    nearest = np.zeros(len(rgb), dtype=int)
    dist[bright], nearest[bright] = map_match(rgb[bright])
    membrane = dist < LOOSE
    if colours:
        chromatic = (dist < TOLERANCE) & CHROMATIC[nearest]
        share = chromatic.sum() / max(int(membrane.sum()), 1)
        n_blue = int((chromatic & (nearest < 50)).sum())
        n_red = int((chromatic & (nearest > 50)).sum())
        results.append(
            (
                "tension colours",
                share >= MIN_CHROMATIC,
                f"{share:.1%} of {int(membrane.sum())} membrane pixels on the map ({n_blue} blue, {n_red} red), {MIN_CHROMATIC:.0%} needed",
            )
        )
    if blobs is not None:
        sizes = components(membrane.reshape(image.shape[:2]))
        big = [s for s in sizes if s >= MIN_BLOB * area]
        results.append(("membranes", len(big) == blobs, f"{len(big)} regions of >= {MIN_BLOB:.1%} of the view (sizes {big[:4]} px), {blobs} expected"))
    return results


def structure(rrd: str) -> tuple[str, bool, str]:
    """Check the entities and components that `rerun rrd print` lists for `rrd`."""
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    listing = subprocess.run([rerun, "rrd", "print", rrd], capture_output=True, text=True, check=True).stdout
    columns: dict[str, set[str]] = {}
    for path, cols in re.findall(r" - (/\S+) - data columns: \[(.*)\]", listing):
        columns.setdefault(path, set()).update(cols.split())
    wanted = {f"/world/vesicle/{i}": MESH for i in (0, 1)}
    wanted["/world/r12"] = {"Arrows3D:origins", "Arrows3D:vectors"}
    wanted.update({f"/plots/{s}": {"Scalars:scalars"} for s in SERIES})
    missing = [f"{path} {sorted(cols - columns.get(path, set()))}" for path, cols in wanted.items() if not cols <= columns.get(path, set())]
    return ("structure", not missing, f"{len(wanted)} entities as expected" if not missing else "missing: " + "; ".join(missing))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("image", help="PNG screenshot")
    parser.add_argument("--crop", help="3D view as fractions L,T,R,B of a whole-window screenshot")
    parser.add_argument("--colours", action="store_true", help="check the tension colours (at a close passage)")
    parser.add_argument("--blobs", type=int, help="check that this many separate membranes are seen")
    parser.add_argument("--rrd", help="also check the structure of this recording")
    args = parser.parse_args()
    image = Image.open(args.image).convert("RGB")
    if args.crop:
        l, t, r, b = (float(v) for v in args.crop.split(","))
        w, h = image.size
        image = image.crop((round(l * w), round(t * h), round(r * w), round(b * h)))
    results = check(np.asarray(image), args.colours, args.blobs)
    if args.rrd:
        results.append(structure(args.rrd))
    for name, passed, detail in results:
        print(f"{'PASS' if passed else 'FAIL'} {name}: {detail}")
    sys.exit(0 if all(passed for _, passed, _ in results) else 1)


if __name__ == "__main__":
    main()
