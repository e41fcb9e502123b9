#!/usr/bin/env python3
"""Check a vesipair MCAP log with readers nobody on the project wrote.

    python3 tools/check_log.py LOG.mcap --summary SUMMARY.json --rust INSPECT.json

SUMMARY.json is written by `vesipair run --summary`, INSPECT.json by
`vesipair inspect LOG --json INSPECT.json` (the project's own Rust reader).

The log is read with the PyPI packages `mcap`, `mcap-protobuf-support` (decoding every
message from the FileDescriptorSets stored in the file) and `foxglove-schemas-protobuf`
(Foxglove's published classes, for the viewer topics). Versions: tools/requirements.txt.

Checks:
  1. every message of every channel decodes; per-topic counts and steps;
  2. counts, steps, times and derived figures against the summary JSON and the
     "run"/"summary" metadata;
  3. the topic table and the sampled values of the Rust reader (INSPECT.json);
  4. the viewer topics parsed again with Foxglove's published classes, against the
     typed states;
  5. metadata "summary" status and the scene.toml attachment.

Prints a report and exits 0 if every check passed, 1 if any failed, 2 if the inputs
cannot be read at all.
"""

import argparse
import json
import math
import os
import struct
import sys
from array import array
from collections import OrderedDict, defaultdict

try:
    import tomllib  # Python >= 3.11
except ModuleNotFoundError:  # pragma: no cover - older Pythons
    try:
        import tomli as tomllib
    except ModuleNotFoundError:
        tomllib = None

try:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    from google.protobuf.descriptor_pb2 import FileDescriptorSet
    from google.protobuf.descriptor_pool import DescriptorPool
    from foxglove_schemas_protobuf.Log_pb2 import Log
    from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
    from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
except ImportError as e:  # pragma: no cover
    print(f"check_log: cannot import the reader packages ({e}); install them with\n"
          f"  pip install -r {os.path.join(os.path.dirname(__file__), 'requirements.txt')}",
          file=sys.stderr)
    sys.exit(2)

try:
    from google.protobuf import unknown_fields as _unknown_fields
except ImportError:  # pragma: no cover - protobuf < 4.22
    _unknown_fields = None

N_VESICLES = 2
FRAME = "world"
TYPED = {
    "/run": "vesipair.v1.RunInfo",
    "/pair": "vesipair.v1.PairState",
    "/solver": "vesipair.v1.SolverStats",
}
VIEWER_SCHEMAS = {
    "/scene": "foxglove.SceneUpdate",
    "/log": "foxglove.Log",
}
for _i in range(N_VESICLES):
    TYPED[f"/vesicle/{_i}/mesh"] = "vesipair.v1.MeshTopology"
    TYPED[f"/vesicle/{_i}/state"] = "vesipair.v1.VesicleState"
    VIEWER_SCHEMAS[f"/vesicle/{_i}/points"] = "foxglove.PointCloud"
EXPECTED_SCHEMAS = {**TYPED, **VIEWER_SCHEMAS}
PUBLISHED = {"foxglove.SceneUpdate": SceneUpdate, "foxglove.PointCloud": PointCloud,
             "foxglove.Log": Log}
MAX_DETAILS = 5


# ---------------------------------------------------------------------------- helpers


def log_time(t):
    """round(t * 1e9) as the Rust writer does it (f64::round: halves away from zero)."""
    x = t * 1e9
    if not math.isfinite(x):
        return None
    f = math.floor(x)
    # x - floor(x) is exact for doubles, so this is correct rounding, not floor(x + 0.5)
    r = f + 1 if x - f >= 0.5 else f
    return max(int(r), 0)


def plural(k, word):
    return f"{k} {word}" + ("" if k == 1 else "s")


def bits(x):
    return struct.pack("<d", x)


def same(a, b):
    """Bitwise equality of doubles (JSON null stands for a non-finite value)."""
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, float) and isinstance(b, float):
        return bits(a) == bits(b)
    return a == b


def same_vec(a, b):
    if a is None or b is None:
        return a is None and b is None
    return len(a) == len(b) and all(same(float(x), float(y)) for x, y in zip(a, b))


def close(a, b, rel):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= rel * max(abs(a), abs(b))


def vec(v):
    return [v.x, v.y, v.z]


def fmt_steps(steps):
    """Compact description of a sorted list of steps."""
    if not steps:
        return "none"
    if len(steps) == 1:
        return f"{steps[0]}"
    d = steps[1] - steps[0]
    if d > 0 and all(b - a == d for a, b in zip(steps, steps[1:])):
        return f"{steps[0]}..{steps[-1]}" + (f" every {d}" if d != 1 else "")
    return f"{len(steps)} steps in {steps[0]}..{steps[-1]} (irregular)"


def diff_steps(got, want):
    got, want = set(got), set(want)
    missing, extra = sorted(want - got), sorted(got - want)
    parts = []
    if missing:
        parts.append(f"missing {len(missing)} (first {missing[:5]})")
    if extra:
        parts.append(f"unexpected {len(extra)} (first {extra[:5]})")
    return "; ".join(parts)


def is_repeated(fd):
    """FieldDescriptor.label is gone in protobuf 7; older versions lack is_repeated."""
    r = getattr(fd, "is_repeated", None)
    if r is not None:
        return r
    return fd.label == fd.LABEL_REPEATED


def has_unknown_fields(msg):
    """True if msg (recursively) holds fields its class does not know."""
    if _unknown_fields is not None:
        if len(_unknown_fields.UnknownFieldSet(msg)):
            return True
    else:  # pragma: no cover
        if len(msg.UnknownFields()):
            return True
    for fd, value in msg.ListFields():
        if fd.message_type is None:
            continue
        if is_repeated(fd):
            if any(has_unknown_fields(m) for m in value):
                return True
        elif has_unknown_fields(value):
            return True
    return False


def package_versions():
    from importlib import metadata

    out = []
    for name in ("mcap", "mcap-protobuf-support", "protobuf", "foxglove-schemas-protobuf"):
        try:
            out.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            out.append(f"{name} ?")
    return ", ".join(out)


class Report:
    """Collects checks; one line per check, however many messages it covers."""

    def __init__(self):
        self.passed = 0
        self.failed = []
        self.tallies = OrderedDict()

    def section(self, title):
        self.flush()
        print(f"\n== {title}")

    def info(self, text):
        print(f"   {text}")

    def check(self, ok, what, detail=""):
        if ok:
            self.passed += 1
            print(f"   ok    {what}")
        else:
            self.failed.append(f"{what}: {detail}" if detail else what)
            print(f"   FAIL  {what}" + (f": {detail}" if detail else ""))
        return ok

    def tally(self, what, ok, detail=""):
        """A check over many items: reported (once) at the next section or flush()."""
        t = self.tallies.setdefault(what, [0, 0, []])
        t[0] += 1
        if not ok:
            t[1] += 1
            if len(t[2]) < MAX_DETAILS:
                t[2].append(detail)
        return ok

    def flush(self):
        for what, (n, bad, details) in self.tallies.items():
            if bad == 0:
                self.check(True, f"{what} ({n}/{n})")
            else:
                more = f"; ... {bad - len(details)} more" if bad > len(details) else ""
                self.check(False, f"{what} ({bad} of {n} wrong)", "; ".join(details) + more)
        self.tallies.clear()


# ---------------------------------------------------------------------------- the checks


def expected_state_steps(n, every, checkpoint_every):
    """Steps with typed states: 0, every `every`-th and `checkpoint_every`-th step, the last."""
    steps = {0, n}
    for s in range(1, n + 1):
        if s % every == 0 or s % checkpoint_every == 0:
            steps.add(s)
    return sorted(steps)


def compare_descriptors(file_desc, pub_desc, path, problems, seen):
    """Field-by-field comparison of a message type stored in the file with Foxglove's."""
    if pub_desc.full_name in seen:
        return
    seen.add(pub_desc.full_name)
    if file_desc.full_name != pub_desc.full_name:
        problems.append(f"{path}: type {file_desc.full_name} vs {pub_desc.full_name}")
        return
    pub_fields = {f.number: f for f in pub_desc.fields}
    file_fields = {f.number: f for f in file_desc.fields}
    for num, pf in pub_fields.items():
        ff = file_fields.get(num)
        if ff is None:
            continue  # older/newer schema versions may add fields; unknowns are checked
        where = f"{pub_desc.full_name}.{pf.name}"
        if (ff.name, ff.type, is_repeated(ff)) != (pf.name, pf.type, is_repeated(pf)):
            problems.append(
                f"{where} (#{num}): file has {ff.name} type {ff.type} repeated "
                f"{is_repeated(ff)}, published {pf.name} type {pf.type} repeated "
                f"{is_repeated(pf)}"
            )
        elif pf.message_type is not None:
            compare_descriptors(ff.message_type, pf.message_type, where, problems, seen)
        elif pf.enum_type is not None:
            fv = {v.number: v.name for v in ff.enum_type.values}
            pv = {v.number: v.name for v in pf.enum_type.values}
            for k in fv.keys() & pv.keys():
                if fv[k] != pv[k]:
                    problems.append(f"{where}: enum value {k} is {fv[k]} vs {pv[k]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log", help="vesipair MCAP log")
    ap.add_argument("--summary", required=True, help="JSON written by `vesipair run --summary`")
    ap.add_argument("--rust", required=True, help="JSON written by `vesipair inspect --json`")
    args = ap.parse_args()

    try:
        with open(args.summary) as f:
            summary = json.load(f)
        with open(args.rust) as f:
            rust = json.load(f)
        size = os.path.getsize(args.log)
    except (OSError, ValueError) as e:
        print(f"check_log: cannot read the inputs: {e}", file=sys.stderr)
        return 2
    if tomllib is None:
        print("check_log: needs Python >= 3.11 (tomllib) or the `tomli` package",
              file=sys.stderr)
        return 2

    rep = Report()
    print(f"check_log: {args.log} ({size / 1e6:.2f} MB)")
    print(f"  summary {args.summary}, Rust reader {args.rust}")
    print(f"  Python {sys.version.split()[0]}; {package_versions()}")
    try:
        run(args, summary, rust, rep)
    except Exception as e:  # a reader blew up: that is a failure of the check, say which
        rep.flush()
        rep.check(False, "reading the log", f"{type(e).__name__}: {e}")
    rep.flush()

    print()
    if rep.failed:
        print(f"check_log: FAILED: {len(rep.failed)} of {rep.passed + len(rep.failed)} checks "
              f"failed for {args.log}:")
        for f in rep.failed:
            print(f"  - {f}")
        return 1
    print(f"check_log: PASSED: all {rep.passed} checks on {args.log}")
    return 0


def run(args, summary, rust, rep):
    # ---------------------------------------------------------------- 0. file structure
    rep.section("0. file structure (mcap reader, chunk CRCs validated)")
    with open(args.log, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        mcap_summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    rep.info(f"header: profile {header.profile!r}, library {header.library!r}")
    rep.check(mcap_summary is not None, "summary section present (indexed log)",
              "no summary: the log was not closed properly")
    if mcap_summary is not None:
        rep.check(rust.get("indexed") is True, "Rust reader also saw an indexed log",
                  f"inspect says indexed = {rust.get('indexed')}, warning {rust.get('warning')}")
        comp = sorted({c.compression or "none" for c in mcap_summary.chunk_indexes})
        rep.info(f"{len(mcap_summary.chunk_indexes)} chunks ({', '.join(comp)}), "
                 f"{len(mcap_summary.schemas)} schemas, {len(mcap_summary.channels)} channels")
        topics_in_file = {c.topic: c for c in mcap_summary.channels.values()}
        missing = sorted(set(EXPECTED_SCHEMAS) - set(topics_in_file))
        extra = sorted(set(topics_in_file) - set(EXPECTED_SCHEMAS))
        rep.check(not missing and not extra, f"channels are the {len(EXPECTED_SCHEMAS)} "
                  "expected topics", f"missing {missing}, unexpected {extra}")
        bad = []
        for topic, ch in sorted(topics_in_file.items()):
            sc = mcap_summary.schemas.get(ch.schema_id)
            want = EXPECTED_SCHEMAS.get(topic)
            got = (ch.message_encoding, sc.encoding if sc else None, sc.name if sc else None)
            if want is not None and got != ("protobuf", "protobuf", want):
                bad.append(f"{topic}: {got}")
        rep.check(not bad, "message encoding, schema encoding 'protobuf' and schema name of "
                  "every channel (foxglove.SceneUpdate, foxglove.PointCloud, foxglove.Log, "
                  "vesipair.v1.*)", "; ".join(bad))

    # ----------------------------------------------------------------- 1. decode all
    rep.section("1. every message decoded with mcap_protobuf.decoder.DecoderFactory")
    run_meta = metadata.get("run", {})

    def meta_int(key, fallback):
        try:
            return int(run_meta[key])
        except (KeyError, ValueError):
            rep.check(False, f"metadata run[{key!r}] is an integer", repr(run_meta.get(key)))
            return fallback

    every = meta_int("record.every", 1)
    viz_every = meta_int("record.viz_every", 10)
    checkpoint_every = meta_int("record.checkpoint_every", 1)
    n = summary.get("steps")
    if not isinstance(n, int):
        rep.check(False, "summary JSON has an integer `steps`", repr(n))
        return
    state_steps = expected_state_steps(n, max(every, 1), max(checkpoint_every, 1))
    viz_steps = list(range(0, n + 1, max(viz_every, 1)))
    sample_steps = {s["step"] for s in rust.get("samples", [])}
    keep_state_steps = set(viz_steps) | sample_steps

    counts = defaultdict(int)
    steps = defaultdict(list)
    log_times = defaultdict(list)  # topic -> [log_time]
    step_log_time = {}  # step -> log_time of the typed messages at that step
    run_info = None
    meshes = {}
    pairs = OrderedDict()  # step -> (time, r12, min_gap, contact_pairs)
    solvers = OrderedDict()  # step -> SolverStats (small)
    states = {}  # (vesicle, step) -> VesicleState, only at viz and sample steps
    logs = []
    schema_names = {}

    def same_time(topic, msg, t, what_step):
        lt = log_time(t)
        rep.tally("log_time == publish_time == round(time*1e9) on every typed per-step message",
                  msg.log_time == lt and msg.publish_time == lt,
                  f"{topic} step {what_step}: time {t!r} -> {lt}, log_time {msg.log_time}, "
                  f"publish_time {msg.publish_time}")
        prev = step_log_time.setdefault(what_step, msg.log_time)
        rep.tally("all typed messages of a step have the same log_time", prev == msg.log_time,
                  f"{topic} step {what_step}: {msg.log_time} vs {prev}")

    with open(args.log, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for schema, channel, msg, d in reader.iter_decoded_messages():
            topic = channel.topic
            schema_names[topic] = schema.name if schema else None
            counts[topic] += 1
            steps[topic].append(msg.sequence)
            log_times[topic].append(msg.log_time)
            if topic in TYPED and topic != "/run" and not topic.endswith("/mesh"):
                rep.tally("`step` field == MCAP sequence on every typed per-step message",
                          d.step == msg.sequence,
                          f"{topic}: step {d.step}, sequence {msg.sequence}")
                same_time(topic, msg, d.time, msg.sequence)
            if topic == "/run":
                run_info = d
                rep.tally("/run at step 0, log_time 0", msg.sequence == 0 and msg.log_time == 0,
                          f"sequence {msg.sequence}, log_time {msg.log_time}")
            elif topic == "/pair":
                pairs[msg.sequence] = (d.time, vec(d.r12), d.min_gap, d.contact_pairs,
                                       d.HasField("r12"))
            elif topic == "/solver":
                solvers[msg.sequence] = (d.dt, d.tension_iterations, d.tension_residual,
                                         list(d.area_drift), list(d.volume_drift),
                                         d.separations, d.far_coupling, d.step_limit)
            elif topic.endswith("/mesh"):
                i = int(topic.split("/")[2])
                rep.tally("mesh: vesicle field, step == sequence, triangles valid",
                          d.vesicle == i and d.step == msg.sequence
                          and len(d.triangles) % 3 == 0 and len(d.triangles) > 0
                          and max(d.triangles) < d.vertex_count,
                          f"{topic}: vesicle {d.vesicle}, step {d.step}/{msg.sequence}, "
                          f"{len(d.triangles)} indices, {d.vertex_count} vertices")
                meshes[i] = d
            elif topic.endswith("/state"):
                i = int(topic.split("/")[2])
                m = meshes.get(i)
                v = m.vertex_count if m else None
                want_vel = 0 if msg.sequence == 0 else 3 * (v or 0)
                rep.tally("state: vesicle field, 3V positions, V tensions, velocities (none "
                          "at step 0, 3V after), centroid; mesh recorded before it",
                          m is not None and d.vesicle == i and len(d.positions) == 3 * v
                          and len(d.tension) == v and len(d.velocities) == want_vel
                          and d.HasField("centroid"),
                          f"{topic} step {msg.sequence}: mesh {'ok' if m else 'missing'}, "
                          f"vesicle {d.vesicle}, {len(d.positions)} positions, "
                          f"{len(d.tension)} tensions, {len(d.velocities)} velocities")
                if m is not None:
                    da = abs(d.area / m.reference_area - 1)
                    dv = abs(d.volume / m.reference_volume - 1)
                    rep.tally("state area and volume equal the mesh references to 1e-9",
                              da < 1e-9 and dv < 1e-9,
                              f"{topic} step {msg.sequence}: |A/A0-1| {da:.3g}, |V/V0-1| {dv:.3g}")
                if msg.sequence in keep_state_steps:
                    states[(i, msg.sequence)] = d
                # centroid kept for every step: R12 == C2 - C1
                states.setdefault(("c", i, msg.sequence), vec(d.centroid))
            elif topic == "/log":
                logs.append((msg.sequence, msg.log_time, d.level, d.message))
    rep.flush()
    total = sum(counts.values())
    rep.check(total > 0, f"decoded {total} messages on {len(counts)} topics", "no messages")
    if mcap_summary is not None and mcap_summary.statistics is not None:
        by_id = {c.topic: cid for cid, c in mcap_summary.channels.items()}
        stat = mcap_summary.statistics.channel_message_counts
        bad = [f"{t}: {counts.get(t, 0)} decoded, statistics {stat.get(by_id[t])}"
               for t in by_id if stat.get(by_id[t], 0) != counts.get(t, 0)]
        rep.check(not bad and mcap_summary.statistics.message_count == total,
                  "decoded counts equal the file's Statistics record", "; ".join(bad))
    print(f"\n   {'topic':<20} {'schema (decoded as)':<26} {'messages':>8}  steps")
    if mcap_summary is not None:  # channels without messages (/log, often) too
        for c in mcap_summary.channels.values():
            sc = mcap_summary.schemas.get(c.schema_id)
            schema_names.setdefault(c.topic, sc.name if sc else None)
    for topic in sorted(schema_names):
        print(f"   {topic:<20} {str(schema_names[topic]):<26} {counts.get(topic, 0):>8}  "
              f"{fmt_steps(sorted(steps.get(topic, [])))}")
    for topic, st in steps.items():
        rep.tally("no topic has two messages at one step", len(set(st)) == len(st),
                  f"{topic}: {len(st) - len(set(st))} duplicates")
    for s, lt, level, text in logs:
        rep.info(f"/log step {s}: [{Log.Level.Name(level)}] {text}")

    # ----------------------------------------------------------------- 2. summary
    rep.section(f"2. against the summary JSON (steps N = {n}; metadata run: record.every = "
                f"{every}, viz_every = {viz_every}, checkpoint_every = {checkpoint_every})")

    def topic_steps_are(topic, want, what):
        got = sorted(steps.get(topic, []))
        rep.check(got == want, f"{topic}: {plural(len(want), 'message')}, {what}",
                  f"got {len(got)} messages ({fmt_steps(got)}): {diff_steps(got, want)}")

    topic_steps_are("/run", [0], "at step 0")
    topic_steps_are("/pair", list(range(1, n + 1)), f"steps 1..{n}")
    topic_steps_are("/solver", list(range(1, n + 1)), f"steps 1..{n}")
    for i in range(N_VESICLES):
        topic_steps_are(f"/vesicle/{i}/mesh", [0], "at step 0")
        topic_steps_are(f"/vesicle/{i}/state", state_steps,
                        "steps 0.." + str(n) + (" (every step)" if every == 1 else
                                                f" (every {every}, checkpoints, last)"))
    for topic in ["/scene"] + [f"/vesicle/{i}/points" for i in range(N_VESICLES)]:
        topic_steps_are(topic, viz_steps, f"steps 0..{viz_steps[-1]} every {viz_every}")
    bad = [s for s in steps.get("/log", []) if not 0 <= s <= n]
    rep.check(not bad, f"/log: {plural(counts.get('/log', 0), 'message')}, all within steps 0..{n}",
              f"steps {bad[:5]}")

    if run_info is None or not pairs:
        rep.check(False, "/run and /pair present", "cannot compare values")
        return
    ri0 = run_info.r12_initial
    last_step = next(reversed(pairs))
    last_r12 = pairs[last_step][1]
    delta_y = last_r12[1] - ri0.y
    delta_z = last_r12[2] - ri0.z
    rep.check(same(delta_y, summary.get("delta_y")),
              f"last /pair r12.y - /run r12_initial.y = {delta_y!r} == summary delta_y (bitwise)",
              f"summary has {summary.get('delta_y')!r}")
    rep.check(same(delta_z, summary.get("delta_z")),
              "last /pair r12.z - /run r12_initial.z == summary delta_z (bitwise)",
              f"{delta_z!r} vs {summary.get('delta_z')!r}")
    rep.check(same(run_info.r0, summary.get("r0")),
              f"summary r0 == RunInfo.r0 = {run_info.r0!r}", f"summary {summary.get('r0')!r}")
    rep.check(same_vec(vec(ri0), [summary.get(k) for k in ("x0", "y0", "z0")]),
              "summary x0, y0, z0 == RunInfo.r12_initial",
              f"{vec(ri0)} vs {[summary.get(k) for k in ('x0', 'y0', 'z0')]}")
    rep.check(same_vec(last_r12, summary.get("r12_final")),
              "summary r12_final == last /pair r12", f"{last_r12} vs {summary.get('r12_final')}")
    rep.check(same(pairs[last_step][0], summary.get("sim_time")),
              "summary sim_time == time of the last /pair",
              f"{pairs[last_step][0]!r} vs {summary.get('sim_time')!r}")
    for s, (t, r12, gap, contacts, has_r12) in pairs.items():
        c1, c2 = states.get(("c", 0, s)), states.get(("c", 1, s))
        if c1 is not None and c2 is not None:
            rep.tally("/pair r12 == centroid 2 - centroid 1 of the states (bitwise)",
                      has_r12 and same_vec(r12, [b - a for a, b in zip(c1, c2)]),
                      f"step {s}: {r12} vs {[b - a for a, b in zip(c1, c2)]}")
    # figures the summary accumulates over the steps
    gap, gap_x = math.inf, None
    for s, (t, r12, g, contacts, _) in pairs.items():
        if g < gap:
            gap, gap_x = g, r12[0]
    contact_steps = sum(1 for p in pairs.values() if p[3] > 0)
    iters = sum(v[1] for v in solvers.values())
    derived = OrderedDict([
        ("min_gap", gap),
        ("min_gap_x", gap_x),
        ("contact_steps", contact_steps),
        ("separations", sum(v[5] for v in solvers.values())),
        ("far_coupling_steps", sum(1 for v in solvers.values() if v[6])),
        ("tension_residual_max", max((v[2] for v in solvers.values()), default=0.0)),
        ("area_drift_max", max((abs(x) for v in solvers.values() for x in v[3]), default=0.0)),
        ("volume_drift_max", max((abs(x) for v in solvers.values() for x in v[4]), default=0.0)),
        ("tension_iterations_mean", iters / max(len(solvers), 1)),
    ])
    bad = [f"{k}: log gives {v!r}, summary {summary.get(k)!r}" for k, v in derived.items()
           if not same(float(v) if isinstance(summary.get(k), float) else v, summary.get(k))]
    rep.check(not bad, "summary " + ", ".join(derived) + " == the same figures computed from "
              "/pair and /solver", "; ".join(bad))
    dts = {v[0] for v in solvers.values()}
    # the step is time.dt, or time.contact_dt (if set and smaller) at a close passage
    try:
        close_dt = float(run_meta.get("time.contact_dt", "0"))
    except ValueError:
        close_dt = 0.0
    allowed = {summary.get("dt")} | ({close_dt} if 0.0 < close_dt < summary.get("dt") else set())
    # under the step control (time.tolerance > 0) a step is that, or the limit the last
    # step's record allows if smaller, halved up to 4 times if its semi-implicit solve
    # did not converge (sim::step_control::IMPLICIT_HALVINGS)
    try:
        halvings = 5 if float(run_meta.get("time.tolerance", "0")) > 0.0 else 1
    except ValueError:
        halvings = 1

    def expected(step):
        limit = solvers[step - 1][7] if step - 1 in solvers else 0.0
        return {min(b, limit) / 2 ** k if limit > 0.0 else b / 2 ** k
                for b in allowed for k in range(halvings)}
    off = [(k, v[0]) for k, v in sorted(solvers.items()) if v[0] not in expected(k)]
    rep.check(not off and summary.get("dt") in dts | allowed,
              f"/solver dt in {sorted(allowed)} (time.dt, time.contact_dt), or the last "
              "record's step_limit (the step control)",
              f"steps with another dt: {off[:5]}")
    rep.check(
        (run_info.record_every, run_info.viz_every, run_info.checkpoint_every)
        == (every, viz_every, checkpoint_every),
        "RunInfo record_every, viz_every, checkpoint_every == metadata run",
        f"RunInfo {(run_info.record_every, run_info.viz_every, run_info.checkpoint_every)}")
    rep.check(run_info.code_version == run_meta.get("code_version"),
              f"RunInfo code_version == metadata run: {run_info.code_version!r}",
              f"metadata {run_meta.get('code_version')!r}")
    # metadata "summary" is the same summary as strings
    sm = metadata.get("summary", {})
    bad = []
    for k, v in summary.items():
        if k not in sm:
            bad.append(f"{k} missing")
            continue
        try:
            mv = json.loads(sm[k])
        except ValueError:
            mv = sm[k]
        if not (same_vec(mv, v) if isinstance(v, list) else same(
                float(mv) if isinstance(v, float) else mv, v)):
            bad.append(f"{k}: {sm[k]!r} vs {v!r}")
    rep.check(not bad, f"metadata \"summary\" holds the same {len(summary)} values as the "
              "summary JSON", "; ".join(bad[:MAX_DETAILS]))

    # ----------------------------------------------------------------- 3. Rust reader
    rep.section("3. against the Rust reader (vesipair inspect --json)")
    rt = {t["topic"]: t for t in rust.get("topics", [])}
    mine = {t for t, k in counts.items() if k > 0}  # Rust lists topics with messages
    rep.check(set(rt) == mine, "same set of topics with messages",
              f"Rust only {sorted(set(rt) - mine)}, Python only {sorted(mine - set(rt))}")
    for topic in sorted(set(rt) & mine):
        st = steps[topic]
        mine = (schema_names[topic], counts[topic], min(st), max(st),
                min(log_times[topic]) * 1e-9, max(log_times[topic]) * 1e-9)
        theirs = tuple(rt[topic].get(k) for k in ("schema", "messages", "first_step",
                                                  "last_step", "first_time", "last_time"))
        rep.tally("topic table: schema, messages, first/last step, first/last time",
                  mine[:4] == theirs[:4] and same(mine[4], theirs[4]) and same(mine[5], theirs[5]),
                  f"{topic}: Python {mine}, Rust {theirs}")
    samples = rust.get("samples", [])
    rep.check(len(samples) > 0, f"Rust reader sampled {len(samples)} steps: "
              f"{[s.get('step') for s in samples]}", "no samples in INSPECT.json")
    exact_sums = 0
    for smp in samples:
        s = smp.get("step")
        p = pairs.get(s)
        if p is None:
            rep.tally("sample steps exist in /pair", False, f"step {s}")
            continue
        t, r12, gap, _, _ = p
        rep.tally("sample time, log_time, r12, min_gap (bitwise)",
                  same(t, smp.get("time")) and log_time(t) == smp.get("log_time")
                  and same_vec(r12, smp.get("r12")) and same(gap, smp.get("min_gap")),
                  f"step {s}: Python {(t, log_time(t), r12, gap)}, Rust "
                  f"{(smp.get('time'), smp.get('log_time'), smp.get('r12'), smp.get('min_gap'))}")
        rv = {v.get("vesicle"): v for v in smp.get("vesicles", [])}
        for i in range(N_VESICLES):
            d = states.get((i, s))
            r = rv.get(i)
            if d is None and r is None:
                continue  # no typed state at this step (record.every > 1): both agree
            if d is None or r is None:
                rep.tally("sample vesicle states present on both sides", False,
                          f"step {s} vesicle {i}: Python {'ok' if d else 'missing'}, "
                          f"Rust {'ok' if r else 'missing'}")
                continue
            mine = OrderedDict([
                ("area", d.area), ("volume", d.volume),
                ("position0", list(d.positions[:3]) if len(d.positions) >= 3 else None),
                ("tension0", d.tension[0] if len(d.tension) else None),
                ("velocity0", list(d.velocities[:3]) if len(d.velocities) >= 3 else None),
            ])
            bad = [f"{k} {v!r} vs {r.get(k)!r}" for k, v in mine.items()
                   if not (same_vec(v, r.get(k)) if isinstance(v, list) or
                           isinstance(r.get(k), list) else same(v, r.get(k)))]
            rep.tally("sample area, volume, position0, tension0, velocity0 (bitwise)", not bad,
                      f"step {s} vesicle {i}: " + ", ".join(bad))
            py_sum = sum(d.tension)
            seq = -0.0
            for z in d.tension:  # Rust's Iterator::sum: a left fold in order
                seq += z
            exact_sums += same(seq, r.get("tension_sum"))
            rep.tally("sample tension_sum: Python sum() within 1e-12 relative",
                      close(py_sum, r.get("tension_sum"), 1e-12),
                      f"step {s} vesicle {i}: {py_sum!r} vs {r.get('tension_sum')!r}")
    n_sums = sum(len(s.get("vesicles", [])) for s in samples)
    rep.flush()
    rep.info(f"tension_sum bitwise equal to an in-order left fold: {exact_sums}/{n_sums}"
             + ("" if sys.version_info < (3, 12) else
                " (Python >= 3.12 sum() is compensated, hence the tolerance)"))

    # ----------------------------------------------------------------- 4. Foxglove classes
    rep.section("4. viewer topics parsed again with foxglove_schemas_protobuf "
                "(ParseFromString on the raw bytes)")
    vertex_count = {i: m.vertex_count for i, m in meshes.items()}
    triangles = {i: list(m.triangles) for i, m in meshes.items()}
    tmin, tmax = run_info.tension_color_min, run_info.tension_color_max
    float32_ok = PackedElementField.FLOAT32
    uint8_ok = PackedElementField.UINT8
    STRIDE = 20  # x, y, z, tension float32; red, green, blue, alpha uint8
    with open(args.log, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        # the schemas stored in the file against the published classes
        for topic, name in sorted(VIEWER_SCHEMAS.items()):
            ch = next((c for c in reader.get_summary().channels.values() if c.topic == topic),
                      None) if reader.get_summary() else None
            if ch is None:
                continue
            sc = reader.get_summary().schemas[ch.schema_id]
            pool = DescriptorPool()
            fds = FileDescriptorSet.FromString(sc.data)
            pending = {fd.name: fd for fd in fds.file}

            def add(fd):
                for dep in fd.dependency:
                    if dep in pending:
                        add(pending.pop(dep))
                pool.Add(fd)

            while pending:
                add(pending.popitem()[1])
            problems = []
            compare_descriptors(pool.FindMessageTypeByName(name), PUBLISHED[name].DESCRIPTOR,
                                name, problems, set())
            rep.tally("schema stored in the file agrees field by field with the published "
                      "Foxglove definition", not problems, f"{topic}: " + "; ".join(problems[:3]))
        n_raw = defaultdict(int)
        no_state = set()
        for schema, channel, msg in reader.iter_messages(topics=list(VIEWER_SCHEMAS)):
            topic = channel.topic
            cls = PUBLISHED[VIEWER_SCHEMAS[topic]]
            rep.tally("raw schema name of each viewer message is the published class's name",
                      schema is not None and schema.name == cls.DESCRIPTOR.full_name,
                      f"{topic}: {schema.name if schema else None}")
            m = cls()
            m.ParseFromString(msg.data)
            n_raw[topic] += 1
            rep.tally("parsed with the published class, no unknown fields",
                      not has_unknown_fields(m), f"{topic} step {msg.sequence}")
            rep.tally("re-serialized by Python protobuf to the same bytes the writer wrote",
                      m.SerializeToString(deterministic=True) == msg.data,
                      f"{topic} step {msg.sequence}")
            s = msg.sequence
            if topic == "/log":
                ts = m.timestamp.seconds * 10**9 + m.timestamp.nanos
                rep.tally("Log timestamp == log_time", ts == msg.log_time,
                          f"step {s}: {ts} vs {msg.log_time}")
                continue
            want_lt = step_log_time.get(s)
            rep.tally("viewer log_time == publish_time == log_time of the typed messages of "
                      "the step", msg.log_time == want_lt and msg.publish_time == want_lt,
                      f"{topic} step {s}: {msg.log_time}/{msg.publish_time} vs {want_lt}")
            if topic == "/scene":
                ents = {e.id: e for e in m.entities}
                rep.tally("SceneUpdate: entities vesicle/0, vesicle/1, r12; no deletions",
                          set(ents) == {"vesicle/0", "vesicle/1", "r12"}
                          and len(m.entities) == 3 and not m.deletions,
                          f"step {s}: {[e.id for e in m.entities]}, {len(m.deletions)} deletions")
                for e in m.entities:
                    ts = e.timestamp.seconds * 10**9 + e.timestamp.nanos
                    rep.tally("SceneEntity timestamp == log_time, frame_id 'world'",
                              ts == msg.log_time and e.frame_id == FRAME,
                              f"step {s} {e.id}: {ts}, {e.frame_id!r}")
                for i in range(N_VESICLES):
                    e = ents.get(f"vesicle/{i}")
                    if e is None:
                        continue
                    v = vertex_count.get(i)
                    ok = len(e.triangles) == 1
                    tl = e.triangles[0] if ok else None
                    rep.tally("vesicle/i: one triangle list; points == colors == mesh "
                              "vertex_count; indices == 3 x triangles (== mesh triangles)",
                              ok and len(tl.points) == v and len(tl.colors) == v
                              and len(tl.indices) == len(triangles[i])
                              and list(tl.indices) == triangles[i],
                              f"step {s} vesicle {i}: {len(e.triangles)} lists" + (
                                  f", {len(tl.points)} points, {len(tl.colors)} colors, "
                                  f"{len(tl.indices)} indices; mesh {v} vertices, "
                                  f"{len(triangles[i]) // 3} triangles" if ok else ""))
                    meta = {kv.key: kv.value for kv in e.metadata}
                    rep.tally("vesicle/i metadata: step, tension_min/max == RunInfo colour range",
                              meta.get("step") == str(s)
                              and same(float(meta.get("tension_min", "nan")), tmin)
                              and same(float(meta.get("tension_max", "nan")), tmax),
                              f"step {s} vesicle {i}: {meta}")
                    d = states.get((i, s))
                    if ok and d is not None:
                        pts = [c for p in tl.points for c in (p.x, p.y, p.z)]
                        rep.tally("triangle-list points == /vesicle/i/state positions (bitwise)",
                                  same_vec(pts, list(d.positions)), f"step {s} vesicle {i}")
                e = ents.get("r12")
                c1, c2 = states.get(("c", 0, s)), states.get(("c", 1, s))
                if e is not None and c1 is not None and c2 is not None:
                    ok = len(e.arrows) == 1
                    r = math.dist(c1, c2)
                    if ok:
                        a = e.arrows[0]
                        length = a.shaft_length + a.head_length
                        start = vec(a.pose.position)
                    rep.tally("r12 entity: one arrow from centroid 1, length |R12|",
                              ok and same_vec(start, c1) and close(length, r, 1e-12),
                              f"step {s}: " + (f"start {start} vs {c1}, length {length} vs {r}"
                                               if ok else f"{len(e.arrows)} arrows"))
            else:  # point cloud
                i = int(topic.split("/")[2])
                v = vertex_count.get(i)
                names = [(fl.name, fl.offset, fl.type) for fl in m.fields]
                ts = m.timestamp.seconds * 10**9 + m.timestamp.nanos
                rep.tally("PointCloud: stride 20, fields x,y,z,tension float32 at 0,4,8,12 and "
                          "red,green,blue,alpha uint8 at 16..19, data 20 x vertex_count, "
                          "timestamp == log_time, frame 'world'",
                          m.point_stride == STRIDE and names == [
                              ("x", 0, float32_ok), ("y", 4, float32_ok), ("z", 8, float32_ok),
                              ("tension", 12, float32_ok), ("red", 16, uint8_ok),
                              ("green", 17, uint8_ok), ("blue", 18, uint8_ok),
                              ("alpha", 19, uint8_ok)]
                          and len(m.data) == STRIDE * v and ts == msg.log_time
                          and m.frame_id == FRAME,
                          f"step {s} vesicle {i}: stride {m.point_stride}, fields {names}, "
                          f"{len(m.data)} bytes for {v} vertices, timestamp {ts}")
                d = states.get((i, s))
                if d is not None and len(m.data) == STRIDE * v:
                    floats = bytearray()
                    for k in range(v):
                        floats += m.data[STRIDE * k:STRIDE * k + 16]
                    cloud = array("f")
                    cloud.frombytes(bytes(floats))
                    if sys.byteorder != "little":
                        cloud.byteswap()
                    alpha = [m.data[STRIDE * k + 19] for k in range(v)]
                    rep.tally("PointCloud alpha == 255 on every point", all(a == 255 for a in alpha),
                              f"step {s} vesicle {i}")
                    xyz = array("f", [c for k in range(v) for c in cloud[4 * k:4 * k + 3]])
                    zeta = array("f", cloud[3::4])
                    want_xyz = array("f", d.positions)  # rounds each double to float32
                    want_zeta = array("f", d.tension)
                    worst = max(abs(a - b) for a, b in zip(xyz, want_xyz))
                    rep.tally("PointCloud x,y,z == float32(/vesicle/i/state positions) at the "
                              "same step", xyz == want_xyz,
                              f"step {s} vesicle {i}: largest difference {worst:.3g}")
                    rep.tally("PointCloud tension == float32(/vesicle/i/state tension)",
                              zeta == want_zeta, f"step {s} vesicle {i}")
                elif d is None:
                    no_state.add(s)  # record.every does not divide this viewer step
    rep.flush()
    if no_state:
        rep.info(f"{len(no_state)} viewer steps have no typed state to compare with "
                 f"(record.every = {every}): {sorted(no_state)[:8]}")
    bad = [f"{t}: {n_raw[t]} raw vs {counts.get(t, 0)} decoded" for t in VIEWER_SCHEMAS
           if n_raw[t] != counts.get(t, 0)]
    rep.check(not bad, "raw pass saw the same viewer messages as the decoded pass",
              "; ".join(bad))

    # ----------------------------------------------------------------- 5. metadata
    rep.section("5. metadata and attachment")
    rep.check(set(metadata) == {"run", "summary"}, "metadata records are \"run\" and "
              "\"summary\"", f"found {sorted(metadata)}")
    rep.check(metadata.get("summary", {}).get("status") == "complete",
              "metadata \"summary\" status == \"complete\"",
              f"status {metadata.get('summary', {}).get('status')!r}")
    a = attachments.get("scene.toml")
    if not rep.check(a is not None, "attachment \"scene.toml\" exists",
                     f"attachments: {sorted(attachments)}"):
        return
    rep.info(f"scene.toml: {len(a.data)} bytes, media type {a.media_type!r}")
    try:
        scene = tomllib.loads(a.data.decode("utf-8"))
        parsed = True
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        parsed = False
        rep.check(False, "scene.toml parses with tomllib", str(e))
    if parsed:
        rep.check(True, f"scene.toml parses with tomllib: sections {sorted(scene)}")
        rec = scene.get("record", {})
        rep.check((rec.get("every"), rec.get("viz_every"), rec.get("checkpoint_every"))
                  == (every, viz_every, checkpoint_every),
                  "scene.toml [record] every, viz_every, checkpoint_every == metadata run",
                  f"{rec}")
        rep.check(scene.get("time", {}).get("dt") == summary.get("dt"),
                  "scene.toml [time] dt == summary dt", f"{scene.get('time')}")
    rep.check(a.data.decode("utf-8", "replace") == run_info.scene_toml,
              "scene.toml attachment == RunInfo.scene_toml")
    rep.check(a.name in {x.get("name") for x in rust.get("attachments", [])},
              "Rust reader lists the attachment too", f"{rust.get('attachments')}")


if __name__ == "__main__":
    sys.exit(main())
