#!/bin/bash
# Copies a finished paper-scale run into docs/results/<name>/: the
# configuration, summary, claims (every claims*.md), figures, resolved.json
# and the records compressed (gzip -9n). usage: archive.sh RUN_DIR NAME
set -euo pipefail
run=$1; out=docs/results/$2
[ -f "$run/summary.md" ] || { echo "$run: unfinished (no summary.md)" >&2; exit 1; }
mkdir -p "$out"
cp "$run"/experiment.toml "$run"/resolved.json "$run"/summary.md "$run"/claims*.md "$run"/*.svg "$out"/
gzip -9nc "$run/records.jsonl" > "$out/records.jsonl.gz"
echo "archived $run -> $out ($(wc -l < "$run/records.jsonl") records)"
