#!/bin/bash
# The identity check of the issue-10 restructuring: quick presets (2 seeds)
# and two tiny configs that reach every teacher/label path, run from the
# checkout REPO into OUTROOT. Run it on the old and the new commit, then
#   python3 docs/experiments/identity/compare.py OLD/NAME/records.jsonl NEW/NAME/records.jsonl
# usage: run_all.sh REPO OUTROOT
set -e
here=$(cd "$(dirname "$0")" && pwd)
cd $1
for p in forest_laser mpc_gps_forest switching_camera forest_laser_commands full_state_vs_observation; do
  flock /tmp/plato-cargo.lock cargo run -q --example experiment -- --preset $p --seeds 2 --out $2/$p > $2/$p.log 2>&1
done
for c in variants firstknot; do
  flock /tmp/plato-cargo.lock cargo run -q --example experiment -- --config $here/$c.toml --out $2/$c > $2/$c.log 2>&1
done
echo done > $2/DONE
