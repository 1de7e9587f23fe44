"""Paired comparisons (by seed) of the ceiling arms against the arms
without it, from a diagnose_exits iterations.csv: final (iteration 9) MTTF,
mean MTTF over iterations 0-9 (AUC) and failures (crashes + exits) per 2
minutes of training flight over iterations 1-9.
usage: python3 docs/experiments/strict/ceiling/paired.py DIR"""
import csv, os, statistics as st, sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from table import interval  # noqa: E402  (docs/experiments/strict/table.py)

rows = list(csv.DictReader(open(f"{sys.argv[1]}/iterations.csv")))

def per_seed(arm):
    rs = [r for r in rows if r["arm"] == arm]
    seeds = sorted({int(r["seed"]) for r in rs})
    final = {s: float(r["mttf_s"]) for r in rs for s in [int(r["seed"])] if int(r["iteration"]) == 9}
    auc = {s: st.mean(float(r["mttf_s"]) for r in rs if int(r["seed"]) == s) for s in seeds}
    fails = {s: sum(int(r["record_crashes"]) + int(r["record_envelope_exits"])
                    for r in rs if int(r["seed"]) == s and int(r["iteration"]) >= 1) / 9.0 for s in seeds}
    return final, auc, fails

def iv(xs):
    m, h = interval(xs)
    return f"{m:.2f} [{m - h:.2f}, {m + h:.2f}]"

arms = sorted({r["arm"] for r in rows}, key=lambda a: [r["arm"] for r in rows].index(a))
print("| arm | final MTTF (s) | AUC (s) | failures / 2 min |")
print("|---|---|---|---|")
data = {a: per_seed(a) for a in arms}
for a in arms:
    f, u, x = data[a]
    print(f"| {a} | {iv(list(f.values()))} | {iv(list(u.values()))} | {iv(list(x.values()))} |")
print()
print("| comparison (paired by seed) | final MTTF (s) | AUC (s) | failures / 2 min |")
print("|---|---|---|---|")
pairs = [("plato(trust_region=64, ceiling)", "plato(trust_region=64)"),
         ("plato(lambda=10, ceiling)", "plato(lambda=10)"),
         ("plato(trust_region=64, ceiling)", "plato(lambda=10)")]
for a, b in pairs:
    if a in data and b in data:
        cols = []
        for k in range(3):
            da, db = data[a][k], data[b][k]
            cols.append(iv([da[s] - db[s] for s in sorted(da)]))
        print(f"| {a} − {b} | " + " | ".join(cols) + " |")
