#!/usr/bin/env python3
"""The sizes the design asks for (issue 28): prints every non-test function over 100 lines and
every non-test file over 600 lines of the tree; exits 1 if there is one. Run from the root."""
import re, sys, glob
# report fns > 100 lines and files > 600 lines in non-test code
def strip_tests(src):
    # cut at '#[cfg(test)]\nmod tests' to end (common pattern)
    m=re.search(r'\n#\[cfg\(test\)\]\s*\nmod \w+ \{', src)
    return src[:m.start()] if m else src
files=[f for f in glob.glob('**/*.rs',recursive=True) if not f.startswith(('target/','tests/')) and '/tests/' not in f and not f.endswith(('tests.rs','_tests.rs')) and '/benches/' not in f and '/examples/' not in f]
found=[]
for f in sorted(files):
    src=strip_tests(open(f).read())
    lines=src.split('\n')
    if len(lines)>600:
        print(f"FILE {f}: {len(lines)} lines"); found.append(f)
    i=0
    while i<len(lines):
        l=lines[i]
        m=re.match(r'\s*(pub(\([a-z]+\))? )?(async )?(const )?(unsafe )?fn (\w+)',l)
        if m and not l.rstrip().endswith(';'):
            depth=0; started=False; j=i
            while j<len(lines):
                depth+=lines[j].count('{')-lines[j].count('}')
                if '{' in lines[j]: started=True
                if started and depth<=0: break
                j+=1
            n=j-i+1
            if n>100:
                print(f"FN {f}:{i+1} {m.group(6)} {n} lines"); found.append(f)
            i+=1
        else: i+=1
sys.exit(1 if found else 0)
