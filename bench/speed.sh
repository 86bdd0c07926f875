#!/bin/sh
# gazenav's detectors, pymovements' I-VT and REMoDNaV on the same samples, one session
# (docs/gaze.md, "Speed"). Usage: bench/speed.sh ANDERSSON_DIR [PYTHON]
set -e
dir=${1:?usage: bench/speed.sh ANDERSSON_DIR [PYTHON]}
py=${2:-python3}
cargo build --release -q -p gazenav-gaze --example speed
bin=${CARGO_TARGET_DIR:-target}/release/examples/speed
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$bin" "$dir"
"$py" "$(dirname "$0")/speed_compare.py" "$dir"
"$bin" "$dir"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
