#!/usr/bin/env python3
"""Tuning tables of issue 17, recomputed from committed records.

For every arm of every run folder given (records.jsonl or records.jsonl.gz),
on the seeds they share: the final-iteration MTTF restricted to a cap C
(each flight's time min(t, C); C at most the runs' own cap), its 95 %
Student-t interval over seeds, the share of final flights at C, the area
under the MTTF curve (mean restricted MTTF over all iterations), training
failures (crashes + envelope exits) per 2 minutes over iterations >= 1, and
paired differences (arm - reference: final MTTF, AUC and failures per 2
minutes) with 95 % intervals.

usage: table.py --cap C [--ref LABEL@DIR] DIR [DIR ...]
"""
import argparse, gzip, json, math, os
from collections import defaultdict

T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365,
        8: 2.306, 9: 2.262, 10: 2.228, 11: 2.201, 12: 2.179, 14: 2.145, 19: 2.093}

def t975(df):
    if df in T975:
        return T975[df]
    keys = sorted(T975)
    for k in keys:
        if k >= df:
            return T975[k]
    return 1.96

def interval(xs):
    n = len(xs)
    m = sum(xs) / n
    if n < 2:
        return m, float("nan")
    s = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    return m, t975(n - 1) * s / math.sqrt(n)

def load(d):
    path = os.path.join(d, "records.jsonl")
    op = open
    if not os.path.exists(path):
        path += ".gz"
        op = gzip.open
    runs = defaultdict(dict)
    with op(path, "rt") as f:
        for line in f:
            if line.strip():
                r = json.loads(line)
                runs[r["method"]].setdefault(r["seed"], {})[r["iteration"]] = r
    return runs

def per_seed(its, cap):
    last = max(its)
    rmst = lambda r: sum(min(t, cap) for t in r["eval_flight_times_s"]) / len(r["eval_flight_times_s"])
    final = rmst(its[last])
    capped = sum(t >= cap - 1e-9 for t in its[last]["eval_flight_times_s"])
    auc = sum(rmst(its[i]) for i in sorted(its)) / len(its)
    later = [its[i] for i in sorted(its) if i >= 1]
    steps = sum(r["training_steps"] for r in later)
    crashes = sum(r["training_crashes"] for r in later)
    exits = sum(r.get("training_envelope_exits", 0) for r in later)
    scale = 120.0 / (steps * 0.03) if steps else float("nan")
    return dict(final=final, capped=capped, flights=len(its[last]["eval_flight_times_s"]),
                auc=auc, fail=(crashes + exits) * scale, crash=crashes * scale, exit=exits * scale)

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cap", type=float, required=True)
    ap.add_argument("--ref")
    ap.add_argument("dirs", nargs="+")
    a = ap.parse_args()
    arms = {}
    for d in a.dirs:
        for label, seeds in load(d).items():
            arms[f"{label}@{os.path.basename(d.rstrip('/'))}"] = {s: per_seed(its, a.cap) for s, its in seeds.items()}
    common = set.intersection(*(set(v) for v in arms.values()))
    ref = arms.get(a.ref) if a.ref else None
    print(f"cap {a.cap:g} s, {len(common)} common seeds; mean ± 95 % half-width over seeds")
    head = f"{'arm':58} {'final MTTF':>15} {'capped':>7} {'AUC':>15} {'failures/2min':>15} {'(crash+exit)':>13}"
    print(head + ("   Δfinal vs ref     ΔAUC vs ref     Δfailures/2min vs ref" if ref else ""))
    for name, seeds in arms.items():
        s = [seeds[k] for k in sorted(common)]
        f, fh = interval([x["final"] for x in s])
        u, uh = interval([x["auc"] for x in s])
        g, gh = interval([x["fail"] for x in s])
        c = sum(x["crash"] for x in s) / len(s); e = sum(x["exit"] for x in s) / len(s)
        capped = sum(x["capped"] for x in s) / sum(x["flights"] for x in s)
        line = f"{name:58} {f:7.1f} ± {fh:5.1f} {100*capped:6.0f}% {u:7.1f} ± {uh:5.1f} {g:7.2f} ± {gh:5.2f} {c:6.2f}+{e:4.2f}"
        if ref and name != a.ref:
            r = [ref[k] for k in sorted(common)]
            df, dfh = interval([x["final"] - y["final"] for x, y in zip(s, r)])
            du, duh = interval([x["auc"] - y["auc"] for x, y in zip(s, r)])
            dg, dgh = interval([x["fail"] - y["fail"] for x, y in zip(s, r)])
            line += f"  {df:+7.1f} [{df-dfh:+.1f}, {df+dfh:+.1f}]  {du:+6.1f} [{du-duh:+.1f}, {du+duh:+.1f}]"
            line += f"  {dg:+5.2f} [{dg-dgh:+.2f}, {dg+dgh:+.2f}]"
        print(line)

if __name__ == "__main__":
    main()
