import gzip,json,sys
# usage: compare.py FIRST SECOND (records.jsonl, or .jsonl.gz as archived);
# exits 1 if a record of FIRST differs from SECOND's.
def load(p):
    out={}
    for line in (gzip.open(p,'rt') if p.endswith('.gz') else open(p)):
        r=json.loads(line)
        k=(r['method'],r['seed'],r['iteration'])
        r={a:b for a,b in r.items() if not a.startswith('wall_')}
        # Diagnostics keys lost their `_rad_s` suffix in issue 18 (generic units).
        if r.get('diagnostics'):
            r['diagnostics']={a.removesuffix('_rad_s'):b for a,b in r['diagnostics'].items()}
        out[k]=r
    return out
a=load(sys.argv[1]); b=load(sys.argv[2])
only_b=sorted({k[0] for k in b.keys()-a.keys()})
assert a.keys()<=b.keys(), ('records missing from the second run', len(a), len(b))
if only_b: print('arms only in the second run (not compared):', only_b)
diff=0
for k in a:
    if a[k]!=b[k]:
        diff+=1
        if diff<=5:
            for f in a[k]:
                if a[k][f]!=b[k].get(f): print(k,f,a[k][f],b[k].get(f))
print(f"{len(a)} records, {diff} differ (ignoring wall_* fields)")
sys.exit(1 if diff else 0)
