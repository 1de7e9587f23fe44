#!/usr/bin/env python3
"""Censoring at candidate caps, from a tuning run's records (issue 17).

For each arm, the share of its final-iteration evaluation flights (all
seeds) that would reach a cap of C seconds, and the restricted mean time to
failure at that cap, for the caps given (default 60 120 180 300 450 600).
Flights of the tuning run were capped at its own cap, so only caps up to it
are meaningful.

usage: caps.py RUN_DIR [CAP ...]   (RUN_DIR/records.jsonl or .jsonl.gz)
"""
import gzip, json, os, sys
from collections import defaultdict

def records(run):
    path = os.path.join(run, "records.jsonl")
    opener = open
    if not os.path.exists(path):
        path += ".gz"
        opener = gzip.open
    with opener(path, "rt") as f:
        for line in f:
            line = line.strip()
            if line:
                yield json.loads(line)

def main():
    run = sys.argv[1]
    caps = [float(c) for c in sys.argv[2:]] or [60, 120, 180, 300, 450, 600]
    recs = list(records(run))
    last = max(r["iteration"] for r in recs)
    flights = defaultdict(list)
    for r in recs:
        if r["iteration"] == last:
            flights[r["method"]].extend(r["eval_flight_times_s"])
    print(f"{run}: final iteration {last}; per arm: share of flights at the cap / restricted MTTF (s)")
    print("arm".ljust(34) + "".join(f"{int(c):>16}" for c in caps))
    for arm, ts in flights.items():
        cells = []
        for c in caps:
            share = sum(t >= c - 1e-9 for t in ts) / len(ts)
            rmst = sum(min(t, c) for t in ts) / len(ts)
            cells.append(f"{100 * share:5.0f}% {rmst:6.1f}  ")
        print(arm.ljust(34) + "".join(f"{x:>16}" for x in cells))

if __name__ == "__main__":
    main()
