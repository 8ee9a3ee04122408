#!/usr/bin/python3
"""Accuracy against CPU time, from the CSV of bench/accuracy_study_bench.cpp.

    /usr/bin/python3 scripts/plot_accuracy.py integrators.csv [more.csv ...] docs/accuracy.png > table.md

Draws two panels (trajectory error over the short window, and the relative error of <Z> over the
forward phase, each against CPU time; one curve per integrator) and prints a Markdown table with,
for every case, the errors of <gammadot>, <P>, <Z>, <S2> against the reference run (the first
row) in units of their combined block-average standard error.

Several CSVs (runs of the same study with --only, from the same prepared state) are read as one
table: the reference is the first file's first row; the first row of each further file is its own
run of the reference and is dropped after checking that it reproduced the first one (the bench is
deterministic), so that rows from different runs share one reference.
"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    csvs, png = sys.argv[1:-1], sys.argv[-1]
    rows = list(csv.DictReader(open(csvs[0])))
    ref = rows[0]
    f = lambda r, k: float(r[k])
    for name in csvs[1:]:
        more = list(csv.DictReader(open(name)))
        own = more[0]
        for k in ("integrator", "value", "mean_rate", "mean_P", "mean_Z", "mean_S2", "evals"):
            if own[k] != ref[k]:
                sys.exit(f"{name}: its reference row differs from {csvs[0]}'s in {k} "
                         f"({own[k]} vs {ref[k]}): not the same prepared state")
        rows += more[1:]
    obs = [("mean_rate", "se_rate", "<gammadot>"), ("mean_P", "se_P", "<P>"),
           ("mean_Z", "se_Z", "<Z>"), ("mean_S2", "se_S2", "<S2>")]
    print("| integrator | setting | CPU s | traj. err /<b> | " +
          " | ".join(f"{n} (dev/SE)" for _, _, n in obs) + " | arrest | all within 2 SE |")
    print("|---|---|---|---|" + "---|" * len(obs) + "---|---|")
    curves = {}
    for r in rows:
        cpu = f(r, "traj_cpu") + f(r, "cpu")
        devs = []
        for m, s, _ in obs:
            se = math.hypot(f(r, s), f(ref, s))
            devs.append((f(r, m) - f(ref, m)) / se if se > 0 else float("nan"))
        ok = r["ok"] == "1"
        within = ok and all(abs(d) <= 2.0 for d in devs)
        arrest = (f"{f(r, 'arrest_strain'):.3g}" if r["arrested"] == "1" else "flowing")
        setting = f"{r['knob']} = {r['value']}"
        cells = [f"{d:+.1f} ({f(r, m):.4g})" for d, (m, _, _) in zip(devs, obs)]
        tag = " (reference)" if r is ref else ""
        print(f"| {r['integrator']}{tag} | {setting} | {cpu:.1f} | "
              f"{f(r, 'traj_err_r'):.2e} | " + " | ".join(cells) +
              f" | {arrest if ok else 'failed'} | {'yes' if within else 'no'} |")
        if r is ref:
            continue
        c = curves.setdefault(r["integrator"], [])
        c.append((cpu, max(f(r, "traj_err_r"), 1e-12),
                  abs(f(r, "mean_Z") - f(ref, "mean_Z")) / f(ref, "mean_Z") + 1e-6))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, pts in curves.items():
        pts.sort()
        axes[0].loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=name)
        axes[1].loglog([p[0] for p in pts], [p[2] for p in pts], "o-", label=name)
    axes[0].set_ylabel("trajectory error after strain 0.01 (max |dr| / <b>)")
    axes[1].set_ylabel("|<Z> - <Z>_ref| / <Z>_ref (forward phase)")
    rel_se = f(ref, "se_Z") / f(ref, "mean_Z")
    axes[1].axhline(2 * rel_se, color="grey", ls="--", label="2 SE of the reference")
    for ax in axes:
        ax.set_xlabel("CPU time (s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7)
    fig.suptitle("100 ellipses alpha = 3, phi = 0.84, k/P = 1e3, constant sigma + reversal")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    main()
