"""A/B of every rule's command: the code before and after the lazy imports, alternated.

How it was run (2026-12-21, 2-core AMD EPYC, nothing else running):
  * commands.json: one shell command per rule, from `snakemake -n -p --forceall` in the
    fresh clone of d72ddb3 that had finished the default run; job_counts.txt: its jobs
    per rule;
  * run from a copy of that clone's results/, scenes/ and config/, so every timing job
    replays its measurements from results/cache (the searching jobs' imports therefore
    differ from a measuring run: see docs/ARCHITECTURE.md);
  * "old" is `git archive 4d42341 src | tar -x -C OLD`, "new" the working tree's src,
    each first run once unmeasured so that numba's cache of each tree is warm;
    PYTHONPATH picks the tree;
  * in that copy, with commands.json and job_counts.txt beside it:
    AB_OLD_SRC=OLD/src AB_NEW_SRC=<clone>/src .venv/bin/python ab.py 2 > raw.jsonl, then
    python3 ab_report.py > results.txt (medians of the two rounds, weighted by the jobs
    per rule).
"""
import json,re,subprocess,time,sys,os,resource,collections,shutil
cmds=json.load(open('commands.json'))
counts=dict(l.split() for l in open('job_counts.txt'))
py=sys.executable; bt=shutil.which('bvhtune', path=os.path.dirname(sys.executable))
trees={'old':os.environ['AB_OLD_SRC'],'new':os.environ['AB_NEW_SRC']}
rounds=int(sys.argv[1]); skip=set(sys.argv[2:])
rows=[]
def run(tree,cmd):
    env=dict(os.environ,PYTHONPATH=trees[tree])
    r0=resource.getrusage(resource.RUSAGE_CHILDREN); t=time.perf_counter()
    p=subprocess.run(f'{py} {bt}'+cmd[len('bvhtune'):],shell=True,env=env,stdout=subprocess.DEVNULL,stderr=subprocess.PIPE,text=True)
    wall=time.perf_counter()-t; r1=resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu=(r1.ru_utime-r0.ru_utime)+(r1.ru_stime-r0.ru_stime)
    if p.returncode: print(tree,cmd[:80],p.stderr[-500:],file=sys.stderr)
    return wall,cpu,p.returncode
for rnd in range(rounds):
    for i,(rule,cmd) in enumerate(cmds.items()):
        if not cmd or not cmd.startswith('bvhtune') or rule in skip: continue
        cmd=re.sub(r'\s2?>\s*\S+(\s2>&1)?','',cmd).replace('2>&1','')
        order=['old','new'] if (rnd+i)%2==0 else ['new','old']
        for tree in order:
            w,c,rc=run(tree,cmd)
            rows.append(dict(round=rnd,rule=rule,tree=tree,wall=w,cpu=c,rc=rc,count=int(counts.get(rule,1))))
            print(json.dumps(rows[-1]),flush=True)
