#!/usr/bin/env bash
# The pair runs behind the paper's simulated figures (Gires et al. 2014, figs. 6, 7, 9
# and the polydispersity study), at the default scene (level 3, SBDF2 under the step
# control), each `vesipair run` writing DIR/<case>.json (its summary) and a thinned log
# DIR/<case>.mcap. Resumes: a case whose summary says complete is skipped.
#
#   bash examples/paper_figures.sh DIR [JOBS]       JOBS runs at a time, 1 thread each [2]
#
# then `cargo run --release --example paper_figures -- DIR` writes the tables and charts.
# Offsets in a; R0 = 1.0887 a is the relaxed ν = 0.95 vesicle's xy cross-section radius
# at level 3 (0.92 R0 = a, as in the paper), so y0 = v·R0 for the listed v = y0/R0.
set -euo pipefail
dir="${1:?usage: bash examples/paper_figures.sh DIR [JOBS]}"
jobs="${2:-2}"
bin="${VESIPAIR:-target/release/vesipair}"
[ -x "$bin" ] || { echo "no $bin: run cargo build --release first (or set VESIPAIR)" >&2; exit 1; }
mkdir -p "$dir"
r0=1.0887
curve="0.25 0.5 1 1.5 2 2.5 3"
poly="0.25 0.5 1 2"
thin=(--set record.every=200 --set record.viz_every=200)

# y0 = v·R0 (R0 = $2, default $r0)
times_r0() { awk -v v="$1" -v r="${2:-$r0}" 'BEGIN { printf "%.6g", v * r }'; }

cases() {
    # fig. 6: z0 = 0, Ca = 10, 50, 100, |x| = 10 a
    for ca in 10 50 100; do
        for v in $curve; do echo "curve-ca$ca-v$v flow.capillary=$ca pair.y0=$(times_r0 "$v")"; done
    done
    # fig. 7: Ca = 50, z0 = 0.46, 0.92, 1.84 R0 (0.5, 1, 2 a)
    for z in 0.5 1 2; do
        for v in $curve; do echo "offset-z$z-v$v pair.z0=$z pair.y0=$(times_r0 "$v")"; done
    done
    # fig. 9: Ca = 50, y0 = 0.92 R0 = a, |x| = 20 a, z0 from 0 to 3 a
    for z in 0 0.25 0.5 0.75 1 1.5 2 3; do
        echo "vorticity-z$z pair.y0=1 pair.z0=$z pair.x0=-20 pair.x_end=20"
    done
    # polydispersity: Ca = 10; R2/R1 = 0.9, 1.1 (ν = 0.95), then ν1 = ν2 = 0.8, 0.99 with
    # y0 in their own R0 (1.3840 and 1.0183 a); ν = 0.8 relaxes from 0.4 rad, as its
    # error from the default 45° says
    for v in $poly; do
        y="pair.y0=$(times_r0 "$v")"
        echo "poly-r0.9-v$v flow.capillary=10 vesicle2.radius=0.9 $y"
        echo "poly-r1.1-v$v flow.capillary=10 vesicle2.radius=1.1 $y"
        echo "poly-nu0.8-v$v flow.capillary=10 vesicle.reduced_volume=0.8 relax.initial_inclination=0.4 pair.y0=$(times_r0 "$v" 1.3840)"
        echo "poly-nu0.99-v$v flow.capillary=10 vesicle.reduced_volume=0.99 pair.y0=$(times_r0 "$v" 1.0183)"
    done
}

run_case() {
    local name="$1"
    shift
    local json="$dir/$name.json"
    if [ -f "$json" ] && grep -q '"status": "complete"' "$json"; then
        return 0
    fi
    local sets=()
    for kv in "$"; do sets+=(--set "$kv"); done
    if "$bin" run -q --threads 1 --out "$dir/$name.mcap" --overwrite --json "$json" \
        "${thin[]}" "${sets[]}" >"$dir/$name.out" 2>"$dir/$name.err"; then
        echo "$name: done"
    else
        echo "$name: FAILED ($(tail -n 1 "$dir/$name.err"))"
    fi
}

# the relaxations first, one at a time with both cores (they are cached for the runs)
cases | awk '{ $1 = ""; print }' | while read -r sets; do
    args=()
    for kv in $sets; do
        case "$kv" in flow.* | vesicle* | relax.*) args+=(--set "$kv") ;; esac
    done
    echo "${args[*]}"
done | sort -u | while read -r line; do
    for v in 1 2; do
        # shellcheck disable=SC2086
        "$bin" relax -q $line --vesicle "$v" >/dev/null 2>"$dir/relax.err" ||
            echo "relaxing vesicle $v with $line failed: $(tail -n 1 "$dir/relax.err")"
    done
done
mapfile -t all < <(cases)
echo "relaxations cached; ${#all[]} runs, $jobs at a time"
for line in "${all[]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 1; done
    # shellcheck disable=SC2086
    run_case $line &
done
wait
