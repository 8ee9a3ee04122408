#!/usr/bin/python3
"""The phase diagram of a sweep: fluid, directional shear-jamming (DSJ) or shear-jamming (SJ) for
each (aspect_ratio, phi) point of DIR/collected.csv (written by `shearjam collect DIR`).

Per point, over its finished realizations:
  SJ     some realization arrested before the reversal (the forward flow stopped);
  DSJ    none arrested before the reversal, some arrested after it;
  fluid  none arrested, before or after the reversal.
The label is the fraction of arrested realizations (before or after the reversal). A point
whose runs all failed or have not finished is drawn as "no data". Other swept keys (wall_shape,
hydrodynamics, ...) give one panel per combination.

Usage: plot_phase_diagram.py DIR [--output FILE]   (default DIR/phase_diagram.png)
Prints one line per point: "aspect_ratio = A, phi = P: CLASS k/n arrested".
"""
import argparse
import collections
import csv
import os
import sys

BASE_COLUMNS = ("run_id", "point", "realization", "status", "run_seed", "realization_seed",
                "verdict", "arrested", "arrest_strain", "mean_shear_rate", "mean_pressure",
                "mean_Z", "mean_theta_deg", "mean_S2", "second_verdict", "reason")


def classify(verdicts):
    """(class, arrested, finished) of one point from its finished realizations' verdicts."""
    before = sum(1 for v in verdicts if v == "arrested before reversal")
    after = sum(1 for v in verdicts if v.startswith("arrested after"))
    if before:
        kind = "SJ"
    elif after:
        kind = "DSJ"
    else:
        kind = "fluid"
    return kind, before + after, len(verdicts)


def read_points(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no runs")
    for key in ("aspect_ratio", "phi", "status", "verdict"):
        if key not in rows[0]:
            raise SystemExit(f"{path}: no column '{key}' (write it with shearjam collect)")
    others = [c for c in rows[0].keys() if c not in BASE_COLUMNS and c not in ("aspect_ratio", "phi")]
    points = collections.OrderedDict()
    for r in rows:
        group = tuple((k, r[k]) for k in others)
        key = (group, float(r["aspect_ratio"]), float(r["phi"]))
        p = points.setdefault(key, {"verdicts": [], "failed": 0, "pending": 0})
        if r["status"] == "done":
            p["verdicts"].append(r["verdict"])
        elif r["status"] == "failed":
            p["failed"] += 1
        else:
            p["pending"] += 1
    return points


def describe(value):
    return f"{value:.10g}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("dir", help="sweep directory holding collected.csv")
    parser.add_argument("--output", help="figure file (default DIR/phase_diagram.png)")
    args = parser.parse_args()
    table = os.path.join(args.dir, "collected.csv")
    if not os.path.exists(table):
        raise SystemExit(f"{table} not found: run 'shearjam collect {args.dir}' first")
    points = read_points(table)

    lines = []
    for (group, alpha, phi), p in points.items():
        prefix = "".join(f"{k} = {v}, " for k, v in group)
        extra = []
        if p["failed"]:
            extra.append(f"{p['failed']} failed")
        if p["pending"]:
            extra.append(f"{p['pending']} unfinished")
        extra = f" ({', '.join(extra)})" if extra else ""
        if p["verdicts"]:
            kind, arrested, n = classify(p["verdicts"])
            p["class"], p["label"] = kind, f"{arrested}/{n}"
            lines.append(f"{prefix}aspect_ratio = {describe(alpha)}, phi = {describe(phi)}: "
                         f"{kind} {arrested}/{n} arrested{extra}")
        else:
            p["class"], p["label"] = None, "-"
            lines.append(f"{prefix}aspect_ratio = {describe(alpha)}, phi = {describe(phi)}: "
                         f"no data{extra}")
    print("\n".join(lines))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(collections.OrderedDict((g, None) for (g, _, _) in points).keys())
    fig, axes = plt.subplots(1, len(groups), figsize=(5.0 * len(groups), 4.2), squeeze=False)
    style = {"fluid": ("o", "tab:blue"), "DSJ": ("^", "tab:orange"), "SJ": ("s", "tab:red"),
             None: ("x", "0.5")}
    names = {"fluid": "fluid", "DSJ": "directional shear-jamming", "SJ": "shear-jamming",
             None: "no data"}
    for ax, group in zip(axes[0], groups):
        shown = set()
        for (g, alpha, phi), p in points.items():
            if g != group:
                continue
            marker, colour = style[p["class"]]
            label = names[p["class"]] if p["class"] not in shown else None
            shown.add(p["class"])
            ax.scatter([phi], [alpha], marker=marker, color=colour, s=80, label=label, zorder=3)
            ax.annotate(p["label"], (phi, alpha), textcoords="offset points", xytext=(6, 6),
                        fontsize=8)
        ax.set_xlabel(r"packing fraction $\phi$")
        ax.set_ylabel(r"aspect ratio $\alpha$")
        ax.set_title(", ".join(f"{k} = {v}" for k, v in group) or "phase diagram")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    output = args.output or os.path.join(args.dir, "phase_diagram.png")
    fig.savefig(output, dpi=120)
    print(f"wrote {output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
