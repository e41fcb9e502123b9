#!/usr/bin/env python3
"""Compares two vesipair run logs message by message, to prove a refactor bit for bit.

Every message of every topic must have the same bytes, except /solver and /run, which
are compared field by field without the wall-clock fields (*_seconds) and the code
version; the metadata records likewise, and the run summaries (JSON) if given.
Exit status 0 when identical.

usage: compare_logs.py A.mcap B.mcap [A.json B.json]
(readers: tools/requirements.txt)"""
import sys, json
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

WALL = {"wall_seconds", "step_ms_mean", "code_version"}

def load(path):
    out = {}
    meta = []
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, proto in r.iter_decoded_messages(log_time_order=False):
            if channel.topic not in ("/solver", "/run"):
                out.setdefault(channel.topic, []).append((message.sequence, message.log_time, {"raw": message.data, "message": getattr(proto, "message", None)}))
                continue
            if hasattr(proto, "DESCRIPTOR"):
                d = {}
                for fd, v in proto.ListFields():
                    if fd.name in WALL or fd.name.endswith("_seconds"):
                        continue
                    d[fd.name] = v.SerializeToString() if hasattr(v, "SerializeToString") else (
                        [x.SerializeToString() if hasattr(x, "SerializeToString") else x for x in v]
                        if hasattr(v, "__iter__") and not isinstance(v, (str, bytes)) else v)
                out.setdefault(channel.topic, []).append((message.sequence, message.log_time, d))
        f.seek(0)
        r = make_reader(f)
        for m in r.iter_metadata():
            meta.append((m.name, {k: v for k, v in m.metadata.items() if k not in WALL and k not in ("code_version",)}))
    return out, meta

a, ma = load(sys.argv[1]); b, mb = load(sys.argv[2])
bad = 0
for t in sorted(set(a) | set(b)):
    xa, xb = a.get(t, []), b.get(t, [])
    if len(xa) != len(xb):
        print(f"{t}: {len(xa)} vs {len(xb)} messages"); bad += 1; continue
    diffs = [i for i, (p, q) in enumerate(zip(xa, xb)) if p != q]
    if diffs:
        i = diffs[0]
        keys = [k for k in set(xa[i][2]) | set(xb[i][2]) if xa[i][2].get(k) != xb[i][2].get(k)]
        print(f"{t}: {len(diffs)} of {len(xa)} messages differ, first at seq {xa[i][0]}: fields {keys}")
        if t == "/log":
            print("   A:", xa[i][2].get("message")); print("   B:", xb[i][2].get("message"))
        bad += 1
    else:
        print(f"{t}: {len(xa)} messages identical")
def strip_meta(m):
    return [(n, {k: v for k, v in d.items() if k not in WALL and not k.endswith("seconds") and k != "step_ms_mean"}) for n, d in m]
if strip_meta(ma) != strip_meta(mb):
    print("metadata differ:")
    for (n1, d1), (n2, d2) in zip(strip_meta(ma), strip_meta(mb)):
        for k in sorted(set(d1) | set(d2)):
            if d1.get(k) != d2.get(k): print(f"  {n1}.{k}: {d1.get(k)!r} vs {d2.get(k)!r}")
    bad += 1
else:
    print(f"metadata records identical ({len(ma)})")
if len(sys.argv) > 4:
    ja, jb = json.load(open(sys.argv[3])), json.load(open(sys.argv[4]))
    da = {k: v for k, v in ja.items() if k not in WALL}; db = {k: v for k, v in jb.items() if k not in WALL}
    if da != db:
        print("summary differs:", {k: (da.get(k), db.get(k)) for k in set(da) | set(db) if da.get(k) != db.get(k)}); bad += 1
    else:
        print(f"summary identical ({len(da)} fields, wall times excluded)")
print("RESULT:", "identical" if bad == 0 else f"{bad} differences")
sys.exit(1 if bad else 0)
