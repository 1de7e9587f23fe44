"""Paired comparison of the trust-region default (forest_camera_strict) with
the fixed-lambda arms of lambda_sensitivity_strict: the same world (forest,
camera), seeds 0-9 and protocol; the fixed lambda = 10 arm of both runs is
identical record for record, which this script checks.
usage: python3 docs/results/lambda_sensitivity_strict/pareto.py"""
import gzip, json, math, statistics as st

T9 = 2.2621571627409915  # t_(0.975, 9)

def load(name):
    return [json.loads(l) for l in gzip.open(f"docs/results/{name}/records.jsonl.gz", "rt")]

def per_seed(recs, method):
    rs = [r for r in recs if r["method"] == method]
    final = {r["seed"]: r["mttf_s"] for r in rs if r["iteration"] == 9}
    fails = {}
    for r in rs:
        if r["iteration"] >= 1:
            fails[r["seed"]] = fails.get(r["seed"], 0) + r["training_crashes"] + r["training_envelope_exits"]
    # failures per 2 minutes of training flight: 9 iterations of 120 s each
    rate = {s: f / 9.0 for s, f in fails.items()}
    return final, rate

def interval(xs):
    m = st.mean(xs); h = T9 * st.stdev(xs) / math.sqrt(len(xs))
    return f"{m:+.2f} [{m - h:+.2f}, {m + h:+.2f}]"

cam, lam = load("forest_camera_strict"), load("lambda_sensitivity_strict")
a, b = per_seed(cam, "plato(lambda=10)"), per_seed(lam, "plato(lambda=10)")
assert a == b, "the two runs' fixed lambda = 10 arms differ"
trust = per_seed(cam, "plato(trust_region=64)")
print("| fixed arm | final MTTF, trust region minus fixed (s) | failures / 2 min, trust region minus fixed |")
print("|---|---|---|")
for lv in (10, 30, 100):
    f = per_seed(lam, f"plato(lambda={lv})")
    seeds = sorted(trust[0])
    d_mttf = [trust[0][s] - f[0][s] for s in seeds]
    d_fail = [trust[1][s] - f[1][s] for s in seeds]
    print(f"| plato(lambda={lv}) | {interval(d_mttf)} | {interval(d_fail)} |")
