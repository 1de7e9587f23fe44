"""Claim 7 with the faithful full-state variant (world-aligned map, raw
state) on the reporting seeds: the observation policy (the plato(lambda=10)
arm of full_state_vs_observation_strict) minus this run's full-state
policy, final iteration, paired by seed.
usage: python3 docs/results/full_state_world_raw_strict/paired.py"""
import gzip, json, math, statistics as st

T9 = 2.2621571627409915  # t_(0.975, 9)

def finals(name, method):
    out = {}
    for line in gzip.open(f"docs/results/{name}/records.jsonl.gz", "rt"):
        r = json.loads(line)
        if r["method"] == method and r["iteration"] == 9:
            out[r["seed"]] = r["mttf_s"]
    return out

obs = finals("full_state_vs_observation_strict", "plato(lambda=10)")
full = finals("full_state_world_raw_strict", "plato(lambda=10)")
d = [obs[s] - full[s] for s in sorted(full)]
m, h = st.mean(d), T9 * st.stdev(d) / math.sqrt(len(d))
print(f"observation - full state (world map, raw state): {m:+.1f} [{m - h:+.1f}, {m + h:+.1f}] s over {len(d)} seeds")
