#!/bin/bash
# Copies finished tuning runs (results/strict_*) into
# docs/experiments/strict/records/<name>/ : records.jsonl.gz (gzip -9n, so
# the archive is reproducible) and resolved.json, the configuration the run
# resolved to. table.py and caps.py read these folders directly.
# usage (from the repository root): bash docs/experiments/strict/archive.sh [RUN_DIR ...]
set -euo pipefail
out=docs/experiments/strict/records
runs=("$@")
[ ${#runs[@]} -eq 0 ] && runs=(results/strict_*)
for run in "${runs[@]}"; do
  name=$(basename "$run")
  [ -f "$run/summary.md" ] || { echo "skip $name (unfinished: no summary.md)"; continue; }
  mkdir -p "$out/$name"
  gzip -9nc "$run/records.jsonl" > "$out/$name/records.jsonl.gz"
  cp "$run/resolved.json" "$out/$name/resolved.json"
  echo "archived $name ($(wc -l < "$run/records.jsonl") records)"
done
