#!/usr/bin/python3
"""Analysis of the reproduction sweeps (scripts/reproduce.sh, docs/results.md).

Usage: analyse_reproduction.py OUT_DIR SWEEP_DIR [SWEEP_DIR ...]

Each SWEEP_DIR is a `shearjam sweep` directory whose runs use `preparation = steady`: every run
is one realization at one viscous number J = eta_f shear_rate / P_ext (P_ext = 1, eta_f = 1),
prepared by steady shear at imposed pressure, then sheared at the constant stress of that state,
reversed, and (if it arrested) reversed a second time.

Writes to OUT_DIR:
  realizations.csv   one row per finished realization: J, the steady state of its preparation
                     (phi, Z, P, theta, S2 over its last `STEADY_WINDOW` strain), the forward
                     stress-controlled phase, the verdicts and the reversal observables
  points.csv         one row per (alpha, J): means with standard errors over the realizations
  jamming.csv        per alpha: phi_c and Z_c from fits of phi(J) and Z(J) (see fit_jamming)
  fig1-5_alpha3.png  strain, orientation, S2, P/<P>, Z against <gammadot> t, one column per J
  fig1d_inset.png    strain after the second reversal of the arrested realizations
  figS1_alpha.png    alpha = 1, 2.04, 3 at their densest J
  fig6_phase.png     the fluid / DSJ / SJ diagram in the alpha-phi plane
  phi_of_J.png       phi(J) and Z(J) with the fits
Prints the tables as Markdown on stdout. Exit status 2 when no run has finished.
"""
import csv
import glob
import json
import math
import os
import sys

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

STEADY_WINDOW = 1.0  # strain at the end of the steady preparation averaged for phi(J), Z(J)
Z_C_PAPER = 5.63  # alpha = 3, steady shear jamming (Trulsson 2018, quoted by the paper)
PHI_C_PAPER = 0.892
FORWARD, REVERSED, SECOND = 1, 2, 3


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: float(v) for k, v in r.items() if v not in ("", None)} for r in rows]


def read_scene(path):
    scene = {}
    with open(path) as f:
        for line in f:
            line = line.split("#")[0].strip()
            if "=" in line:
                k, v = (s.strip() for s in line.split("=", 1))
                scene[k] = v
    return scene


def mean_se(values):
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return float("nan"), float("nan"), 0
    se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else float("nan")
    return float(v.mean()), float(se), len(v)


def analyse_realization(run_dir):
    """One finished realization, or None."""
    rdir = os.path.join(run_dir, "realization_000")
    summary_path = os.path.join(rdir, "summary.json")
    if not os.path.exists(summary_path):
        return None
    scene = read_scene(os.path.join(run_dir, "scene.ini"))
    with open(summary_path) as f:
        summary = json.load(f)
    prep = read_csv(os.path.join(rdir, "preparation.csv"))
    series = read_csv(os.path.join(rdir, "timeseries.csv"))
    shape = scene["shape"]
    alpha = 1.0 if shape == "disc" else float(scene["aspect_ratio"])
    J = float(scene["shear_rate"]) * float(scene.get("eta_f", 1)) / float(scene.get("pressure", 1))
    wall = scene.get("wall_shape", "same")
    wall = shape if wall == "same" else wall
    variant = f"{shape} in {wall} walls"
    if scene.get("hydrodynamics", "drag") != "drag":
        variant += " + " + scene["hydrodynamics"]
    if scene.get("integrator", "implicit_euler") not in ("implicit_euler", "auto"):
        variant += f" ({scene['integrator']})"  # a check of the integrator: its own rows
    r = {"run": os.path.basename(run_dir), "variant": variant, "shape": shape, "alpha": alpha,
         "J": J,
         "particles": int(scene["particles"]), "seed": int(scene["seed"])}
    # steady state of the preparation: the last STEADY_WINDOW strain
    end = prep[-1]["strain"]
    steady = [p for p in prep if p["strain"] >= end - STEADY_WINDOW]
    for key in ("phi", "Z", "theta_deg", "S2", "max_overlap"):
        r["prep_" + key] = float(np.mean([p[key] for p in steady]))
    r["prep_P"] = float(np.mean([0.5 * (p["pressure_top"] + p["pressure_bottom"]) for p in steady]))
    r["mu"] = summary["sigma"] / float(scene.get("pressure", 1))
    # the stress-controlled phases
    fwd = [s for s in series if s["phase"] == FORWARD]
    rev = [s for s in series if s["phase"] == REVERSED]
    sec = [s for s in series if s["phase"] == SECOND]
    r["phi"] = fwd[0]["phi"] if fwd else r["prep_phi"]
    # forward-phase means over all its rows (the preparation already sheared in this direction;
    # a run that arrested before the reversal may have no rows in the summary's averaging window)
    if fwd:
        r["mean_P"] = float(np.mean([0.5 * (s["pressure_top"] + s["pressure_bottom"]) for s in fwd]))
        r["mean_Z"] = float(np.mean([s["Z"] for s in fwd]))
        r["mean_theta"] = float(np.mean([s["theta_deg"] for s in fwd]))
        r["mean_S2"] = float(np.mean([s["S2"] for s in fwd]))
        span = fwd[-1]["t"] - fwd[0]["t"]
        r["mean_rate"] = (fwd[-1]["strain"] - fwd[0]["strain"]) / span if span > 0 else 0.0
    else:
        r["mean_P"], r["mean_Z"] = r["prep_P"], r["prep_Z"]
        r["mean_theta"], r["mean_S2"] = r["prep_theta_deg"], r["prep_S2"]
        r["mean_rate"] = summary["mean_shear_rate"]
    if summary["mean_shear_rate"] > 0:
        r["mean_rate"] = summary["mean_shear_rate"]
    r["verdict"] = summary["verdict"]
    r["arrested"] = 1 if summary["arrested"] else 0
    r["arrested_before"] = 1 if summary["verdict"] == "arrested before reversal" else 0
    r["arrest_strain"] = summary["arrest_strain"] if summary["arrested"] else float("nan")
    r["second_verdict"] = summary.get("second_verdict", "")
    p_ref = r["mean_P"]
    if rev:
        pressures = [0.5 * (s["pressure_top"] + s["pressure_bottom"]) for s in rev]
        r["peak_P_ratio"] = max(pressures) / p_ref
        r["min_S2_after"] = min(s["S2"] for s in rev)
        r["max_Z_after"] = max(s["Z"] for s in rev)
        tail = rev[-max(1, len(rev) // 10):]
        r["final_Z"] = float(np.mean([s["Z"] for s in tail]))
        r["final_theta"] = float(np.mean([s["theta_deg"] for s in tail]))
        r["final_S2"] = float(np.mean([s["S2"] for s in tail]))
        r["reversed_strain"] = abs(rev[-1]["strain"] - fwd[-1]["strain"]) if fwd else float("nan")
    else:
        for k in ("peak_P_ratio", "min_S2_after", "max_Z_after", "final_Z", "final_theta",
                  "final_S2", "reversed_strain"):
            r[k] = float("nan")
    # second reversal: strain gained over its first unit of rescaled time
    if sec:
        t0 = sec[0]["t"]
        first = [s for s in sec if (s["t"] - t0) * abs(r["mean_rate"]) <= 1.0]
        r["second_strain_1"] = abs(first[-1]["strain"] - sec[0]["strain"]) if first else float("nan")
    else:
        r["second_strain_1"] = float("nan")
    r["series"] = series
    return r


def fit_jamming(Js, phis, Zs):
    """phi(J) = phi_c - c J^beta: beta = 0.5 fixed (linear in sqrt J, at least 3 points), and beta
    free when there are at least 4 points (least squares over beta on a grid). Z(J) likewise with beta = 0.5.
    Returns a dict; the standard errors are those of the linear least-squares fit."""
    x = np.sqrt(np.asarray(Js))
    out = {}
    for name, y in (("phi", np.asarray(phis)), ("Z", np.asarray(Zs))):
        if len(x) < 3:  # two points fix a line exactly: no extrapolation worth reporting
            out[name + "_c"], out[name + "_c_se"] = float("nan"), float("nan")
            out[name + "_slope"] = float("nan")
            continue
        A = np.vstack([np.ones_like(x), x]).T
        coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
        dof = len(x) - 2
        if dof > 0:
            s2 = float(np.sum((y - A @ coef) ** 2)) / dof
            cov = s2 * np.linalg.inv(A.T @ A)
            se = math.sqrt(cov[0, 0])
        else:
            se = float("nan")
        out[name + "_c"], out[name + "_c_se"], out[name + "_slope"] = float(coef[0]), se, float(coef[1])
    if len(x) >= 4:
        best = None
        for beta in np.linspace(0.2, 1.0, 81):
            xb = np.asarray(Js) ** beta
            A = np.vstack([np.ones_like(xb), xb]).T
            coef, *_ = np.linalg.lstsq(A, np.asarray(phis), rcond=None)
            r2 = float(np.sum((np.asarray(phis) - A @ coef) ** 2))
            if best is None or r2 < best[0]:
                best = (r2, beta, float(coef[0]))
        out["phi_c_free"], out["beta_free"] = best[2], best[1]
    return out


def num(v, spec):
    """A number for a table or CSV cell; a missing value (NaN) is an empty cell, never 'nan'."""
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    return format(v, spec)


def fmt(m, se, digits=3):
    if not math.isfinite(m):
        return "-"
    if not math.isfinite(se):
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} ± {se:.{digits}f}"


def classify(rows):
    if any(r["arrested_before"] for r in rows):
        return "SJ"
    if any(r["arrested"] for r in rows):
        return "DSJ"
    return "fluid"


def plot_panels(points, path, title):
    """Fig. 1-5: rows = strain, theta, S2, P/<P>, Z; one column per point."""
    kinds = [("strain", r"strain $\gamma$"), ("theta_deg", r"$\theta_{e\cdot\hat y}$ (deg)"),
             ("S2", r"$S_2$"), ("P", r"$P/\langle P\rangle$"), ("Z", r"$Z$")]
    cols = len(points)
    fig, axes = plt.subplots(len(kinds), cols, figsize=(3.2 * cols, 2.1 * len(kinds)),
                             squeeze=False, sharex="col")
    for c, (label, rows) in enumerate(points):
        for rr, (key, ylabel) in enumerate(kinds):
            ax = axes[rr][c]
            ax.axvspan(-10, 0, color="0.88", lw=0)
            for k, r in enumerate(rows):
                s = [x for x in r["series"] if x["phase"] in (FORWARD, REVERSED)]
                t = [x["rescaled_time"] for x in s]
                if key == "strain":
                    g0 = [x["strain"] for x in s if x["phase"] == REVERSED]
                    g0 = g0[0] if g0 else 0.0
                    y = [x["strain"] - g0 for x in s]
                elif key == "P":
                    y = [0.5 * (x["pressure_top"] + x["pressure_bottom"]) / r["mean_P"] for x in s]
                else:
                    y = [x[key] for x in s]
                ax.plot(t, y, lw=0.8, color=plt.cm.tab10(k % 10))
            if key == "Z" and rows and abs(rows[0]["alpha"] - 3) < 1e-9:
                ax.axhline(Z_C_PAPER, color="r", ls="--", lw=0.8)
            if rr == 0:
                ax.set_title(label, fontsize=9)
            if c == 0:
                ax.set_ylabel(ylabel)
            if rr == len(kinds) - 1:
                ax.set_xlabel(r"$\langle\dot\gamma\rangle t$")
            ax.set_xlim(left=min(x["rescaled_time"] for r in rows for x in r["series"]
                                 if x["phase"] == FORWARD) if rows else -1)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) < 3:
        print(__doc__)
        return 1
    out_dir, sweeps = argv[1], argv[2:]
    os.makedirs(out_dir, exist_ok=True)
    rows = []
    unfinished = 0
    for sweep in sweeps:
        for run_dir in sorted(glob.glob(os.path.join(sweep, "runs", "*"))):
            r = analyse_realization(run_dir)
            if r is None:
                unfinished += 1
            else:
                rows.append(r)
    if not rows:
        print("no finished realization", file=sys.stderr)
        return 2
    scalar_keys = [k for k in rows[0] if k != "series"]
    with open(os.path.join(out_dir, "realizations.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(scalar_keys)
        for r in sorted(rows, key=lambda r: (r["alpha"], -r["J"], r["run"])):
            w.writerow([num(r[k], ".6g") if isinstance(r[k], float) else r[k] for k in scalar_keys])

    # ---- points: (alpha, J)
    groups = {}
    for r in rows:
        groups.setdefault((r["alpha"], r["J"], r["variant"]), []).append(r)
    # the main variants (flowing particles between walls of their own shape, drag only) first
    main_variant = lambda v: v in ("ellipse in ellipse walls", "disc in disc walls")
    keys = sorted(groups, key=lambda k: (not main_variant(k[2]), k[2], k[0], -k[1]))
    # ---- jamming fits per alpha
    jam = {}
    for ak in sorted({(k[0], k[2]) for k in keys}):
        pts = [k for k in keys if (k[0], k[2]) == ak]
        Js = [k[1] for k in pts]
        phis = [float(np.mean([r["prep_phi"] for r in groups[k]])) for k in pts]
        Zs = [float(np.mean([r["prep_Z"] for r in groups[k]])) for k in pts]
        jam[ak] = fit_jamming(Js, phis, Zs)
        jam[ak]["points"] = len(pts)
    with open(os.path.join(out_dir, "jamming.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variant", "alpha", "points", "phi_c", "phi_c_se", "Z_c", "Z_c_se", "phi_c_free_beta",
                    "beta"])
        for (alpha, variant), j in jam.items():
            w.writerow([variant, alpha, j["points"], num(j["phi_c"], ".5f"), num(j["phi_c_se"], ".5f"),
                        num(j["Z_c"], ".4f"), num(j["Z_c_se"], ".4f"),
                        num(j.get("phi_c_free", float("nan")), ".5f"),
                        num(j.get("beta_free", float("nan")), ".3f")])

    point_cols = ["variant", "alpha", "J", "n", "phi", "phi_se", "delta_phi", "Z_steady", "Z_steady_se",
                  "mu", "mu_se", "theta", "theta_se", "S2", "S2_se", "arrested_after",
                  "arrested_before", "arrest_strain", "arrest_strain_se", "min_S2_after",
                  "peak_P_ratio", "peak_P_ratio_se", "final_Z_arrested", "second_flowing",
                  "class"]
    table = []
    for k in keys:
        g = groups[k]
        phi = mean_se([r["prep_phi"] for r in g])
        row = {"variant": k[2], "alpha": k[0], "J": k[1], "n": len(g), "phi": phi[0],
               "phi_se": phi[1], "delta_phi": jam[(k[0], k[2])]["phi_c"] - phi[0]}
        for name, key in (("Z_steady", "prep_Z"), ("mu", "mu"), ("theta", "mean_theta"),
                          ("S2", "mean_S2"), ("arrest_strain", "arrest_strain"),
                          ("peak_P_ratio", "peak_P_ratio")):
            m, se, _ = mean_se([r[key] for r in g])
            row[name], row[name + "_se"] = m, se
        row["arrested_after"] = f"{sum(r['arrested'] for r in g)}/{len(g)}"
        row["arrested_before"] = f"{sum(r['arrested_before'] for r in g)}/{len(g)}"
        row["min_S2_after"] = min((r["min_S2_after"] for r in g if math.isfinite(r["min_S2_after"])),
                                  default=float("nan"))
        arrested = [r for r in g if r["arrested"]]
        row["final_Z_arrested"] = mean_se([r["final_Z"] for r in arrested])[0]
        sec = [r for r in arrested if r["second_verdict"]]
        row["second_flowing"] = (f"{sum(1 for r in sec if r['second_verdict'] == 'flowing')}/"
                                 f"{len(sec)}") if sec else "-"
        row["class"] = classify(g)
        table.append(row)
    with open(os.path.join(out_dir, "points.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(point_cols)
        for row in table:
            w.writerow([num(row[c], ".6g") if isinstance(row[c], float) else row[c]
                        for c in point_cols])

    # ---- Markdown on stdout
    print(f"Finished realizations: {len(rows)}; unfinished or failed runs: {unfinished}\n")
    print("| variant | alpha | J | n | phi | phi_c - phi | Z (steady) | mu = sigma/P | <theta> deg | <S2> "
          "| arrested after reversal | arrested before | strain at arrest | min S2 after | "
          "peak P/<P> | Z at arrest | 2nd reversal flows |")
    print("|" + "---|" * 17)
    for row in table:
        print(f"| {row['variant']} | {row['alpha']:g} | {row['J']:g} | {row['n']} | {fmt(row['phi'], row['phi_se'], 4)} "
              f"| {num(row['delta_phi'], '.4f') or '-'} | {fmt(row['Z_steady'], row['Z_steady_se'], 2)} "
              f"| {fmt(row['mu'], row['mu_se'], 3)} | {fmt(row['theta'], row['theta_se'], 1)} "
              f"| {fmt(row['S2'], row['S2_se'], 3)} | {row['arrested_after']} "
              f"| {row['arrested_before']} | {fmt(row['arrest_strain'], row['arrest_strain_se'], 2)} "
              f"| {num(row['min_S2_after'], '.2f') or '-'} | {fmt(row['peak_P_ratio'], row['peak_P_ratio_se'], 2)} "
              f"| {num(row['final_Z_arrested'], '.2f') or '-'} | {row['second_flowing']} |")
    print("\n| variant | alpha | J points | phi_c (fit in sqrt J) | Z_c (fit in sqrt J) | phi_c (free exponent) |")
    print("|---|---|---|---|---|---|")
    for (alpha, variant), j in jam.items():
        free = (f"{j['phi_c_free']:.4f} (beta = {j['beta_free']:.2f})" if "phi_c_free" in j
                else "- (fewer than 4 points)")
        print(f"| {variant} | {alpha:g} | {j['points']} | {fmt(j['phi_c'], j['phi_c_se'], 4)} "
              f"| {fmt(j['Z_c'], j['Z_c_se'], 2)} | {free} |")

    # ---- figures
    a3 = [k for k in keys if abs(k[0] - 3) < 1e-9 and k[2] == "ellipse in ellipse walls"]
    if a3:
        phi_c3 = jam[(3.0, "ellipse in ellipse walls")]["phi_c"]
        pts = [(f"J = {k[1]:g}, $\\Delta\\phi$ = {phi_c3 - np.mean([r['prep_phi'] for r in groups[k]]):.3f}",
                groups[k]) for k in sorted(a3, key=lambda k: -k[1])]
        plot_panels(pts, os.path.join(out_dir, "fig1-5_alpha3.png"),
                    r"$\alpha = 3$: strain, orientation, $S_2$, $P/\langle P\rangle$, $Z$ (grey: before the reversal)")
    dens = [max((k for k in keys if (k[0], k[2]) == ak), key=lambda k: -k[1]) for ak in jam]
    plot_panels([(f"{k[2]}, $\\alpha$ = {k[0]:g}, J = {k[1]:g}", groups[k]) for k in dens],
                os.path.join(out_dir, "figS1_alpha.png"), "each aspect ratio at its densest J")
    # second reversal
    sec_rows = [r for r in rows if any(x["phase"] == SECOND for x in r["series"])]
    fig, ax = plt.subplots(figsize=(4, 3))
    for k, r in enumerate(sec_rows):
        s = [x for x in r["series"] if x["phase"] == SECOND]
        ax.plot([(x["t"] - s[0]["t"]) * abs(r["mean_rate"]) for x in s],
                [x["strain"] - s[0]["strain"] for x in s], lw=0.8,
                label=f"alpha={r['alpha']:g} J={r['J']:g}" if k < 8 else None)
    ax.set_xlabel(r"$\langle\dot\gamma\rangle (t - t_2)$")
    ax.set_ylabel(r"$\gamma - \gamma(t_2)$")
    ax.set_title("second reversal of arrested states", fontsize=9)
    if sec_rows:
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig1d_inset.png"), dpi=110)
    plt.close(fig)
    # phi(J), Z(J)
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    for ak in jam:
        alpha = ak[0]
        pts = [k for k in keys if (k[0], k[2]) == ak]
        x = np.sqrt([k[1] for k in pts])
        for ax, key, name in ((axes[0], "prep_phi", "phi"), (axes[1], "prep_Z", "Z")):
            m = [mean_se([r[key] for r in groups[k]]) for k in pts]
            ax.errorbar(x, [v[0] for v in m], yerr=[0 if not math.isfinite(v[1]) else v[1] for v in m],
                        marker="o", ls="", label=f"{ak[1]}, alpha = {alpha:g}")
            j = jam[ak]
            if math.isfinite(j[name + "_c"]):
                xx = np.linspace(0, max(x), 20)
                ax.plot(xx, j[name + "_c"] + j[name + "_slope"] * xx, lw=0.8)
    axes[0].set_ylabel(r"$\phi$")
    axes[1].set_ylabel(r"$Z$")
    axes[1].axhline(Z_C_PAPER, color="r", ls="--", lw=0.8)
    axes[0].axhline(PHI_C_PAPER, color="r", ls="--", lw=0.8)
    for ax in axes:
        ax.set_xlabel(r"$\sqrt{J}$")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "phi_of_J.png"), dpi=110)
    plt.close(fig)
    # phase diagram
    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    colours = {"fluid": "tab:blue", "DSJ": "tab:orange", "SJ": "tab:red"}
    for row in table:
        if not main_variant(row["variant"]):
            continue
        ax.scatter(row["alpha"], row["phi"], color=colours[row["class"]], s=40)
        ax.annotate(row["arrested_after"], (row["alpha"], row["phi"]), fontsize=6,
                    xytext=(4, -3), textcoords="offset points")
    for (alpha, variant), j in jam.items():
        if main_variant(variant):
            ax.scatter(alpha, j["phi_c"], marker="_", color="k", s=200)
    for name, c in colours.items():
        ax.scatter([], [], color=c, label=name)
    ax.scatter([], [], marker="_", color="k", label=r"$\phi_c$ (fit)")
    ax.set_xlabel(r"$\alpha$")
    ax.set_ylabel(r"$\phi$")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig6_phase.png"), dpi=110)
    plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
