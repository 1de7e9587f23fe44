#!/usr/bin/env python3
"""The expert grid of issue 17 (obstacle weight x horizon), from committed records.

Each strict_expert_<world>_w<W>_h<H> run has supervised learning execute the
expert MPC (training noise, sampled actions) for 3 iterations of 120 s on
tuning seeds 1000-1009. Prints, per world, crashes and envelope exits per
2 minutes of flight over all iterations and seeds (mean and 95 % Student-t
half-width over seeds).

usage: expert.py [RECORDS_ROOT]   (default docs/experiments/strict/records)
"""
import gzip, json, math, os, re, sys
from collections import defaultdict

root = sys.argv[1] if len(sys.argv) > 1 else "docs/experiments/strict/records"
T = {9: 2.262}
rows = defaultdict(dict)
for name in sorted(os.listdir(root)):
    m = re.match(r"strict_expert_(\w+)_w(\w+)_h(\d+)$", name)
    if not m:
        continue
    world, w, h = m.group(1), m.group(2), int(m.group(3))
    per_seed = defaultdict(lambda: [0, 0, 0])
    with gzip.open(os.path.join(root, name, "records.jsonl.gz"), "rt") as f:
        for line in f:
            r = json.loads(line)
            s = per_seed[r["seed"]]
            s[0] += r["training_crashes"]
            s[1] += r.get("training_envelope_exits", 0)
            s[2] += r["training_steps"]
    rates = []
    crashes = exits = 0
    for c, e, steps in per_seed.values():
        minutes = steps * 0.03 / 60.0
        rates.append((c + e) / minutes * 2.0)
        crashes += c
        exits += e
    n = len(rates)
    mean = sum(rates) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in rates) / (n - 1)) if n > 1 else float("nan")
    half = T.get(n - 1, 2.0) * sd / math.sqrt(n)
    rows[world][(float(w.replace("e", "e")), h)] = (mean, half, crashes, exits, n)
for world, cells in rows.items():
    print(f"{world}: failures (crashes + exits) per 2 min, {next(iter(cells.values()))[4]} seeds x 3 iterations")
    hs = sorted({h for _, h in cells})
    print("weight   " + "".join(f"{'h=' + str(h):>26}" for h in hs))
    for w in sorted({w for w, _ in cells}):
        line = f"{w:<9.0e}"
        for h in hs:
            mean, half, c, e, _ = cells[(w, h)]
            line += f"{mean:>9.2f} ± {half:4.2f} ({c:>3}+{e:<3})"
        print(line)
