# Prints the criterion tables of docs/BENCHMARKS.md: median and 95 % interval of the median per bench,
# from target/criterion/*/new/estimates.json (run after `cargo bench`; optional argument: the criterion folder).
import json, os, glob, sys
root = sys.argv[1] if len(sys.argv) > 1 else 'target/criterion'
def est(path):
    e = json.load(open(path))
    m = e['median']
    return m['point_estimate'], m['confidence_interval']['lower_bound'], m['confidence_interval']['upper_bound']
def fmt(ns):
    if ns >= 1e6: return f"{ns/1e6:.3g} ms"
    if ns >= 1e3: return f"{ns/1e3:.3g} µs"
    return f"{ns:.3g} ns"
rows = {}
for p in glob.glob(root + '/**/new/estimates.json', recursive=True):
    rel = os.path.relpath(os.path.dirname(os.path.dirname(p)), root)
    mt = os.path.getmtime(p)
    rows[rel] = (est(p), mt)
groups = {
 'dynamics': ['quadrotor', 'pendulum', 'cartpole'],
 'ilqg': ['ilqg', 'mpc'],
 'world': ['forest_1km', 'canyon_1km'],
 'policy': ['laser_40', 'laser_256', 'camera_110'],
 'algos': ['algos'],
}
import time
for bench, prefixes in groups.items():
    print(f"### {bench}\n")
    print("| bench | median | 95 % interval of the median |")
    print("|---|---:|---|")
    for rel in sorted(rows):
        if any(rel.split('/')[0].startswith(p) for p in prefixes):
            (m, lo, hi), mt = rows[rel]
            print(f"| `{rel}` | {fmt(m)} | [{fmt(lo)}, {fmt(hi)}] |")
    print()
