#!/bin/sh
# The relaxed inclination ψ and tank-treading period against ν (docs/near-sphere.md):
# levels 3 and 4 for ν from 0.95 to 0.999, level 2 as well at ν = 0.95 and 0.99, each
# with the mesh's reduced volume "flat" (where the level reaches it) and "relative".
#
#   sh examples/near_sphere.sh [FILE]   (about 15 min on 2 cores; default docs/results/near_sphere.csv)
#
# Needs `vesipair` on PATH (cargo install --path .) or in target/release.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
PATH="$root/target/release:$PATH"
out=${1:-$root/docs/results/near_sphere.csv}
cache=$(mktemp -d)
trap 'rm -rf "$cache"' EXIT
echo "level,nu,mesh_reduced_volume,psi_rad,period,wall_seconds" > "$out"
relax() { # level nu definition
  start=$(date +%s.%N)
  # a flat mesh cannot reach a ν above its icosphere's: that scene is refused, and skipped
  line=$(vesipair relax -q --force --cache-dir "$cache" --set vesicle.mesh_level="$1" \
    --set vesicle.reduced_volume="$2" --set solver.mesh_reduced_volume="\"$3\"" 2>/dev/null) || return 0
  end=$(date +%s.%N)
  fields=$(echo "$line" | sed -n 's/.*ψ = \([0-9.]*\) rad.*period \([0-9.]*\) η.*/\1,\2/p')
  echo "$1,$2,$3,$fields,$(awk "BEGIN { printf \"%.1f\", $end - $start }")" >> "$out"
}
for nu in 0.95 0.99; do
  for def in flat relative; do relax 2 "$nu" "$def"; done
done
for level in 3 4; do
  for nu in 0.95 0.97 0.98 0.99 0.995 0.998 0.999; do
    for def in flat relative; do relax "$level" "$nu" "$def"; done
  done
done
cat "$out"
