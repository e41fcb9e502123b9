#!/usr/bin/env python3
"""Convert a vesipair MCAP log into a rerun recording (.rrd).

    python export_rerun.py LOG.mcap -o OUT.rrd [--eye-distance A] [--wrong-colours]
    python export_rerun.py LOG.mcap --closest-step

What the recording holds (entity paths):

* ``world/vesicle/<i>``  Mesh3D of each membrane at every recorded state: vertex positions
  (a), triangles from ``/vesicle/<i>/mesh`` (logged once per topology, with the first state) and
  vertex colours from the tension, with the colour map of the Foxglove view (blue -> white
  -> red, ``src/log/viz.rs``) over the range recorded in ``/run`` (tension_color_min/max).
* ``world/r12``          Arrows3D from the centroid of vesicle 0 to that of vesicle 1.
* ``plots/...``          Scalars: R12 x/y/z and the smallest gap (``/pair``), tension min/max
  per membrane (``/vesicle/<i>/state``), and from ``/solver`` the area and volume drift
  A/A0-1, V/V0-1 per membrane (before the solver projects back) and the tension iterations.
* ``log``                TextLog of ``/log``.

Timelines: ``step`` (sequence) and ``sim_time`` (duration; one simulated time unit
eta a^3/kappa is written as one second, as the MCAP log_time does).

The log is read linearly (no index needed), so a truncated log (a run killed mid-write, a
partial copy) converts up to its last complete chunk, with a warning.

``--wrong-colours`` paints every vertex one grey: a debugging aid that lets the render
check (check_render.py) be shown to fail.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections import Counter

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap_protobuf.decoder import DecoderFactory

# /scene and /vesicle/<i>/points only repeat the states for Foxglove: ignored.
VIEWER_SCHEMAS = {"foxglove.SceneUpdate", "foxglove.PointCloud"}
# foxglove.Log level codes -> rerun TextLog levels
LOG_LEVELS = {1: "DEBUG", 2: "INFO", 3: "WARN", 4: "ERROR", 5: "CRITICAL"}
GREY = np.array([128, 128, 128], dtype=np.uint8)

# Diverging map of src/log/viz.rs (TensionColors::color): blue at min, light grey at the
# middle, red at max, linear in between, clamped outside.
BLUE = np.array([0.23, 0.30, 0.75])
MID = np.array([0.87, 0.87, 0.87])
RED = np.array([0.71, 0.02, 0.15])


def tension_colours(tension: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """RGB uint8 colours of `tension` (N,), exactly as the Foxglove point cloud stores them."""
    s = np.clip((tension - lo) / (hi - lo), 0.0, 1.0)[:, None]
    low = BLUE + (MID - BLUE) * (2.0 * s)
    high = MID + (RED - MID) * (2.0 * s - 1.0)
    rgb = np.where(s < 0.5, low, high)
    return np.clip(np.round(rgb * 255.0), 0, 255).astype(np.uint8)


def eye_distance(run_info) -> float:
    """Distance (a) of a camera on the z axis that sees the whole passage: the centroids
    go to ±R12.x/2 and a membrane reaches about 1.5 a beyond its centroid; the viewer's
    field of view shows about ±1/2.2 of the distance across."""
    x_end = tomllib.loads(run_info.scene_toml).get("pair", {}).get("x_end", 0.0)
    extent = max(abs(run_info.r12_initial.x), abs(x_end)) / 2.0 + 1.5
    return 2.2 * extent


def blueprint(eye: float) -> rrb.Blueprint:
    """A 3D view looking down the vorticity axis z from `eye` (a), beside the time-series
    plots."""
    view3d = rrb.Spatial3DView(
        name="membranes (tension)",
        origin="world",
        eye_controls=rrb.EyeControls3D(position=[0.0, 0.0, eye], look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 1.0, 0.0]),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(name="R12 (a)", origin="plots/r12"),
        rrb.TimeSeriesView(name="smallest gap (a)", origin="plots/min_gap"),
        rrb.TimeSeriesView(name="tension (κ/a²)", origin="plots/tension"),
        rrb.TimeSeriesView(name="A/A⁰−1, V/V⁰−1", origin="plots/drift"),
        rrb.TimeSeriesView(name="tension iterations", origin="plots/tension_iterations"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(view3d, plots, column_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


class Converter:
    """Turns decoded vesipair messages into rerun log calls, one message at a time."""

    def __init__(self, rec: rr.RecordingStream, wrong_colours: bool, eye: float | None):
        self.rec = rec
        self.wrong_colours = wrong_colours
        self.eye = eye  # camera distance (a); None: the whole passage (eye_distance)
        self.blueprint_sent = False
        self.colour_range: tuple[float, float] | None = None
        self.vertex_count: dict[int, int] = {}  # vesicle -> vertices of its current mesh
        self.new_triangles: dict[int, np.ndarray] = {}  # topologies not yet logged
        self.centroid0: tuple[int, np.ndarray] | None = None  # (step, centroid of vesicle 0)
        self.last_step = -1
        self.skipped: Counter[str] = Counter()

    def time(self, step: int, t: float) -> None:
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("sim_time", duration=t)
        self.last_step = max(self.last_step, step)

    def scalar(self, path: str, value: float) -> None:
        self.rec.log(f"plots/{path}", rr.Scalars(value))

    def handle(self, topic: str, schema: str, record, msg) -> None:
        """Log `msg`, decoded from the MCAP message `record` on `topic`."""
        if schema == "vesipair.v1.RunInfo":
            self.colour_range = (msg.tension_color_min, msg.tension_color_max)
            eye = self.eye if self.eye is not None else eye_distance(msg)
            self.rec.send_blueprint(blueprint(eye), make_active=True, make_default=True)
            self.blueprint_sent = True
        elif schema == "vesipair.v1.MeshTopology":
            # Recorded just before the vesicle's state of the same step (MeshTopology has no
            # time), so its triangles are logged with that state.
            self.vertex_count[msg.vesicle] = msg.vertex_count
            self.new_triangles[msg.vesicle] = np.asarray(msg.triangles, dtype=np.uint32).reshape(-1, 3)
        elif schema == "vesipair.v1.VesicleState":
            self.vesicle_state(msg)
        elif schema == "vesipair.v1.PairState":
            self.time(msg.step, msg.time)
            for axis in "xyz":
                self.scalar(f"r12/{axis}", getattr(msg.r12, axis))
            self.scalar("min_gap", msg.min_gap)
        elif schema == "vesipair.v1.SolverStats":
            self.time(msg.step, msg.time)
            self.scalar("tension_iterations", msg.tension_iterations)
            for i, (da, dv) in enumerate(zip(msg.area_drift, msg.volume_drift)):
                self.scalar(f"drift/area/{i}", da)
                self.scalar(f"drift/volume/{i}", dv)
        elif schema == "foxglove.Log":
            # log_time is round(t * 1e9) ns and sequence the step (docs/log-format.md)
            self.time(record.sequence, record.log_time * 1e-9)
            self.rec.log("log", rr.TextLog(msg.message, level=LOG_LEVELS.get(msg.level, "INFO")))
        elif schema not in VIEWER_SCHEMAS:
            self.skipped[f"{topic} ({schema})"] += 1

    def vesicle_state(self, msg) -> None:
        i = msg.vesicle
        n = len(msg.tension)
        if self.colour_range is None or self.vertex_count.get(i) != n:
            self.skipped[f"/vesicle/{i}/state (no /run or mesh before it)"] += 1
            return
        self.time(msg.step, msg.time)
        tension = np.asarray(msg.tension)
        colours = np.tile(GREY, (n, 1)) if self.wrong_colours else tension_colours(tension, *self.colour_range)
        self.rec.log(
            f"world/vesicle/{i}",
            rr.Mesh3D.from_fields(
                vertex_positions=np.asarray(msg.positions, dtype=np.float32).reshape(-1, 3),
                vertex_colors=colours,
                triangle_indices=self.new_triangles.pop(i, None),
            ),
        )
        self.scalar(f"tension/{i}/min", tension.min())
        self.scalar(f"tension/{i}/max", tension.max())
        c = np.array([msg.centroid.x, msg.centroid.y, msg.centroid.z])
        if i == 0:
            self.centroid0 = (msg.step, c)
        elif i == 1 and self.centroid0 is not None and self.centroid0[0] == msg.step:
            c0 = self.centroid0[1]
            self.rec.log("world/r12", rr.Arrows3D(origins=[c0], vectors=[c - c0], colors=[[40, 40, 40]]))


def convert(log_path: str, out_path: str, wrong_colours: bool, eye: float | None) -> int:
    """Write `out_path` from `log_path`; returns the number of messages read."""
    rec = rr.RecordingStream("vesipair")
    rec.set_log_time_enabled(False)  # the wall clock of the conversion means nothing here
    # the blueprint follows with the run record, whose passage sets the camera distance
    rec.save(out_path)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    conv = Converter(rec, wrong_colours, eye)
    count = 0
    with open(log_path, "rb") as f:
        # Linear reading in file order: needs neither the summary nor the chunk index.
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                conv.handle(channel.topic, schema.name, message, decoded)
                count += 1
        except McapError as err:  # EndOfFile for a cut file; a bad record for a damaged one
            print(
                f"warning: {log_path} ends early ({type(err).__name__}{': ' + str(err) if str(err) else ''}); "
                f"converted the {count} messages read before that, up to step {conv.last_step}",
                file=sys.stderr,
            )
    if not conv.blueprint_sent:
        rec.send_blueprint(blueprint(eye or 7.0), make_active=True, make_default=True)
    rec.disconnect()  # flushes and closes the file, writing the .rrd footer
    for what, n in conv.skipped.items():
        print(f"note: skipped {n} messages on {what}", file=sys.stderr)
    return count


def closest_step(log_path: str) -> int:
    """The step of the smallest gap between the membranes (the closest approach) in the
    /pair records of `log_path`."""
    best: tuple[float, int] | None = None
    with open(log_path, "rb") as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for _, channel, _, msg in reader.iter_decoded_messages(topics=["/pair"], log_time_order=False):
                if best is None or msg.min_gap < best[0]:
                    best = (msg.min_gap, msg.step)
        except McapError:
            pass  # a truncated log: its closest approach so far
    if best is None:
        sys.exit(f"error: {log_path} has no /pair record")
    return best[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("log", help="vesipair MCAP log")
    parser.add_argument("-o", "--out", help="output .rrd file")
    parser.add_argument(
        "--closest-step", action="store_true", help="print the step of the closest approach (smallest gap) and exit"
    )
    parser.add_argument("--wrong-colours", action="store_true", help="paint every vertex grey (to test the render check)")
    parser.add_argument(
        "--eye-distance", type=float, metavar="A", help="camera distance on the z axis in a (default: the whole passage in view)"
    )
    args = parser.parse_args()
    if args.closest_step:
        print(closest_step(args.log))
        return
    if args.out is None:
        parser.error("-o/--out OUT.rrd is required")
    count = convert(args.log, args.out, args.wrong_colours, args.eye_distance)
    if count == 0:
        sys.exit(f"error: {args.log} holds no complete message")
    print(f"{args.out}: {count} messages read")


if __name__ == "__main__":
    main()
