#!/usr/bin/python3
"""Check of scripts/analyse_reproduction.py on a synthetic sweep with known answers.

Usage: python3 tests/reproduction_analysis_check.py PATH/TO/analyse_reproduction.py

Builds a sweep directory in the layout `shearjam sweep` + `shearjam run` write, with alpha = 3
runs at four viscous numbers J whose steady preparation has exactly phi(J) = 0.89 - 0.4 sqrt(J)
and Z(J) = 5.6 - 8 sqrt(J), two realizations each; at the densest J one realization arrests after
the reversal (strain 0.8) and flows again after the second, at the next J both flow, and one
point arrests before the reversal. Asserts: the fits recover phi_c = 0.89 and Z_c = 5.6 (exact
data, so to round-off of the CSV), the free-exponent fit finds beta = 0.5, the arrest counts, the
classes (DSJ, fluid, SJ), the peak pressure ratio and min S2 read from the time series, and the
figures. Exit 0 on success, 1 on failure, 77 (skipped) without numpy/matplotlib.
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

SKIP = 77
HEADER = ("t,strain,shear_rate,sigma,pressure_top,pressure_bottom,phi,Z,theta_deg,theta_mean_deg,"
          "S2,max_overlap,mean_overlap,dt")
PHI_C, Z_C = 0.89, 5.6


def write_run(root, run_id, J, seed, verdict):
    d = os.path.join(root, "runs", run_id)
    r = os.path.join(d, "realization_000")
    os.makedirs(r)
    with open(os.path.join(d, "scene.ini"), "w") as f:
        f.write(f"shape = ellipse\naspect_ratio = 3\nwall_shape = same\nparticles = 100\n"
                f"shear_rate = {J!r}\npressure = 1\neta_f = 1\nseed = {seed}\n")
    phi = PHI_C - 0.4 * math.sqrt(J)
    Z = Z_C - 8.0 * math.sqrt(J)
    with open(os.path.join(r, "preparation.csv"), "w") as f:
        f.write(HEADER + "\n")
        for k in range(40):  # strain 0 .. 3.9; the last 1.0 strain is steady at phi, Z
            strain = 0.1 * k
            p = phi if strain >= 2.5 else phi - 0.1
            z = Z if strain >= 2.5 else Z - 1.0
            f.write(f"{k},{strain},{J},0,1,1,{p},{z},60,60,0.95,0.01,0.001,1e-4\n")
    arrested = verdict.startswith("arrested after")
    before = verdict == "arrested before reversal"
    with open(os.path.join(r, "timeseries.csv"), "w") as f:
        f.write(HEADER + ",phase,rescaled_time\n")
        t = 0.0
        for k in range(10):  # forward: pressure 1, S2 0.95
            f.write(f"{t},{0.1 * k},{J},0.2,1,1,{phi},{Z},60,60,0.95,0.01,0.001,1e-4,1,{-1 + 0.1 * k}\n")
            t += 1
        if not before:
            for k in range(10):  # reversed: a pressure peak of 3 (top) and 2 (bottom) at k = 4,
                # S2 down to 0.3 at k = 5
                pt = 3.0 if k == 4 else 1.0
                pb = 2.0 if k == 4 else 1.0
                s2 = 0.3 if k == 5 else 0.8
                strain = 0.9 - (0.08 if arrested else 0.2) * k
                f.write(f"{t},{strain},{-J},-0.2,{pt},{pb},{phi},{Z + 0.5},10,10,{s2},0.01,0.001,"
                        f"1e-4,2,{0.1 * k}\n")
                t += 1
        if arrested:
            for k in range(10):
                f.write(f"{t},{0.18 + 0.2 * k},{J},0.2,1,1,{phi},{Z},30,30,0.7,0.01,0.001,1e-4,3,"
                        f"{1 + 0.1 * k}\n")
                t += 1
    summary = {"verdict": verdict, "second_verdict": "flowing" if arrested else "",
               "arrested": arrested, "arrest_strain": 0.8 if arrested else 0.0,
               "mean_shear_rate": J, "mean_pressure": 1.0, "mean_Z": Z, "mean_theta_deg": 60.0,
               "mean_S2": 0.95, "sigma": 0.2, "reversal_time": 10.0}
    with open(os.path.join(r, "summary.json"), "w") as f:
        json.dump(summary, f)


def main(argv):
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError:
        print("skipped: numpy/matplotlib missing")
        return SKIP
    script = argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        sweep = os.path.join(tmp, "sweep")
        Js = [0.01, 0.0025, 0.0009, 0.0004]
        for p, J in enumerate(Js):
            for r in range(2):
                if J == 0.0004:
                    verdict = "arrested after strain 0.8" if r == 0 else "flowing"
                elif J == 0.0025 and r == 1:
                    verdict = "arrested before reversal"
                else:
                    verdict = "flowing"
                write_run(sweep, f"p{p:03d}-r{r:02d}", J, 10 * p + r, verdict)
        os.makedirs(os.path.join(sweep, "runs", "p009-r00"))  # an unfinished run
        out = os.path.join(tmp, "analysis")
        res = subprocess.run([sys.executable, script, out, sweep], capture_output=True, text=True)
        if res.returncode != 0:
            print("analysis failed:", res.stdout, res.stderr)
            return 1
        failures = []

        def check(cond, what):
            if not cond:
                failures.append(what)

        check("unfinished or failed runs: 1" in res.stdout, "the unfinished run is not counted")
        with open(os.path.join(out, "jamming.csv")) as f:
            jam = list(csv.DictReader(f))
        check(len(jam) == 1, f"one jamming row expected, got {len(jam)}")
        check(abs(float(jam[0]["phi_c"]) - PHI_C) < 1e-4, f"phi_c {jam[0]['phi_c']} != {PHI_C}")
        check(abs(float(jam[0]["Z_c"]) - Z_C) < 1e-3, f"Z_c {jam[0]['Z_c']} != {Z_C}")
        check(abs(float(jam[0]["beta"]) - 0.5) < 0.011, f"beta {jam[0]['beta']} != 0.5")
        check(abs(float(jam[0]["phi_c_free_beta"]) - PHI_C) < 2e-3, "free-exponent phi_c")
        with open(os.path.join(out, "points.csv")) as f:
            pts = {float(r["J"]): r for r in csv.DictReader(f)}
        check(set(pts) == set(Js), f"points {sorted(pts)}")
        dense = pts[0.0004]
        check(dense["arrested_after"] == "1/2", f"arrested after: {dense['arrested_after']}")
        check(dense["class"] == "DSJ", f"class at the densest J: {dense['class']}")
        check(dense["second_flowing"] == "1/1", f"second reversal: {dense['second_flowing']}")
        check(abs(float(dense["arrest_strain"]) - 0.8) < 1e-9, "arrest strain")
        check(abs(float(dense["delta_phi"]) - 0.4 * math.sqrt(0.0004)) < 1e-4, "delta_phi")
        # peak P/<P>: max over the reversed rows of (P_top + P_bottom) / 2 = 2.5, <P> = 1
        check(abs(float(dense["peak_P_ratio"]) - 2.5) < 1e-9, f"peak P {dense['peak_P_ratio']}")
        check(abs(float(dense["min_S2_after"]) - 0.3) < 1e-9, "min S2 after the reversal")
        check(pts[0.0025]["class"] == "SJ", f"class SJ expected: {pts[0.0025]['class']}")
        check(pts[0.01]["class"] == "fluid", f"class fluid expected: {pts[0.01]['class']}")
        for png in ("fig1-5_alpha3.png", "fig1d_inset.png", "figS1_alpha.png", "fig6_phase.png",
                    "phi_of_J.png"):
            path = os.path.join(out, png)
            check(os.path.exists(path) and os.path.getsize(path) > 5000, f"missing figure {png}")
        # No NaN is ever written out: a missing value is an empty CSV cell or '-' in a table
        # (the synthetic sweep has points without arrests, so missing values do occur).
        import re
        for name in sorted(os.listdir(out)) + ["(stdout)"]:
            if name.endswith(".csv") or name == "(stdout)":
                text = res.stdout if name == "(stdout)" else open(os.path.join(out, name)).read()
                check(not re.search(r"\b(nan|inf)\b", text, re.IGNORECASE), f"NaN or inf in {name}")
        if failures:
            print("FAIL:\n  " + "\n  ".join(failures))
            print(res.stdout)
            return 1
    print("reproduction analysis: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
