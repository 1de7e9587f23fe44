#!/bin/bash
# Times the nine paper presets back to back on this machine, each with
# `/usr/bin/time -v`, then compares each panel's records with the archived
# strict run (docs/results/NAME_strict). usage (from the repository root,
# after `cargo build --release --locked --example experiment -p plato`):
#   bash docs/experiments/profile/nine_panels.sh OUT_DIR
# Writes OUT_DIR/NAME/ (the runs), OUT_DIR/NAME.time and OUT_DIR/times.txt.
set -uo pipefail
out=${1:?usage: nine_panels.sh OUT_DIR}
bin=${BIN:-target/release/examples/experiment}
mkdir -p "$out"
for p in forest_laser forest_camera canyon_laser canyon_camera switching_camera \
         forest_laser_commands lambda_sensitivity full_state_vs_observation mpc_gps_forest; do
  echo "$p start $(date +%s)" >> "$out/times.txt"
  /usr/bin/time -v -o "$out/$p.time" "$bin" --preset "$p" --paper --out "$out/$p" --resume \
    > "$out/$p.log" 2>&1
  rc=$?
  echo "$p end $(date +%s) rc=$rc" >> "$out/times.txt"
  python3 docs/experiments/identity/compare.py "$out/$p/records.jsonl" \
    "docs/results/${p}_strict/records.jsonl.gz" >> "$out/times.txt"
done
