#!/usr/bin/python3
"""Check of scripts/plot_run.py on synthetic run directories.

Usage: python3 tests/plot_script_check.py PATH/TO/plot_run.py

Builds, in a temporary folder, run directories in the exact layout `shearjam run` writes:
  full/       two realizations (000 arrested upon reversal then flowing after a second
              reversal, 001 flowing), snapshots of ~20 ellipses plus wall particles with one
              ellipse across the periodic seam;
  no_reversal/ one realization with forward rows only and an empty snapshots.xyz;
  empty/      no realization data.
Runs the script on each and asserts the PNGs it must (and must not) write and the exit status.
Exit 0 on success, 1 with a message on failure, 77 (skipped) if matplotlib is missing.
"""

import math
import os
import random
import struct
import subprocess
import sys
import tempfile

SKIP = 77
EXPECTED_SERIES = ["strain.png", "orientation.png", "nematic_order.png", "pressure.png",
                   "contacts.png"]
EXPECTED_CONFIG = ["configuration_flowing.png", "configuration_final.png"]
MIN_PNG_BYTES = 8000
MIN_PNG_SIDE = 200
TIMESERIES_HEADER = ("t,strain,shear_rate,sigma,pressure_top,pressure_bottom,phi,Z,theta_deg,"
                     "theta_mean_deg,S2,max_overlap,mean_overlap,dt,phase,rescaled_time")
SUMMARY_HEADER = ("realization,seed,verdict,arrested,arrest_strain,mean_shear_rate,mean_pressure,"
                  "mean_Z,mean_theta_deg,mean_S2,second_verdict")
XYZ_PROPERTIES = ("Properties=species:S:1:pos:R:3:orientation:R:4:aspherical_shape:R:3:"
                  "contacts:I:1")
RATE = 0.003      # <gammadot>
L, H = 40.0, 16.0  # periodic length and wall separation of the synthetic cell


class CheckFailed(Exception):
    pass


def check(condition, message):
    if not condition:
        raise CheckFailed(message)


# ----------------------------------------------------------------------------------------------
# Synthetic run directories


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


def scene_ini(realizations):
    return ("# synthetic scene for plot_script_check\nshape = ellipse\naspect_ratio = 3\n"
            f"wall_shape = same\nparticles = 20\nphi = 0.877\nrealizations = {realizations}\n"
            "seed = 1\n")


def timeseries_rows(arrested, reversal=True, second_reversal=False):
    """Rows of a run: forward for 4 strains, then (if reversal) 3 strain units of rescaled time
    reversed, then (if second_reversal) 2 more with sigma flipped back."""
    sigma, p_mean, z_mean, theta_mean, s2_mean = 0.05, 2.0, 4.9, 60.0, 0.9
    t_rev = 4.0 / RATE
    rows = []
    dx = 0.05
    n_forward = int(round(4.0 / dx))
    n_reversed = int(round(3.0 / dx)) if reversal else 0
    n_second = int(round(2.0 / dx)) if second_reversal else 0
    strain = 0.0
    for k in range(n_forward + n_reversed + n_second + 1):
        x = -4.0 + k * dx
        t = t_rev + x / RATE
        if k <= n_forward:
            phase, rate, s = 1, RATE, sigma
            theta, s2, z, bump = theta_mean, s2_mean, z_mean, 0.0
        elif k <= n_forward + n_reversed:
            phase, s = 2, -sigma
            if arrested:
                rate = -RATE * math.exp(-x / 0.7)
                theta, s2 = theta_mean * math.exp(-x / 0.8) + 8.0, 0.9 - 0.6 * (1 - math.exp(-x))
                z, bump = z_mean + 1.0 * (1 - math.exp(-x)), 1.8 * (1 - math.exp(-x))
            else:
                rate = -RATE * (1.0 - 0.5 * math.exp(-x))
                theta = theta_mean * math.cos(math.pi * min(x / 3.0, 1.0))
                s2 = s2_mean - 0.6 * math.exp(-((x - 1.5) / 0.6) ** 2)
                z = z_mean + 0.6 * math.exp(-((x - 1.5) / 0.6) ** 2)
                bump = 1.0 * math.exp(-((x - 1.5) / 0.6) ** 2)
        else:
            phase, s, rate = 3, sigma, RATE * (1.0 - math.exp(-(x - 3.0) / 0.3))
            theta, s2, z, bump = 20.0 + 40.0 * (1 - math.exp(-(x - 3.0))), 0.5, 5.2, 0.5
        if k > 0:
            strain += rate * dx / RATE
        wobble = 0.03 * math.sin(7.0 * x)
        p_top = p_mean * (1.0 + bump + wobble)
        p_bottom = p_mean * (1.0 + bump - wobble)
        rows.append(f"{t:.6g},{strain:.6g},{rate:.6g},{s:.6g},{p_top:.6g},{p_bottom:.6g},0.877,"
                    f"{z + wobble:.6g},{theta + 3 * wobble:.6g},{theta:.6g},{s2 + 0.2 * wobble:.6g},"
                    f"0.01,0.002,0.01,{phase},{x:.6g}")
    return rows, t_rev


def xyz_frame(rng, time, strain, seam=True):
    """~20 flowing ellipses (one across x = L) between two rows of wall ellipses."""
    lines = []
    bodies = []
    for i in range(20):
        x = (i % 5) * L / 5 + rng.uniform(2.0, 6.0)
        y = 3.0 + (i // 5) * (H - 6.0) / 3
        if seam and i == 4:
            x = L - 0.4  # straddles the periodic seam
        theta = math.radians(rng.uniform(-80.0, 80.0))
        bodies.append(("P", x % L, y, theta, 3.0, 1.0, rng.randint(0, 8)))
    for w in range(16):
        x = (w % 8 + 0.5) * L / 8
        y = 0.5 if w < 8 else H - 0.5
        bodies.append(("W", x, y, math.radians(rng.uniform(-90.0, 90.0)), 3.0, 1.0, 0))
    lines.append(str(len(bodies)))
    lines.append(f'Lattice="{L} 0 0 0 {H} 0 0 0 1" {XYZ_PROPERTIES} Time={time:.8g} '
                 f'Strain={strain:.6g} pbc="T F F"')
    for sp, x, y, th, a, b, c in bodies:
        lines.append(f"{sp} {x:.6f} {y:.6f} 0 0 0 {math.sin(0.5 * th):.6f} "
                     f"{math.cos(0.5 * th):.6f} {0.5 * a} {0.5 * b} {0.5 * b} {c}")
    return "\n".join(lines) + "\n"


def summary_json(verdict, arrested, arrest_strain, t_rev):
    return ("{\n"
            f'  "verdict": "{verdict}",\n  "arrested": {str(arrested).lower()},\n'
            f'  "arrest_strain": {arrest_strain},\n  "mean_shear_rate": {RATE},\n'
            '  "mean_pressure": 2.0,\n  "mean_Z": 4.9,\n  "mean_theta_deg": 60.0,\n'
            f'  "mean_S2": 0.9,\n  "sigma": 0.05,\n  "reversal_time": {t_rev}\n}}\n')


def make_full_run(root):
    run = os.path.join(root, "full")
    write(os.path.join(run, "scene.ini"), scene_ini(2))
    rng = random.Random(7)
    specs = [("arrested after strain 0.62", True, 0.62, "flowing"),
             ("flowing", False, 0.0, "")]
    summary = [SUMMARY_HEADER]
    for k, (verdict, arrested, arrest_strain, second) in enumerate(specs):
        folder = os.path.join(run, f"realization_{k:03d}")
        rows, t_rev = timeseries_rows(arrested, reversal=True, second_reversal=arrested)
        write(os.path.join(folder, "timeseries.csv"), "\n".join([TIMESERIES_HEADER] + rows) + "\n")
        write(os.path.join(folder, "summary.json"),
              summary_json(verdict, arrested, arrest_strain, t_rev))
        frames = [xyz_frame(rng, t_rev * f, 4.0 * f) for f in (0.0, 0.5, 0.9)]
        frames.append(xyz_frame(rng, t_rev * 1.5, 3.4))
        write(os.path.join(folder, "snapshots.xyz"), "".join(frames))
        summary.append(f"{k},{100 + k},{verdict},{int(arrested)},{arrest_strain},{RATE},2.0,4.9,"
                       f"60.0,0.9,{second}")
    write(os.path.join(run, "summary.csv"), "\n".join(summary) + "\n")
    return run


def make_no_reversal_run(root):
    run = os.path.join(root, "no_reversal")
    write(os.path.join(run, "scene.ini"), scene_ini(1))
    folder = os.path.join(run, "realization_000")
    rows, t_rev = timeseries_rows(False, reversal=False)
    write(os.path.join(folder, "timeseries.csv"), "\n".join([TIMESERIES_HEADER] + rows) + "\n")
    write(os.path.join(folder, "summary.json"), summary_json("flowing", False, 0.0, t_rev))
    write(os.path.join(folder, "snapshots.xyz"), "")
    return run


def make_empty_run(root):
    run = os.path.join(root, "empty")
    write(os.path.join(run, "scene.ini"), scene_ini(1))
    write(os.path.join(run, "realization_000", "timeseries.csv"), TIMESERIES_HEADER + "\n")
    return run


# ----------------------------------------------------------------------------------------------
# Checks


def check_png(path):
    check(os.path.isfile(path), f"missing figure {path}")
    size = os.path.getsize(path)
    check(size >= MIN_PNG_BYTES, f"{path}: only {size} bytes")
    with open(path, "rb") as f:
        head = f.read(24)
    check(head[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG (bad signature)")
    check(head[12:16] == b"IHDR", f"{path}: not a PNG (no IHDR chunk)")
    width, height = struct.unpack(">II", head[16:24])
    check(width >= MIN_PNG_SIDE and height >= MIN_PNG_SIDE,
          f"{path}: implausible size {width}x{height}")
    import matplotlib.image
    pixels = matplotlib.image.imread(path)
    check(pixels.shape[0] == height and pixels.shape[1] == width, f"{path}: does not decode")
    check(float(pixels.std()) > 0.01, f"{path}: blank image")


def run_script(script, run_dir):
    proc = subprocess.run([sys.executable, script, run_dir], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, universal_newlines=True, timeout=300)
    return proc.returncode, proc.stdout


def check_all(script, root):
    run = make_full_run(root)
    rc, out = run_script(script, run)
    check(rc == 0, f"plot_run.py failed on the two-realization run (exit {rc}):\n{out}")
    for name in EXPECTED_SERIES + EXPECTED_CONFIG:
        check_png(os.path.join(run, "figures", name))

    run = make_no_reversal_run(root)
    rc, out = run_script(script, run)
    check(rc == 0, f"plot_run.py failed on a run without reversal (exit {rc}):\n{out}")
    for name in EXPECTED_SERIES:
        check_png(os.path.join(run, "figures", name))
    for name in EXPECTED_CONFIG:
        check(not os.path.exists(os.path.join(run, "figures", name)),
              f"{name} written although snapshots.xyz is empty")
    check("snapshot" in out, f"no message about the skipped configuration figures:\n{out}")

    run = make_empty_run(root)
    rc, out = run_script(script, run)
    check(rc != 0, f"plot_run.py exited 0 on a directory without realization data:\n{out}")
    check("no realization data" in out, f"no clear message for the empty directory:\n{out}")
    rc, out = run_script(script, os.path.join(root, "does_not_exist"))
    check(rc != 0, "plot_run.py exited 0 on a missing directory")


def main(argv):
    if len(argv) != 2:
        print("usage: plot_script_check.py PATH/TO/plot_run.py", file=sys.stderr)
        return 1
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as err:
        print(f"plot_script_check: skipped: {sys.executable} lacks matplotlib/numpy ({err})")
        return SKIP
    script = os.path.abspath(argv[1])
    if not os.path.isfile(script):
        print(f"plot_script_check: FAILED: {script} not found")
        return 1
    keep = os.environ.get("PLOT_SCRIPT_CHECK_KEEP")  # a folder to keep the outputs in
    try:
        if keep:
            os.makedirs(keep, exist_ok=True)
            check_all(script, keep)
        else:
            with tempfile.TemporaryDirectory(prefix="plot_script_check_") as root:
                check_all(script, root)
    except CheckFailed as err:
        print(f"plot_script_check: FAILED: {err}")
        return 1
    print("plot_script_check: OK (all figures written and valid; empty run rejected)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
