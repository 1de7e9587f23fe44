#!/usr/bin/env python3
"""Wall time of a sharded sweep against the number of Slurm array tasks,
from the measured per-job times of a finished run.

    python3 docs/cluster/time_vs_tasks.py [RECORDS] [--cpus 1,4] [--merge-s 1.0]

RECORDS (default docs/results/forest_laser/records.jsonl.gz, the paper's
forest_laser panel) is a records.jsonl, gzipped or not. A job's time is the
sum of its records' wall_time_s (its iterations run one after another).
Jobs are independent, so with N tasks (shard K/N runs the jobs numbered
K mod N in canonical order, as `--shard` does) and C CPUs per task (the
task's jobs run in parallel, RAYON_NUM_THREADS = C; modelled as each job
starting on the first CPU to come free, in job order):

    time(N) = max over tasks of the task's time + the merge (--merge-s)

The per-job times are the reporting run's: on other machines all of them
scale together, and so does time(N).
"""
import argparse
import gzip
import heapq
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(os.path.dirname(HERE), "results", "forest_laser", "records.jsonl.gz")


def job_times(path):
    opener = gzip.open if path.endswith(".gz") else open
    times = {}
    with opener(path, "rt") as f:
        for line in f:
            r = json.loads(line)
            key = (r["method"], r["seed"])
            times[key] = times.get(key, 0.0) + r["wall_time_s"]
    return list(times.values())  # canonical order: the file's


def task_time(jobs, cpus):
    free = [0.0] * cpus
    for t in jobs:
        start = heapq.heappop(free)
        heapq.heappush(free, start + t)
    return max(free)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("records", nargs="?", default=DEFAULT)
    ap.add_argument("--cpus", default="1,4", help="CPUs per task, comma-separated")
    ap.add_argument("--merge-s", type=float, default=1.0, help="time of the merge job (s)")
    ap.add_argument("--tasks", default="1,2,4,5,10,20,25,50,100")
    a = ap.parse_args()
    times = job_times(a.records)
    total = sum(times)
    print(f"{len(times)} jobs; per job: mean {total / len(times):.1f} s, "
          f"min {min(times):.1f} s, max {max(times):.1f} s; sum {total:.0f} s")
    cpus = [int(c) for c in a.cpus.split(",")]
    print("| tasks N | " + " | ".join(f"time(N), {c} CPU{'s' if c > 1 else ''}/task (s) | speed-up"
                                      for c in cpus) + " |")
    print("| ---: | " + " | ".join("---: | ---:" for _ in cpus) + " |")
    for n in [int(x) for x in a.tasks.split(",")]:
        cells = []
        for c in cpus:
            one = task_time(times, c) + a.merge_s
            t = max(task_time(times[k::n], c) for k in range(n)) + a.merge_s
            cells.append(f"{t:.1f} | {one / t:.1f}x")
        print(f"| {n} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
