"""The compiler wrapper of bench/bench_cbuild.py: runs the command on its command line, logs what it took.

    CBUILD_LOG=times.jsonl python bench/cbuild_cc.py cc -O2 -c unit.c -o unit.o

Appends one JSON line to ``$CBUILD_LOG``: the C source compiled (null for a link), the wall time
and the compiler's CPU time (user + system, its children included), in seconds.
"""

import json
import os
import resource
import subprocess
import sys
import time

t0 = time.perf_counter()
status = subprocess.call(sys.argv[1:])
wall = time.perf_counter() - t0
use = resource.getrusage(resource.RUSAGE_CHILDREN)
source = next((a for a in sys.argv[1:] if a.endswith(".c")), None)
with open(os.environ["CBUILD_LOG"], "a") as log:
    log.write(json.dumps({"source": source, "wall": wall, "cpu": use.ru_utime + use.ru_stime, "status": status}) + "\n")
sys.exit(status)
