#!/usr/bin/env python3
"""Render a rerun recording headless at one step and save screenshots (for CI).

    python render_rrd.py RUN.rrd -o shot.png [--view-out view3d.png] [--step N]

Spawns the viewer of the installed rerun-sdk (`rerun` beside this Python) with --headless
on a free local port, opens RUN.rrd, seeks the `step` timeline to N (default: the last
step) paused, and saves the whole window to -o and the 3D view alone to --view-out.

Needs a Vulkan driver: with no GPU, Mesa's lavapipe (Debian: mesa-vulkan-drivers). The GL
backend does not work headless ("Failed to get render context"). No display is needed.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import time

import rerun as rr

# Viewer settings for a reproducible picture: load the whole file at once (through the
# viewer catalog, chunks are fetched lazily and may be missing from the screenshot), and
# no notification toasts or window buttons over the views.
SETTINGS = {"use_viewer_catalog": False, "show_notification_toasts": False, "custom_window_decorations": False}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def render(rrd: str, out: str, view_out: str | None, step: int | None, size: str, settle: float) -> int:
    """Save the screenshots; returns the step shown."""
    viewer = rr.Viewer.spawn(
        headless=True,
        port=free_port(),
        executable_path=os.path.join(os.path.dirname(sys.executable), "rerun"),
        extra_args=["--window-size", size],
    )
    try:
        viewer.set_settings(SETTINGS)
        viewer.open(os.path.abspath(rrd))
        state = viewer.get_state()
        if step is None:
            (recording,) = state.recordings
            step = next(t.end for t in recording.timelines if t.name == "step")
        viewer.set_time("step", sequence=step, play_state="paused")
        time.sleep(settle)  # the plots animate their y range to fit the data
        viewer.save_screenshot(os.path.abspath(out))
        if view_out:
            view3d = next(v for v in state.views if v.view_class == "3D")
            viewer.save_screenshot(os.path.abspath(view_out), view_id=view3d.view_id)
    finally:
        viewer.quit()
    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("rrd", help="recording to render")
    parser.add_argument("-o", "--out", required=True, help="PNG of the whole viewer")
    parser.add_argument("--view-out", help="PNG of the 3D view alone")
    parser.add_argument("--step", type=int, help="step to show (default: the last)")
    parser.add_argument("--size", default="1200x750", help="window size in points (default 1200x750)")
    parser.add_argument("--settle", type=float, default=1.0, help="seconds to wait before the screenshot")
    args = parser.parse_args()
    t0 = time.monotonic()
    step = render(args.rrd, args.out, args.view_out, args.step, args.size, args.settle)
    print(f"{args.out}: step {step}, rendered in {time.monotonic() - t0:.1f} s")


if __name__ == "__main__":
    main()
