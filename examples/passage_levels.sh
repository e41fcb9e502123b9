#!/bin/sh
# The close passage against the mesh level and the contact range (docs/near-contact.md,
# "Δy against h and δ"): the typical pair (Ca = 50, ν = 0.95, x from −10 to 10 a) at
# y0 = 0.5 and 0.25 a, levels 3 and 4, with the contact range one mean edge (the default)
# and fixed at δ = 0.1 and 0.2 a; at y0 = 0.5 a also the step control's tolerance
# quartered (the step halved) and level 5; then the table and the charts.
#
#   sh examples/passage_levels.sh [DIR] [TOP]
#
# TOP (default 5) is the finest level run; 4 leaves level 5 out.
# About 40 min on 2 cores for levels 3 and 4, plus about 35 min for level 5 (8.5 GB); a run whose
# summary DIR/NAME.json exists is not run again, so the script resumes where it stopped.
# Logs go to DIR (default passage-levels), thinned: states every 10 steps, viewer topics
# every 100. Needs `vesipair` on PATH (cargo install --path .) or in target/release.
set -eu
dir=${1:-passage-levels}
top=${2:-5}
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$dir"
cd "$dir"
. "$root/examples/run_once.sh"
for y0 in 0.5 0.25; do
    for level in 3 4; do
        base="--set pair.y0=$y0 --set vesicle.mesh_level=$level"
        run "y${y0}_l${level}" $base
        for delta in 0.1 0.2; do
            run "y${y0}_l${level}_d${delta}" $base --set solver.contact_distance=$delta
        done
    done
done
for level in 3 4; do
    run "y0.5_l${level}_tol2.5e-5" --set vesicle.mesh_level=$level --set time.tolerance=2.5e-5
done
# level 5 as measured (docs/near-contact.md): its semi-implicit solve took at most 18
# iterations a step, the cap of 300 a precaution
[ "$top" -lt 5 ] || run "y0.5_l5" --set vesicle.mesh_level=5 --set solver.implicit_max_iterations=300
cd "$root"
cargo run --release --example passage_levels -- "$dir"
