#!/usr/bin/env python3
"""A synthetic sharded sweep, to measure --merge and the summary at scale.

    python3 docs/cluster/synthetic_sweep.py BIN OUT [--seeds 100] [--iterations 100] [--shards 50]

writes into the new folder OUT what the shards of a finished sweep leave
there: the paper's forest_laser experiment (10 methods) with --seeds seeds
and --iterations iterations (default 10 x 100 = 1000 jobs x 100 iterations =
100,000 records), split over --shards shards (records.shard-K-of-N.jsonl and
.csv, config_hash.shard-K-of-N.txt, config_hash.txt, experiment.toml,
resolved.json), and the first job's policy (for the merge's flight picture).

Nothing is trained for the records: the record of (method, seed s, iteration
i) is the reporting run's record of (method, seed s mod 10, iteration i mod
10) from docs/results/forest_laser/records.jsonl.gz, with its seed and
iteration replaced, so every field has a realistic size. BIN (the
experiment binary) is run twice: on a shard that owns no job (--shard
J/J+1 for J jobs), which writes the folder's metadata and configuration hash
without training, and on a 1-iteration experiment whose policy is copied in.
Then measure, e.g.:

    /usr/bin/time -v BIN --config OUT/experiment.toml --out OUT --merge
    /usr/bin/time -v BIN --report OUT
"""
import argparse
import glob
import gzip
import json
import os
import re
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
RESULTS = os.path.join(REPO, "docs", "results", "forest_laser")


def experiment_toml(seeds, iterations):
    text = open(os.path.join(RESULTS, "experiment.toml")).read()
    text = re.sub(r'(?m)^name = .*$', 'name = "synthetic_sweep"', text)
    text = re.sub(r'(?m)^output = .*\n', "", text)
    text = re.sub(r"(?m)^iterations = .*$", f"iterations = {iterations}", text)
    text = re.sub(r"(?m)^count = .*$", f"count = {seeds}", text)
    return text


def csv_field(v):
    if isinstance(v, list):
        return ";".join(repr(float(x)) if isinstance(x, float) else str(x) for x in v)
    s = str(v)
    if any(c in s for c in ',"\n\r'):
        s = '"' + s.replace('"', '""') + '"'
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("bin")
    ap.add_argument("out")
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--shards", type=int, default=50)
    a = ap.parse_args()
    out = os.path.abspath(a.out)
    if os.path.exists(out):
        sys.exit(f"{out} exists: give a new folder")
    os.makedirs(out)
    config = os.path.join(out, "input.toml")
    with open(config, "w") as f:
        f.write(experiment_toml(a.seeds, a.iterations))

    # Metadata and hash: a shard that owns no job trains nothing.
    template = {}
    with gzip.open(os.path.join(RESULTS, "records.jsonl.gz"), "rt") as f:
        for line in f:
            r = json.loads(line)
            template[(r["method"], r["seed"], r["iteration"])] = r
    methods = list(dict.fromkeys(k[0] for k in template))
    jobs = len(methods) * a.seeds
    empty = f"{jobs}/{jobs + 1}"
    subprocess.run([a.bin, "--config", config, "--out", out, "--shard", empty],
                   check=True, stdout=subprocess.DEVNULL)
    tag = f"shard-{jobs}-of-{jobs + 1}"
    for p in glob.glob(os.path.join(out, f"*{tag}*")):
        os.remove(p)
    os.remove(config)
    digest = open(os.path.join(out, "config_hash.txt")).read()

    # The first job's policy, from a 1-iteration run of its method.
    tmp = out + ".policy-run"
    one = re.sub(r"(?m)^iterations = .*$", "iterations = 1",
                 experiment_toml(1, 1))
    one = one.split("[[methods]]")[0] + "[[methods]]" + one.split("[[methods]]")[1]
    one = re.sub(r"(?m)^flight_time_s = .*$", "flight_time_s = 5.0", one)
    os.makedirs(tmp)
    with open(os.path.join(tmp, "one.toml"), "w") as f:
        f.write(one)
    subprocess.run([a.bin, "--config", os.path.join(tmp, "one.toml"), "--out", tmp],
                   check=True, stdout=subprocess.DEVNULL)
    shutil.copytree(os.path.join(tmp, "policies"), os.path.join(out, "policies"))
    shutil.rmtree(tmp)

    # The shards' records, round-robin over the jobs in canonical order.
    header = list(next(iter(template.values())).keys())
    csv_cols = [k for k in header if k != "diagnostics"]
    files = []
    for k in range(a.shards):
        stem = os.path.join(out, f"records.shard-{k}-of-{a.shards}")
        files.append((open(stem + ".jsonl", "w"), open(stem + ".csv", "w")))
        files[-1][1].write(",".join(csv_cols) + "\n")
        with open(os.path.join(out, f"config_hash.shard-{k}-of-{a.shards}.txt"), "w") as f:
            f.write(digest)
    count = 0
    for j in range(jobs):
        m, s = methods[j // a.seeds], j % a.seeds
        jf, cf = files[j % a.shards]
        for i in range(a.iterations):
            r = dict(template[(m, s % 10, i % 10)])
            r["seed"], r["iteration"] = s, i
            jf.write(json.dumps(r, separators=(",", ":")) + "\n")
            cf.write(",".join(csv_field(r[c]) for c in csv_cols) + "\n")
            count += 1
    for jf, cf in files:
        jf.close()
        cf.close()
    size = sum(os.path.getsize(p) for p in glob.glob(os.path.join(out, "records.shard-*.jsonl")))
    print(f"{out}: {count} records of {jobs} jobs x {a.iterations} iterations in "
          f"{a.shards} shards ({size / 1e6:.1f} MB of JSON lines), hash {digest.strip()}")


if __name__ == "__main__":
    main()
