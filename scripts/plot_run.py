#!/usr/bin/python3
"""Figures of one `shearjam run` directory, in the style of the directional shear-jamming paper.

Usage: python3 scripts/plot_run.py RUN_DIR

Reads RUN_DIR/scene.ini, RUN_DIR/summary.csv and RUN_DIR/realization_NNN/{timeseries.csv,
summary.json, snapshots.xyz} and writes RUN_DIR/figures/:

  strain.png                  Fig. 1a-d: strain vs rescaled time <gammadot> t, slope guides
  orientation.png             Fig. 2: average direction theta (deg), lines at +-<theta> and 0
  nematic_order.png           Fig. 3: nematic order S2 with the steady <S2>
  pressure.png                Fig. 4: P_top/<P> and P_bottom/<P>, dashed line at 1
  contacts.png                Fig. 5: contacts per particle Z, steady <Z> and Z_c = 5.63
  configuration_flowing.png   Fig. 1e: a flowing configuration (forward phase) of realization 000
  configuration_final.png     Fig. 1f: the last configuration of realization 000

All realizations are overlaid in different colours; the pre-reversal region is shaded grey.
Exit status: 0 on success, 2 when RUN_DIR holds no realization data, 3 without matplotlib.
"""

import csv
import json
import math
import os
import sys

try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.colors import LinearSegmentedColormap, Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Ellipse, Polygon

    IMPORT_ERROR = None
except ImportError as err:  # reported (or worked around) in main()
    IMPORT_ERROR = err

SYSTEM_PYTHON = "/usr/bin/python3"
REEXEC_GUARD = "SHEARJAM_PLOT_REEXEC"

Z_C = 5.63  # steady-state shear-jamming contact number for alpha = 3 (Trulsson 2018)
Z_C_LABEL = r"$Z_c = 5.63$ ($\alpha = 3$, Trulsson 2018)"
MAX_CONTACTS = 8  # top of the contact colour scale of the configurations
PHASE_FORWARD, PHASE_REVERSED, PHASE_SECOND = 1, 2, 3
PHASE_NAMES = {0: "preparation", 1: "forward", 2: "reversed", 3: "second reversal"}
SHADE_COLOUR = "0.85"
WALL_COLOUR = "0.62"
BROWNS = ["#f1dcb8", "#d9a866", "#a86b2d", "#6e3f17", "#3a1f0b"]  # light -> dark brown
X_LABEL = r"rescaled time $\langle\dot\gamma\rangle\, t$  (reversal at 0)"
SERIES_COLUMNS = ["t", "strain", "shear_rate", "sigma", "pressure_top", "pressure_bottom", "phi",
                  "Z", "theta_deg", "theta_mean_deg", "S2", "max_overlap", "mean_overlap", "dt",
                  "phase", "rescaled_time"]
TIMESERIES_FIGSIZE = (6.4, 4.4)  # axes part; the legend goes to the right
DPI = 130


# ----------------------------------------------------------------------------------------------
# Reading a run directory


def to_float(value):
    """A float from a CSV/JSON value; NaN for missing, empty or non-numeric values."""
    if value is None:
        return math.nan
    if isinstance(value, bool):
        return float(value)
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def finite(value):
    return value is not None and isinstance(value, float) and math.isfinite(value)


def read_scene(run_dir):
    """scene.ini as a dict of strings ("key = value" lines, '#' comments); {} if absent."""
    scene = {}
    path = os.path.join(run_dir, "scene.ini")
    if not os.path.isfile(path):
        return scene
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if "=" in line:
                key, value = line.split("=", 1)
                scene[key.strip()] = value.strip()
    return scene


def read_summary_csv(run_dir):
    """summary.csv rows keyed by realization index; {} if absent."""
    rows = {}
    path = os.path.join(run_dir, "summary.csv")
    if not os.path.isfile(path):
        return rows
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            try:
                rows[int(row["realization"])] = row
            except (KeyError, TypeError, ValueError):
                continue
    return rows


def read_json(path):
    if not os.path.isfile(path):
        return {}
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as err:
        print(f"plot_run: ignoring unreadable {path}: {err}", file=sys.stderr)
        return {}
    return data if isinstance(data, dict) else {}


def read_timeseries(path):
    """timeseries.csv as a dict of float arrays (missing columns are NaN); None if no rows."""
    if not os.path.isfile(path):
        return None
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = [row for row in reader if row and any(v not in (None, "") for v in row.values())]
    if not rows:
        return None
    series = {c: np.array([to_float(r.get(c)) for r in rows]) for c in SERIES_COLUMNS}
    keep = np.isfinite(series["phase"]) & (series["phase"] >= PHASE_FORWARD)
    if not keep.any():
        return None
    return {c: v[keep] for c, v in series.items()}


def rescaled_time(series, summary):
    """The x axis <gammadot>(t - t_rev): the rescaled_time column, rebuilt if it is unusable."""
    x = series["rescaled_time"]
    if np.isfinite(x).all():
        return x
    rate = to_float(summary.get("mean_shear_rate"))
    t_rev = to_float(summary.get("reversal_time"))
    t = series["t"]
    reversed_rows = series["phase"] >= PHASE_REVERSED
    if not finite(t_rev):
        t_rev = float(t[reversed_rows][0]) if reversed_rows.any() else 0.0
    if not finite(rate) or rate == 0.0:
        forward = ~reversed_rows & np.isfinite(series["shear_rate"])
        rate = float(np.mean(np.abs(series["shear_rate"][forward]))) if forward.any() else 1.0
    return abs(rate) * (t - t_rev)


def read_realizations(run_dir):
    """Every realization_NNN directory with time-series rows, in index order."""
    summary_rows = read_summary_csv(run_dir)
    realizations = []
    names = sorted(n for n in os.listdir(run_dir) if n.startswith("realization_"))
    for name in names:
        folder = os.path.join(run_dir, name)
        try:
            index = int(name.split("_", 1)[1])
        except ValueError:
            continue
        if not os.path.isdir(folder):
            continue
        series = read_timeseries(os.path.join(folder, "timeseries.csv"))
        if series is None:
            print(f"plot_run: {name}: no time-series rows, skipped", file=sys.stderr)
            continue
        summary = read_json(os.path.join(folder, "summary.json"))
        row = summary_rows.get(index, {})
        for key in ("verdict", "mean_shear_rate", "mean_pressure", "mean_Z", "mean_theta_deg",
                    "mean_S2"):
            if summary.get(key) in (None, "") and row.get(key) not in (None, ""):
                summary[key] = row[key]
        verdict = str(summary.get("verdict") or "running")
        series["x"] = rescaled_time(series, summary)
        realizations.append({"index": index, "name": name, "folder": folder, "series": series,
                             "summary": summary, "verdict": verdict})
    return realizations


# ----------------------------------------------------------------------------------------------
# Snapshots (extended XYZ)


def parse_comment(line):
    """key=value pairs of an extended-XYZ comment line (values may be double-quoted)."""
    fields, i, n = {}, 0, len(line)
    while i < n:
        while i < n and line[i].isspace():
            i += 1
        start = i
        while i < n and line[i] not in "= \t":
            i += 1
        key = line[start:i]
        if i < n and line[i] == "=":
            i += 1
            if i < n and line[i] == '"':
                end = line.find('"', i + 1)
                end = n if end < 0 else end
                fields[key] = line[i + 1:end]
                i = end + 1
            else:
                start = i
                while i < n and not line[i].isspace():
                    i += 1
                fields[key] = line[start:i]
        elif key:
            fields[key] = ""
    return fields


def read_frames(path):
    """All complete frames of snapshots.xyz: dicts of L, H, time, strain and per-body arrays."""
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        lines = f.read().splitlines()
    frames, i = [], 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        try:
            count = int(lines[i].split()[0])
        except ValueError:
            print(f"plot_run: {path}: bad frame header at line {i + 1}; stopped reading",
                  file=sys.stderr)
            break
        body = lines[i + 2:i + 2 + count]
        if i + 1 >= len(lines) or len(body) < count:
            print(f"plot_run: {path}: truncated last frame ignored", file=sys.stderr)
            break
        header = parse_comment(lines[i + 1])
        lattice = [to_float(v) for v in header.get("Lattice", "").split()]
        species, values = [], []
        for line in body:
            parts = line.split()
            if len(parts) < 12:
                continue
            species.append(parts[0])
            values.append([to_float(v) for v in parts[1:12]])
        i += 2 + count
        if not values:
            continue
        v = np.array(values)
        frames.append({
            "L": lattice[0] if len(lattice) >= 9 else math.nan,
            "H": lattice[4] if len(lattice) >= 9 else math.nan,
            "time": to_float(header.get("Time")),
            "strain": to_float(header.get("Strain")),
            "wall": np.array([s == "W" for s in species]),
            "x": v[:, 0], "y": v[:, 1],
            "theta": 2.0 * np.arctan2(v[:, 5], v[:, 6]),
            "a": 2.0 * v[:, 7], "b": 2.0 * v[:, 8],
            "contacts": v[:, 10],
        })
    return frames


# ----------------------------------------------------------------------------------------------
# Shared drawing helpers


def short_number(text):
    """A scene value as written by shearjam (17 digits) shortened for a title: 0.85, not 0.8499..."""
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text


def scene_title(scene, quantity):
    parts = []
    if "shape" in scene:
        parts.append(scene["shape"])
    if "aspect_ratio" in scene:
        parts.append(rf"$\alpha = {short_number(scene['aspect_ratio'])}$")
    if "phi" in scene:
        parts.append(rf"$\phi = {short_number(scene['phi'])}$")
    return quantity + (" — " + ", ".join(parts) if parts else "")


def realization_colours(realizations):
    cmap = plt.get_cmap("tab10" if len(realizations) <= 10 else "turbo")
    count = max(len(realizations), 1)
    return [cmap(k % 10) if len(realizations) <= 10 else cmap(k / max(count - 1, 1))
            for k in range(len(realizations))]


def realization_label(real):
    return f"#{real['index']:03d}: {real['verdict']}"


def steady_value(realizations, key, column, transform=None):
    """Mean over realizations of summary[key]; fallback: the late forward-phase mean of column."""
    values = []
    for real in realizations:
        v = to_float(real["summary"].get(key))
        if not finite(v):
            s = real["series"]
            forward = np.flatnonzero(s["phase"] == PHASE_FORWARD)
            late = forward[len(forward) // 2:]
            data = s[column][late]
            data = data[np.isfinite(data)]
            v = float(np.mean(transform(data) if transform else data)) if data.size else math.nan
        if finite(v):
            values.append(v)
    return float(np.mean(values)) if values else math.nan


def shade_pre_reversal(ax, realizations):
    """Grey band over the forward (pre-reversal) part of the x range."""
    xs = [r["series"]["x"] for r in realizations]
    x_min = min(float(np.nanmin(x)) for x in xs)
    forward_ends = [float(np.nanmax(r["series"]["x"][r["series"]["phase"] == PHASE_FORWARD]))
                    for r in realizations if (r["series"]["phase"] == PHASE_FORWARD).any()]
    if not forward_ends:
        return
    reversed_any = any((r["series"]["phase"] >= PHASE_REVERSED).any() for r in realizations)
    x_end = 0.0 if reversed_any else max(forward_ends)
    ax.axvspan(x_min, x_end, color=SHADE_COLOUR, zorder=0, lw=0)
    if not reversed_any:
        ax.text(0.02, 0.97, "no reversal in this run", transform=ax.transAxes, va="top",
                fontsize=8, color="0.3")


def plot_series(ax, realizations, column, transform=None, style="-", with_label=True):
    """One line per realization; a dotted vertical mark where a second reversal starts."""
    for real, colour in zip(realizations, realization_colours(realizations)):
        s = real["series"]
        y = s[column] if transform is None else transform(real, s[column])
        ax.plot(s["x"], y, style, color=colour, lw=1.2,
                label=realization_label(real) if with_label else None)
        second = np.flatnonzero(s["phase"] == PHASE_SECOND)
        if second.size:
            ax.axvline(s["x"][second[0]], color=colour, ls=":", lw=1.0)


def finish(fig, ax, realizations, path, extra_handles=()):
    ax.set_xlabel(X_LABEL)
    handles, labels = ax.get_legend_handles_labels()
    if any((r["series"]["phase"] == PHASE_SECOND).any() for r in realizations):
        handles.append(Line2D([], [], color="0.3", ls=":", lw=1.0))
        labels.append("second reversal")
    for handle, label in extra_handles:
        handles.append(handle)
        labels.append(label)
    ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0, frameon=False, ncol=2 if len(labels) > 24 else 1)
    ax.margins(x=0.01)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    print(f"plot_run: wrote {path}")


def slope_triangle(ax, x0, y0, size, slope, label):
    """A right triangle whose hypotenuse has the given slope (+1 or -1), legs labelled 1."""
    if slope > 0:
        corners = [(x0, y0), (x0 + size, y0), (x0 + size, y0 + size)]
        vertical_leg_x = x0 + size
        ha = "left"
    else:
        corners = [(x0, y0), (x0 + size, y0), (x0, y0 + size)]
        vertical_leg_x = x0
        ha = "right"
    ax.add_patch(Polygon(corners, closed=True, fill=False, ec="k", lw=1.0, zorder=5))
    ax.text(x0 + 0.5 * size, y0, "1", ha="center", va="top", fontsize=8)
    ax.text(vertical_leg_x + (0.03 if slope > 0 else -0.03) * size, y0 + 0.5 * size, "1",
            ha=ha, va="center", fontsize=8)
    ax.text(x0 + 0.5 * size, y0 + 1.08 * size, label, ha="center", va="bottom", fontsize=8)


# ----------------------------------------------------------------------------------------------
# Figures 1-5: time series


def figure_strain(realizations, scene, out_dir):
    fig, ax = plt.subplots(figsize=TIMESERIES_FIGSIZE)
    shade_pre_reversal(ax, realizations)
    plot_series(ax, realizations, "strain")
    ax.set_ylabel(r"strain $\gamma$")
    ax.set_title(scene_title(scene, r"Strain $\gamma$"), fontsize=10)
    x = np.concatenate([r["series"]["x"] for r in realizations])
    y = np.concatenate([r["series"]["strain"] for r in realizations])
    phase = np.concatenate([r["series"]["phase"] for r in realizations])
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.any():
        y_lo, y_hi = float(y[ok].min()), float(y[ok].max())
        y_span = max(y_hi - y_lo, 1e-12)
        ax.set_ylim(y_lo - 0.05 * y_span, y_hi + 0.12 * y_span)
        forward = ok & (phase == PHASE_FORWARD)
        if forward.any():  # slope +1 before the reversal, below the rising curves
            lo, hi = float(x[forward].min()), float(x[forward].max())
            size = min(0.25 * (hi - lo), 0.3 * y_span)
            slope_triangle(ax, lo + 0.55 * (hi - lo), y_lo + 0.02 * y_span, size, +1, "slope 1")
        backward = ok & (phase == PHASE_REVERSED)
        if backward.any():  # slope -1 after the reversal
            lo, hi = float(x[backward].min()), float(x[backward].max())
            size = min(0.3 * (hi - lo), 0.3 * y_span)
            slope_triangle(ax, lo + 0.25 * (hi - lo), y_lo + 0.02 * y_span, size, -1, "slope -1")
    finish(fig, ax, realizations, os.path.join(out_dir, "strain.png"))


def figure_orientation(realizations, scene, out_dir):
    fig, ax = plt.subplots(figsize=TIMESERIES_FIGSIZE)
    shade_pre_reversal(ax, realizations)
    plot_series(ax, realizations, "theta_deg")
    theta = steady_value(realizations, "mean_theta_deg", "theta_deg")
    extra = []
    if finite(theta):
        for value in (theta, -theta):
            ax.axhline(value, color="k", ls="--", lw=1.0)
        extra.append((Line2D([], [], color="k", ls="--", lw=1.0),
                      rf"$\pm\langle\theta\rangle = \pm{abs(theta):.1f}^\circ$ (steady)"))
    ax.axhline(0.0, color="k", ls="-", lw=0.8)
    ax.set_ylabel(r"average direction $\theta_{\mathbf{e}\cdot\hat{\mathbf{y}}}$ (degrees)")
    ax.set_title(scene_title(scene, "Average particle direction"), fontsize=10)
    finish(fig, ax, realizations, os.path.join(out_dir, "orientation.png"), extra)


def figure_nematic(realizations, scene, out_dir):
    fig, ax = plt.subplots(figsize=TIMESERIES_FIGSIZE)
    shade_pre_reversal(ax, realizations)
    plot_series(ax, realizations, "S2")
    s2 = steady_value(realizations, "mean_S2", "S2")
    extra = []
    if finite(s2):
        ax.axhline(s2, color="k", ls="--", lw=1.0)
        extra.append((Line2D([], [], color="k", ls="--", lw=1.0),
                      rf"$\langle S_2\rangle = {s2:.2f}$ (steady)"))
    ax.set_ylim(0.0, 1.02)
    ax.set_ylabel(r"nematic order parameter $S_2$")
    ax.set_title(scene_title(scene, r"Nematic order $S_2$"), fontsize=10)
    finish(fig, ax, realizations, os.path.join(out_dir, "nematic_order.png"), extra)


def mean_pressure(real):
    """<P> of one realization: summary mean_pressure, else the late forward-phase wall mean."""
    p = to_float(real["summary"].get("mean_pressure"))
    if finite(p) and p != 0.0:
        return p
    s = real["series"]
    forward = np.flatnonzero(s["phase"] == PHASE_FORWARD)
    late = forward[len(forward) // 2:]
    data = 0.5 * (s["pressure_top"][late] + s["pressure_bottom"][late])
    data = data[np.isfinite(data)]
    return float(np.mean(data)) if data.size and np.mean(data) != 0.0 else math.nan


def figure_pressure(realizations, scene, out_dir):
    fig, ax = plt.subplots(figsize=TIMESERIES_FIGSIZE)
    shade_pre_reversal(ax, realizations)

    def rescale(real, values):
        return values / mean_pressure(real)

    plot_series(ax, realizations, "pressure_top", rescale, "-")
    plot_series(ax, realizations, "pressure_bottom", rescale, "--", with_label=False)
    ax.axhline(1.0, color="k", ls="--", lw=1.0)
    extra = [(Line2D([], [], color="0.3", ls="-"), "top wall"),
             (Line2D([], [], color="0.3", ls="--"), "bottom wall"),
             (Line2D([], [], color="k", ls="--", lw=1.0), r"$\langle P\rangle$ (steady)")]
    ax.set_ylabel(r"rescaled wall pressure $P/\langle P\rangle$")
    ax.set_title(scene_title(scene, "Wall pressure"), fontsize=10)
    finish(fig, ax, realizations, os.path.join(out_dir, "pressure.png"), extra)


def figure_contacts(realizations, scene, out_dir):
    fig, ax = plt.subplots(figsize=TIMESERIES_FIGSIZE)
    shade_pre_reversal(ax, realizations)
    plot_series(ax, realizations, "Z")
    z = steady_value(realizations, "mean_Z", "Z")
    extra = []
    if finite(z):
        ax.axhline(z, color="k", ls="--", lw=1.0)
        extra.append((Line2D([], [], color="k", ls="--", lw=1.0),
                      rf"$\langle Z\rangle = {z:.2f}$ (steady)"))
    ax.axhline(Z_C, color="red", ls="--", lw=1.2)
    extra.append((Line2D([], [], color="red", ls="--", lw=1.2), Z_C_LABEL))
    ax.set_ylabel(r"contacts per particle $Z$")
    ax.set_title(scene_title(scene, r"Contacts per particle $Z$"), fontsize=10)
    finish(fig, ax, realizations, os.path.join(out_dir, "contacts.png"), extra)


# ----------------------------------------------------------------------------------------------
# Figure 1e-f: configurations


def choose_frames(frames, real):
    """(flowing, final): the last forward-phase frame after the first one (else the middle
    frame), and the last frame."""
    t_rev = to_float(real["summary"].get("reversal_time"))
    s = real["series"]
    if not finite(t_rev) and (s["phase"] >= PHASE_REVERSED).any():
        t_rev = float(s["t"][s["phase"] >= PHASE_REVERSED][0])
    flowing = None
    if finite(t_rev):
        forward = [k for k, fr in enumerate(frames[1:], 1)
                   if finite(fr["time"]) and fr["time"] < t_rev]
        if forward:
            flowing = forward[-1]
    if flowing is None:
        flowing = len(frames) // 2
    return frames[flowing], frames[-1]


def sigma_at(real, time):
    """Sign of the applied stress at a snapshot time (nearest time-series row); 0 if unknown."""
    s = real["series"]
    if not finite(time) or not np.isfinite(s["t"]).any():
        return 0.0, "unknown phase"
    k = int(np.nanargmin(np.abs(s["t"] - time)))
    return float(np.sign(s["sigma"][k])) if np.isfinite(s["sigma"][k]) else 0.0, \
        PHASE_NAMES.get(int(s["phase"][k]), "")


def contact_colormap():
    return LinearSegmentedColormap.from_list("contacts_brown", BROWNS)


def frame_patches(frame, L):
    """Ellipses of a frame plus their periodic images across x = 0 and x = L."""
    patches, colours, walls = [], [], []
    for k in range(frame["x"].size):
        x, y = frame["x"][k], frame["y"][k]
        a, b = frame["a"][k], frame["b"][k]
        angle = math.degrees(frame["theta"][k])
        reach = 0.5 * max(a, b)
        shifts = [0.0]
        if finite(L):
            if x - reach < 0.0:
                shifts.append(L)
            if x + reach > L:
                shifts.append(-L)
        for shift in shifts:
            patches.append(Ellipse((x + shift, y), width=a, height=b, angle=angle))
            colours.append(frame["contacts"][k])
            walls.append(bool(frame["wall"][k]))
    return patches, np.array(colours), np.array(walls, dtype=bool)


def draw_configuration(frame, real, scene, what, path):
    L = frame["L"]
    if not finite(L):
        L = float(np.nanmax(frame["x"]) - np.nanmin(frame["x"]))
    patches, contacts, walls = frame_patches(frame, L)
    reach = 0.5 * np.maximum(frame["a"], frame["b"])
    y_lo = float(np.nanmin(frame["y"] - reach))
    y_hi = float(np.nanmax(frame["y"] + reach))
    height = y_hi - y_lo
    arrow_room = 0.08 * max(height, L) + 0.5 * float(np.nanmax(reach))
    width_in = 9.0
    height_in = min(max(width_in * (height + 2 * arrow_room) / L + 1.0, 2.5), 12.0)
    fig, ax = plt.subplots(figsize=(width_in, height_in))
    cmap = contact_colormap()
    norm = Normalize(0, MAX_CONTACTS)
    flowing = [p for p, w in zip(patches, walls) if not w]
    wall = [p for p, w in zip(patches, walls) if w]
    if wall:
        ax.add_collection(PatchCollection(wall, facecolor=WALL_COLOUR, edgecolor="0.35", lw=0.3))
    if flowing:
        ax.add_collection(PatchCollection(flowing, facecolor=cmap(norm(contacts[~walls])),
                                          edgecolor="#2a1505", lw=0.3))
    ax.set_xlim(0.0, L)
    ax.set_ylim(y_lo - arrow_room, y_hi + arrow_room)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ (flow direction)")
    ax.set_ylabel(r"$y$ (gradient direction)")
    direction, phase = sigma_at(real, frame["time"])
    if direction != 0.0:  # top wall driven along +sigma, bottom wall the other way
        span = 0.15 * L
        for y, sign in ((y_hi + 0.5 * arrow_room, direction), (y_lo - 0.5 * arrow_room, -direction)):
            x0 = 0.5 * L - 0.5 * sign * span
            ax.annotate("", xy=(x0 + sign * span, y), xytext=(x0, y),
                        arrowprops=dict(arrowstyle="-|>", lw=1.6, color="k"))
    mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    bar = fig.colorbar(mappable, ax=ax, fraction=0.03, pad=0.02)
    bar.set_label("contacts of a flowing particle")
    title = (f"{what} ({phase}), realization {real['index']:03d}: "
             f"t = {frame['time']:.4g}, strain $\\gamma$ = {frame['strain']:.3g}")
    ax.set_title(scene_title(scene, title), fontsize=9)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    print(f"plot_run: wrote {path}")


def figure_configurations(realizations, scene, out_dir):
    real = next((r for r in realizations if r["index"] == 0), realizations[0])
    path = os.path.join(real["folder"], "snapshots.xyz")
    frames = read_frames(path)
    if not frames:
        print(f"plot_run: {path}: no snapshot frames; configuration figures skipped")
        return
    flowing, final = choose_frames(frames, real)
    draw_configuration(flowing, real, scene, "Flowing configuration",
                       os.path.join(out_dir, "configuration_flowing.png"))
    draw_configuration(final, real, scene, "Final configuration",
                       os.path.join(out_dir, "configuration_final.png"))


# ----------------------------------------------------------------------------------------------


def ensure_matplotlib():
    """Without numpy/matplotlib, retry once under the system python3 (which has them)."""
    if IMPORT_ERROR is None:
        return
    here = os.path.realpath(sys.executable or "")
    if (os.path.exists(SYSTEM_PYTHON) and here != os.path.realpath(SYSTEM_PYTHON)
            and not os.environ.get(REEXEC_GUARD)):
        os.environ[REEXEC_GUARD] = "1"
        os.execv(SYSTEM_PYTHON, [SYSTEM_PYTHON] + sys.argv)
    print(f"plot_run: numpy and matplotlib are needed ({IMPORT_ERROR})", file=sys.stderr)
    sys.exit(3)


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    run_dir = argv[1]
    if not os.path.isdir(run_dir):
        print(f"plot_run: {run_dir}: not a directory", file=sys.stderr)
        return 2
    ensure_matplotlib()
    realizations = read_realizations(run_dir)
    if not realizations:
        print(f"plot_run: {run_dir}: no realization data (realization_NNN/timeseries.csv "
              "with rows); nothing to plot", file=sys.stderr)
        return 2
    scene = read_scene(run_dir)
    out_dir = os.path.join(run_dir, "figures")
    os.makedirs(out_dir, exist_ok=True)
    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10})
    figure_strain(realizations, scene, out_dir)
    figure_orientation(realizations, scene, out_dir)
    figure_nematic(realizations, scene, out_dir)
    figure_pressure(realizations, scene, out_dir)
    figure_contacts(realizations, scene, out_dir)
    figure_configurations(realizations, scene, out_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
