#!/usr/bin/python3
"""Peer benchmark: LAMMPS and shearjam on equivalent sheared disc scenes, in one invocation.

Usage: bench/peers/run_peers.py [--build build-perf] [--sizes 900,10000,100000] [--repeat 2]
                               [--rod-sizes 900,10000] [--shapes Discs,Spherocylinders,Ellipses]

For each N it runs LAMMPS (bench/peers/discs.in, serial `lmp`) and shearjam's peer_bench
(bench/peer_bench.cpp: Euler, one force evaluation per step) and prints the time per
particle-step of each and their ratio. The machine may be shared: both wall time and CPU time
are reported (LAMMPS: "Loop time" times its "% CPU use"; shearjam: Google Benchmark's process
CPU time), with the load average before each run. Ratios are taken within one repeat.
The shearjam scene also reports spherocylinders and ellipses (alpha = 3) and two threads.
With --repeat > 1 a last disc table gives each code's median over the repeats and the ratio of
the medians (the VM's speed drifts for minutes at a time, so single rows scatter).
Spherocylinders are also compared with LAMMPS body/rounded/polygon two-vertex rods (rods.in,
rods_data.py) at --rod-sizes.
A last table gives the targets between shearjam's own runs (ellipses over discs, N = 1e4 and
1e5 over 900, one thread over two) as ratios measured in one process, the two runs' rounds
alternating (peer_bench's EllipsesOverDiscs, DiscsOver900, TwoThreadsOverOne): the rows above
come from runs minutes apart, which the VM's drift makes scatter (--no-own-ratios skips it).
"""
import argparse, json, os, re, subprocess, sys, tempfile
from statistics import median

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GRID = {900: (30, 30), 10000: (100, 100), 100000: (400, 250)}
# Untimed warm-up, the same for every N and for both codes: a strain of 0.05 (gammadot 0.05,
# dt 2e-4), as bench/peers/scene.hpp's warm_up_steps (the flow is settled after it); shearjam()
# stops the driver when peer_bench reports another value.
WARM_STEPS = 5000


def load():
    return open('/proc/loadavg').read().split()[0]


def lammps(n):
    nx, ny = GRID[n]
    steps = max(400, int(1e7 / n))
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, 'screen')
        subprocess.run(['lmp', '-in', os.path.join(HERE, 'discs.in'), '-var', 'nx', str(nx),
                        '-var', 'ny', str(ny), '-var', 'warm', str(WARM_STEPS), '-var', 'steps',
                        str(steps), '-log', 'none', '-screen', out], check=True, cwd=d,
                       env=dict(os.environ, OMP_NUM_THREADS='1'))
        text = open(out).read()
    return parse_lammps(text)


def lammps_rods(n):
    """LAMMPS body/rounded/polygon rods (bench/peers/rods.in on rods_data.py's lattice)."""
    steps = max(200, int(2e6 / n))
    with tempfile.TemporaryDirectory() as d:
        data = os.path.join(d, 'data.rods')
        subprocess.run([sys.executable, os.path.join(HERE, 'rods_data.py'), str(n), data],
                       check=True)
        out = os.path.join(d, 'screen')
        subprocess.run(['lmp', '-in', os.path.join(HERE, 'rods.in'), '-var', 'data', data,
                        '-var', 'warm', str(WARM_STEPS), '-var', 'steps', str(steps),
                        '-log', 'none', '-screen', out], check=True, cwd=d,
                       env=dict(os.environ, OMP_NUM_THREADS='1'))
        text = open(out).read()
    return parse_lammps(text)


def parse_lammps(text):
    loops = re.findall(r'Loop time of ([0-9.e+-]+) on 1 procs for (\d+) steps with (\d+) atoms',
                       text)
    cpu = re.findall(r'([0-9.]+)% CPU use', text)
    neighs = re.findall(r'Ave neighs/atom = ([0-9.]+)', text)
    builds = re.findall(r'Neighbor list builds = (\d+)', text)
    t, s, atoms = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2])
    wall = t / (s * atoms) * 1e9
    return {'wall_ns': wall, 'cpu_ns': wall * float(cpu[-1]) / 100.0, 'atoms': atoms,
            'pairs_per_particle': float(neighs[-1]),
            'rebuild_every': s / max(1, int(builds[-1]))}


def shearjam(build, name, n, threads):
    exe = os.path.join(build, 'bench', 'peer_bench')
    with tempfile.NamedTemporaryFile(suffix='.json') as f:
        subprocess.run([exe, f'--benchmark_filter=^{name}/{n}/{threads}/', '--benchmark_out=' +
                        f.name, '--benchmark_out_format=json'], check=True,
                       stdout=subprocess.DEVNULL)
        b = json.load(open(f.name))['benchmarks'][0]
    if int(b['warm_up_steps']) != WARM_STEPS:
        sys.exit(f'run_peers.py: WARM_STEPS = {WARM_STEPS} but {exe} warms up for '
                 f'{int(b["warm_up_steps"])} steps (bench/peers/scene.hpp warm_up_steps): the two '
                 'codes would time different flows; make them equal')
    wall = 1e9 / b['items_per_second']
    return {'wall_ns': wall, 'cpu_ns': wall * b['cpu_time'] / b['real_time'],
            'pairs_per_particle': b['pairs_per_particle'],
            'rebuild_every': b['rebuild_every']}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--build', default=os.path.join(ROOT, 'build-perf'))
    ap.add_argument('--sizes', default='900,10000,100000')
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--shapes', default='Discs,Spherocylinders,Ellipses')
    ap.add_argument('--rod-sizes', default='900,10000',
                    help='N of the spherocylinder scene against LAMMPS body/rounded/polygon '
                    '(empty: none)')
    ap.add_argument('--no-own-ratios', dest='own_ratios', action='store_false',
                    help="skip the ratios between shearjam's own runs (ellipses / discs, "
                    'N = 1e5 / 900, one / two threads), measured in one process')
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(',') if s]
    print('| repeat | N | load | LAMMPS ns/pstep wall (cpu) | shearjam discs 1 thr wall (cpu) '
          '| ratio wall (cpu) | shearjam 2 thr wall | speed-up 2/1 wall | pairs/particle '
          'LAMMPS, shearjam | steps/rebuild LAMMPS, shearjam |')
    print('|' + '---|' * 10)
    other = []
    discs = {}  # n -> [(LAMMPS, shearjam 1 thread, shearjam 2 threads)] over the repeats
    for r in range(a.repeat):
        for n in sizes:
            ld = load()
            lm = lammps(n)
            s1 = shearjam(a.build, 'Discs', n, 1)
            s2 = shearjam(a.build, 'Discs', n, 2)
            discs.setdefault(n, []).append((lm, s1, s2))
            print(f"| {r} | {n} | {ld} | {lm['wall_ns']:.1f} ({lm['cpu_ns']:.1f}) | "
                  f"{s1['wall_ns']:.1f} ({s1['cpu_ns']:.1f}) | "
                  f"{s1['wall_ns'] / lm['wall_ns']:.2f} ({s1['cpu_ns'] / lm['cpu_ns']:.2f}) | "
                  f"{s2['wall_ns']:.1f} | {s1['wall_ns'] / s2['wall_ns']:.2f} | "
                  f"{lm['pairs_per_particle']:.2f}, {s1['pairs_per_particle']:.2f} | "
                  f"{lm['rebuild_every']:.0f}, {s1['rebuild_every']:.0f} |", flush=True)
            for shape in a.shapes.split(','):
                if shape == 'Discs':
                    continue
                sh = shearjam(a.build, shape, n, 1)
                other.append((r, n, shape, load(), sh, s1))
    if a.repeat > 1:
        # The VM's speed drifts by up to 1.5x for minutes at a time, so one repeat's ratio can
        # be far from another's: the medians over the repeats (each code's own), and the ratio
        # of the medians, say more than any single row.
        print()
        print('| N | repeats | LAMMPS median wall (min) | shearjam 1 thr median (min) | '
              'ratio of medians | shearjam 2 thr median | speed-up 2/1 of medians |')
        print('|' + '---|' * 7)
        for n in sizes:
            rows = discs[n]
            lm = [x[0]['wall_ns'] for x in rows]
            one = [x[1]['wall_ns'] for x in rows]
            two = [x[2]['wall_ns'] for x in rows]
            print(f"| {n} | {len(rows)} | {median(lm):.1f} ({min(lm):.1f}) | "
                  f"{median(one):.1f} ({min(one):.1f}) | {median(one) / median(lm):.2f} | "
                  f"{median(two):.1f} | {median(one) / median(two):.2f} |", flush=True)
    rod_sizes = [int(v) for v in a.rod_sizes.split(',') if v]
    if rod_sizes:
        print()
        print('| repeat | N | load | LAMMPS body rods ns/pstep wall (cpu) | shearjam '
              'spherocylinders 1 thr wall (cpu) | ratio wall (cpu) | target | pairs/particle '
              'LAMMPS, shearjam | steps/rebuild LAMMPS, shearjam |')
        print('|' + '---|' * 9)
    for r in range(a.repeat):
        for n in rod_sizes:
            ld = load()
            lm = lammps_rods(n)
            sh = shearjam(a.build, 'Spherocylinders', n, 1)
            print(f"| {r} | {n} | {ld} | {lm['wall_ns']:.1f} ({lm['cpu_ns']:.1f}) | "
                  f"{sh['wall_ns']:.1f} ({sh['cpu_ns']:.1f}) | "
                  f"{sh['wall_ns'] / lm['wall_ns']:.2f} ({sh['cpu_ns'] / lm['cpu_ns']:.2f}) | "
                  f"<= 0.33 | {lm['pairs_per_particle']:.2f}, {sh['pairs_per_particle']:.2f} | "
                  f"{lm['rebuild_every']:.0f}, {sh['rebuild_every']:.0f} |", flush=True)
    print()
    print('| repeat | N | shape (alpha 3) | load | shearjam 1 thr wall (cpu) ns/pstep | '
          'vs shearjam discs, cpu |')
    print('|' + '---|' * 6)
    for r, n, shape, ld, sh, s1 in other:
        print(f"| {r} | {n} | {shape} | {ld} | {sh['wall_ns']:.1f} ({sh['cpu_ns']:.1f}) | "
              f"{sh['cpu_ns'] / s1['cpu_ns']:.2f} |")
    if a.own_ratios:
        own_ratios(a.build)


def own_ratios(build):
    """The targets between shearjam's own runs, each pair of runs alternated in one process."""
    exe = os.path.join(build, 'bench', 'peer_bench')
    with tempfile.NamedTemporaryFile(suffix='.json') as f:
        subprocess.run([exe, '--benchmark_filter=^(EllipsesOverDiscs|DiscsOver900|'
                        'TwoThreadsOverOne)/', '--benchmark_out=' + f.name,
                        '--benchmark_out_format=json'], check=True, stdout=subprocess.DEVNULL)
        rows = json.load(open(f.name))['benchmarks']
    print()
    print('| ratio, in one process (rounds alternating) | N | first ns/pstep | second ns/pstep | '
          'ratio | target | rounds |')
    print('|' + '---|' * 7)
    what = {'EllipsesOverDiscs': ('ellipses / discs', 'discs_ns', 'ellipses_ns', '<= 4'),
            'DiscsOver900': ('discs at N / discs at 900', 'n900_ns', 'large_ns', '<= 1.5 at 1e5'),
            'TwoThreadsOverOne': ('one thread / two threads', 'two_threads_ns', 'one_thread_ns',
                                  '>= 1.7')}
    for b in rows:
        name, n = b['name'].split('/')[:2]
        label, first, second, target = what[name]
        print(f"| {label} | {n} | {b[first]:.1f} | {b[second]:.1f} | {b['ratio']:.2f} | "
              f"{target} | {int(b['rounds'])} |", flush=True)


if __name__ == '__main__':
    sys.exit(main())
