"""Medians per rule of raw.jsonl (ab.py), and the totals weighted by job_counts.txt."""
import json,collections,statistics as st
rows=[json.loads(l) for l in open('raw.jsonl')]
bad=[r for r in rows if r['rc']]
print('failed runs:',len(bad), set(r['rule'] for r in bad))
by=collections.defaultdict(lambda: collections.defaultdict(list))
cnt={}
for r in rows: by[r['rule']][r['tree']].append(r); cnt[r['rule']]=r['count']
timing={'probe','tune','confirm','reduced','sensitivity_morris','preview','tradeoff_hybrid_run','tradeoff_model_size','tradeoff_repeats','confirm_frame_size','confirm_trade','evaluate','evaluate_normalisation'}
tot=collections.Counter()
print(f"{'rule':24s} n  old_cpu new_cpu  d_cpu  old_wall new_wall")
for rule,d in by.items():
    oc=st.median(x['cpu'] for x in d['old']); nc=st.median(x['cpu'] for x in d['new'])
    ow=st.median(x['wall'] for x in d['old']); nw=st.median(x['wall'] for x in d['new'])
    n=cnt[rule]; k='timing' if rule in timing else 'other'
    tot[k+'_old_cpu']+=n*oc; tot[k+'_new_cpu']+=n*nc; tot[k+'_old_wall']+=n*ow; tot[k+'_new_wall']+=n*nw
    print(f"{rule:24s} {n:2d} {oc:6.2f} {nc:6.2f} {oc-nc:6.2f}   {ow:6.2f} {nw:6.2f}")
for k,v in sorted(tot.items()): print(k, round(v,1))
