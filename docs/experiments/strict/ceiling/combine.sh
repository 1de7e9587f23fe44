#!/usr/bin/env bash
# Joins an archived reporting run (docs/results/NAME_strict) and a run of
# extra arms on the same seeds (docs/experiments/strict/reporting_ceiling_NAME.toml)
# into one run folder, so that `experiment --claims` and `--report` see all
# arms: experiment.toml is the archived one with the extra run's [[methods]]
# sections appended, records.jsonl both runs' records.
# usage: combine.sh ARCHIVED_DIR EXTRA_RUN_DIR OUT_DIR
set -euo pipefail
archived=$1; extra=$2; out=$3
mkdir -p "$out"
{
  cat "$archived/experiment.toml"
  echo
  echo "# ---- appended from $extra/experiment.toml (combine.sh)"
  sed -n '/^\[\[methods\]\]/,$p' "$extra/experiment.toml"
} > "$out/experiment.toml"
{
  if [ -f "$archived/records.jsonl.gz" ]; then zcat "$archived/records.jsonl.gz"; else cat "$archived/records.jsonl"; fi
  if [ -f "$extra/records.jsonl.gz" ]; then zcat "$extra/records.jsonl.gz"; else cat "$extra/records.jsonl"; fi
} > "$out/records.jsonl"
echo "$out: $(wc -l < "$out/records.jsonl") records"
