#!/usr/bin/env python3
"""Contact stiffness at a fixed viscous number (docs/accuracy.md, "Contact stiffness at fixed J").

Runs `shearjam run` for each k/P and seed: steady shear at imposed pressure P = 1 and shear rate
J = eta_f gammadot / P (preparation = steady, no constant-stress phase), 100 alpha = 3 ellipses
between alpha = 3 ellipse walls, integrator = auto (explicit Euler at k/P < 1e3, implicit Euler
from 1e3). Over the steady part of preparation.csv (from 1 strain after the packing first carries
half the pressure to the bottom wall, to the end) it averages phi, Z and S2 (block standard
errors, 8 blocks); mu = sigma / P is the run's prepared shear stress (summary.json, the
strain-weighted mean of eta_f gammadot - F_x(top) / L over the last strain). CPU per strain is
the realization's thread CPU over the preparation strain.

Usage: scripts/stiffness_at_fixed_j.py APP OUTDIR [--stiffness 100,1000,10000] [--seeds 1,2]
       [--j 0.01] [--strain 4] [--particles 100]
Prints a markdown table and writes OUTDIR/stiffness.csv.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys


def block_mean(values, blocks=8):
    n = len(values) // blocks
    if n == 0:
        return float("nan"), float("nan")
    means = [sum(values[b * n:(b + 1) * n]) / n for b in range(blocks)]
    m = sum(means) / blocks
    var = sum((x - m) ** 2 for x in means) / (blocks - 1)
    return m, math.sqrt(var / blocks)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("app")
    ap.add_argument("out")
    ap.add_argument("--stiffness", default="100,1000,10000")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--j", default="0.01")
    ap.add_argument("--strain", default="4")
    ap.add_argument("--particles", default="100")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for k in a.stiffness.split(","):
        for seed in a.seeds.split(","):
            run = os.path.join(a.out, f"k{k}-s{seed}")
            if not os.path.exists(os.path.join(run, "summary.csv")):
                keys = dict(shape="ellipse", wall_shape="same", aspect_ratio="3",
                            particles=a.particles, phi="0.86", stiffness=k, control="stress",
                            sigma="auto", preparation="steady", preparation_strain=a.strain,
                            shear_rate=a.j, strain_before_reversal="0", reversals="0",
                            snapshot_every="0", figures="false", realizations="1", threads="1",
                            integrator="auto", seed=seed)
                cmd = ["nice", a.app, "run", "--output", run, "--force", "--quiet"]
                for key, v in keys.items():
                    cmd += ["--set", f"{key}={v}"]
                subprocess.run(cmd, check=True)
            with open(os.path.join(run, "realization_000", "preparation.csv")) as f:
                prep = list(csv.DictReader(f))
            with open(os.path.join(run, "realization_000", "summary.json")) as f:
                summary = json.load(f)
            with open(os.path.join(run, "meta.json")) as f:
                meta = json.load(f)
            loaded = next(i for i, r in enumerate(prep) if float(r["pressure_bottom"]) >= 0.5)
            s0 = float(prep[loaded]["strain"])
            steady = [r for r in prep[loaded:] if float(r["strain"]) >= s0 + 1.0]
            total_strain = float(prep[-1]["strain"])
            out = dict(k_over_P=k, seed=seed, rows=len(steady),
                       cpu_s=meta["cpu_seconds"], cpu_per_strain=meta["cpu_seconds"] / total_strain,
                       mu=summary["sigma"] / 1.0)
            for q in ("phi", "Z", "S2", "max_overlap"):
                out[q], out[q + "_se"] = block_mean([float(r[q]) for r in steady])
            rows.append(out)
    with open(os.path.join(a.out, "stiffness.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print("| k/P | seed | steady rows | phi (SE) | Z (SE) | mu = sigma/P | S2 (SE) | "
          "max overlap / <b> | CPU s | CPU s per strain |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {float(r['k_over_P']):.0e} | {r['seed']} | {r['rows']} | "
              f"{r['phi']:.4f} ({r['phi_se']:.4f}) | {r['Z']:.3f} ({r['Z_se']:.3f}) | "
              f"{r['mu']:.4f} | {r['S2']:.3f} ({r['S2_se']:.3f}) | {r['max_overlap']:.4f} | "
              f"{r['cpu_s']:.1f} | {r['cpu_per_strain']:.2f} |")


if __name__ == "__main__":
    sys.exit(main())
