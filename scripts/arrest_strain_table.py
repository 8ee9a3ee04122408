#!/usr/bin/env python3
"""Table of scripts/arrest_strain_study.sh (docs/accuracy.md, "Strain at arrest per integrator").

Usage: scripts/arrest_strain_table.py OUTDIR
For every row of OUTDIR/results.csv: the strain at arrest, its difference from the same seed's
reference (setting "ref"), the largest |strain - strain_ref| over the forward phase (the run's
strain interpolated linearly in time at the reference's rows), the reference's strain since the
reversal at which the two first differ by more than 0.01, CPU s and the steps of the resumed run
(the preparation's steps, read from the shared checkpoint, subtracted).
"""
import csv
import os
import struct
import sys

import numpy as np

d = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(d, "results.csv"))))
def ck(path):
    b = open(path, "rb").read(); k = b.find(struct.pack("<Q", 302), 8)
    return struct.unpack("<dqd", b[k-24:k])
def series(run):
    return [(float(r["t"]), float(r["strain"]), int(r["phase"]))
            for r in csv.DictReader(open(os.path.join(d, run, "realization_000", "timeseries.csv")))]
ref = {r["seed"]: r for r in rows if r["setting"] == "ref"}
print("| seed | setting | strain at arrest | minus reference | max strain deviation, forward | reversed strain where deviation > 0.01 | CPU s | steps |")
print("|---|---|---|---|---|---|---|---|")
for r in sorted(rows, key=lambda r: (r["seed"], r["setting"] != "ref")):
    s = r["seed"]; prep_steps = ck(os.path.join(d, f"prep-{s}", "saved", "checkpoint.bin"))[1]
    dev = fwd = div = ""
    if s in ref and r["setting"] != "ref":
        dev = "%+.3f" % (float(r["arrest_strain"]) - float(ref[s]["arrest_strain"]))
        A = np.array(series(f"s{s}-{r['setting']}"))
        b = series(f"s{s}-ref")
        g_rev = [g for t, g, p in b if p == 1][-1]
        fwd_dev, first = 0.0, None
        for t, g, p in b:
            if t < A[0, 0] or t > A[-1, 0]: continue
            ga = np.interp(t, A[:, 0], A[:, 1])
            if p == 1: fwd_dev = max(fwd_dev, abs(ga - g))
            if p == 2 and first is None and abs(ga - g) > 0.01: first = abs(g - g_rev)
        fwd = "%.1e" % fwd_dev
        div = "%.3f" % first if first is not None else "none"
    print(f"| {s} | {r['setting']} | {float(r['arrest_strain']):.3f} | {dev} | {fwd} | {div} | {float(r['cpu_s']):.1f} | {int(r['steps']) - prep_steps} |")
