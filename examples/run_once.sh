# Sourced by the study scripts (examples/passage_levels.sh, examples/quadrature_window.sh)
# after they cd into their output directory: puts target/release on PATH and defines
# `run NAME ARGS...`, which runs `vesipair run ARGS` with thinned recording (states every
# 10 steps, viewer topics every 100) into NAME.mcap and NAME.json unless NAME.json
# exists, so that a study resumes where it stopped; a failed run is reported and the
# study goes on.
PATH="$root/target/release:$PATH"
run() {
    name=$1
    shift
    if [ ! -f "$name.json" ]; then
        echo "$name: vesipair run $*"
        vesipair run -q --overwrite --set record.every=10 --set record.viz_every=100 \
            --out "$name.mcap" --json "$name.json" "$@" || echo "$name: failed (see $name.json)"
    fi
}
