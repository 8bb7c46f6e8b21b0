#!/usr/bin/env python3
"""The acceptance table of `cabwipe tune` (scripts/tune_acceptance.sh): for each experiment tuned,
the Table I row of the tuned gains on the seeds it was not tuned on against the issue's targets
(mu_e <= half of Table I, s_fz <= 0.7 N, |mu_fz - F| <= 0.1 N, alignment <= 2 deg, coverage >= 98 %),
and the perturbed plants. Usage: tune_table.py DIR (DIR/<name>.json, DIR/times.txt)."""
import json, os, sys
D = sys.argv[1] if len(sys.argv) > 1 else 'target/tune'
REF={'baxter_spiral':2.44,'baxter_raster_3cm':3.92,'baxter_raster_6cm':3.06,'prototype_raster_1p5cm':2.79,'prototype_raster_3cm':1.78}
times={}
for l in open(os.path.join(D,'times.txt')):
    w=l.split(); times[w[0]]=int(w[-2])
print('| experiment (profile) | candidates, s | objective | μ_ε mm (≤ ½ Table I) | μ_fz N | s_fz N | alignment ° | coverage % | targets on seeds 6–7 | perturbed plants: completed, worst s_fz / alignment |')
print('|---|---|---|---|---|---|---|---|---|---|')
for m in REF:
    p=os.path.join(D,m+'.json')
    if not os.path.exists(p) or os.path.getsize(p)==0: continue
    r=json.load(open(p))
    F=-10 if m.startswith('baxter') else -4
    nom=[a for a in r['after'] if a['plant']=='manifest']
    per=[a for a in r['after'] if a['plant']!='manifest']
    rng=lambda k,d: '%.*f–%.*f'%(d,min(a[k] for a in nom),d,max(a[k] for a in nom))
    ok=all(a['completed'] and a['tracking_error_mean_mm']<=REF[m]/2 and a['force_z_std_n']<=0.7 and abs(a['force_z_mean_n']-F)<=0.1 and a['alignment_mean_deg']<=2 and a['coverage_pct']>=98 for a in nom)
    miss=[]
    for a in nom:
        if a['tracking_error_mean_mm']>REF[m]/2: miss.append('μ_ε')
        if a['force_z_std_n']>0.7: miss.append('s_fz')
        if abs(a['force_z_mean_n']-F)>0.1: miss.append('μ_fz')
        if a['alignment_mean_deg']>2: miss.append('alignment')
        if a['coverage_pct']<98: miss.append('coverage')
    prof='prototype' if m.startswith('prototype') else 'baxter'
    print('| %s (%s) | %d, %d | %.2f → %.2f | %s (%.2f) | %s | %s | %s | %s | %s | %s, %.2f / %.1f |'%(m,prof,r['evaluations'],times.get(m,0),r['cost_before'],r['cost_after'],rng('tracking_error_mean_mm',2),REF[m]/2,rng('force_z_mean_n',3),rng('force_z_std_n',2),rng('alignment_mean_deg',2),rng('coverage_pct',0),'met' if ok else 'missed: '+', '.join(sorted(set(miss))),'all' if all(a['completed'] for a in per) else 'NOT all',max(a['force_z_std_n'] for a in per),max(a['alignment_mean_deg'] for a in per)))
print()
for m in REF:
    p=os.path.join(D,m+'.json')
    if not os.path.exists(p) or os.path.getsize(p)==0: continue
    r=json.load(open(p))
    print('%s: '%m + ', '.join('%s %.4g → %.4g'%(pp['key'].split('.')[-1],pp['start'],v) for pp,v in zip(r['params'],r['tuned'])))
