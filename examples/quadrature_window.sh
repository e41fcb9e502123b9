#!/bin/sh
# The quadrature window against the sharp cut (docs/near-contact.md, "The quadrature
# window"): the typical pair (Ca = 50, ν = 0.95, x from −10 to 10 a) at y0 = 1.5 a (no
# contact acts) and 0.5 a, levels 3 and 4, with `solver.quadrature_window` 0 (the sharp
# cut, the default) and 3 mean edges; with TOP = 5 also level 5 at y0 = 1.5 a with the
# window. Then the table, written to DIR/quadrature_window.csv.
#
#   sh examples/quadrature_window.sh [DIR] [TOP]
#
# About 20 min on 2 cores for levels 3 and 4, plus about 1 h for level 5 (TOP = 5). A run
# whose summary DIR/NAME.json exists is not run again, so the script resumes where it
# stopped. Logs are deleted after each run (only the summaries are read). Needs
# `vesipair` on PATH (cargo install --path .) or in target/release.
set -eu
dir=${1:-quadrature-window}
top=${2:-4}
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$dir"
cd "$dir"
. "$root/examples/run_once.sh"
for y0 in 1.5 0.5; do
    for level in 3 4; do
        for window in 0 3; do
            run "y${y0}_l${level}_w${window}" --set pair.y0=$y0 \
                --set vesicle.mesh_level=$level --set solver.quadrature_window=$window
            rm -f "y${y0}_l${level}_w${window}.mcap"
        done
    done
done
if [ "$top" -ge 5 ]; then
    run "y1.5_l5_w3" --set pair.y0=1.5 --set vesicle.mesh_level=5 \
        --set solver.quadrature_window=3 --set solver.implicit_max_iterations=300
    rm -f y1.5_l5_w3.mcap
fi
python3 - <<'PY'
import csv, glob, json, re
rows = []
for path in sorted(glob.glob("y*_l*_w*.json")):
    match = re.fullmatch(r"y([0-9.]+)_l(\d)_w(\d)\.json", path)
    if match is None:
        continue
    y0, level, window = match.groups()
    s = json.load(open(path))
    if s.get("status") != "complete":
        continue
    rows.append(dict(y0=float(y0), level=int(level), window=int(window),
                     delta_y=s["delta_y"], min_gap=s["min_gap"],
                     contact_steps=s["contact_steps"], steps=s["steps"],
                     wall_seconds=round(s["wall_seconds"], 1),
                     step_ms=round(s["step_ms_mean"], 1)))
rows.sort(key=lambda r: (-r["y0"], r["window"], r["level"]))
with open("quadrature_window.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
print("| y0 (a) | window (edges) | level | Δy (a) | vs the level below | smallest gap (a) | contact steps | steps | wall (s) |")
print("|---|---|---|---|---|---|---|---|---|")
last = {}
for r in rows:
    key = (r["y0"], r["window"])
    prev = last.get(key)
    change = "" if prev is None else "%+.2f %%" % (100 * (r["delta_y"] / prev - 1))
    last[key] = r["delta_y"]
    print("| %g | %d | %d | %.5f | %s | %.4f | %d | %d | %.0f |" % (
        r["y0"], r["window"], r["level"], r["delta_y"], change, r["min_gap"],
        r["contact_steps"], r["steps"], r["wall_seconds"]))
PY
