#!/usr/bin/python3
"""LAMMPS data file of the spherocylinder peer scene (bench/peers/rods.in).

Usage: bench/peers/rods_data.py N OUT [--aspect 3] [--phi 0.84] [--seed 1]

N two-vertex rounded-polygon bodies (LAMMPS `atom_style body rounded/polygon`): 2D stadiums of
length a (tip to tip) uniform in [0.5, 1.5] and width b = a / alpha, i.e. a segment of length
a - b between the two vertices, rounded with diameter b. They sit on the lattice of shearjam's
scene (bench/peers/scene.hpp): cells of aspect alpha, about sqrt(N alpha) columns, angles jittered
by up to 0.1 rad, in a periodic box (triclinic, for fix deform) of packing fraction phi. The
lattice overlaps relax in the untimed warm-up run. Mass = area (density 1); the inertia tensor of
each body is that of its stadium approximated as a rectangle a x b, written in the space frame.
"""
import argparse, math, random


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('n', type=int)
    ap.add_argument('out')
    ap.add_argument('--aspect', type=float, default=3.0)
    ap.add_argument('--phi', type=float, default=0.84)
    ap.add_argument('--seed', type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    alpha = a.aspect
    lengths = [rng.uniform(0.5, 1.5) for _ in range(a.n)]

    def area(length):
        b = length / alpha
        return b * (length - b) + math.pi * b * b / 4.0

    total = sum(area(length) for length in lengths)
    nx = max(1, round(math.sqrt(a.n * alpha)))
    ny = (a.n + nx - 1) // nx
    cell_area = total / a.n / a.phi
    sx = math.sqrt(cell_area * alpha)
    lx = nx * sx
    ly = total / a.phi / lx
    sy = ly / ny
    with open(a.out, 'w') as f:
        f.write('shearjam spherocylinder peer scene: %d rods, alpha %g, phi %g\n\n' %
                (a.n, alpha, a.phi))
        f.write('%d atoms\n%d bodies\n1 atom types\n' % (a.n, a.n))
        f.write('0 %.12g xlo xhi\n0 %.12g ylo yhi\n-0.5 0.5 zlo zhi\n0 0 0 xy xz yz\n\n' % (lx, ly))
        f.write('Atoms\n\n')
        for i, length in enumerate(lengths):
            cx, cy = i % nx, i // nx
            f.write('%d 1 1 %.12g %.12g %.12g 0\n' % (i + 1, area(length), (cx + 0.5) * sx,
                                                     (cy + 0.5) * sy))
        f.write('\nBodies\n\n')
        for i, length in enumerate(lengths):
            b = length / alpha
            th = rng.uniform(-0.1, 0.1)
            c, s = math.cos(th), math.sin(th)
            m = area(length)
            i_along, i_across = m * b * b / 12.0, m * length * length / 12.0
            ixx = i_along * c * c + i_across * s * s
            iyy = i_along * s * s + i_across * c * c
            ixy = (i_along - i_across) * c * s
            h = 0.5 * (length - b)
            f.write('%d 1 13\n2\n' % (i + 1))
            f.write('%.12g %.12g %.12g %.12g 0 0\n' % (ixx, iyy, ixx + iyy, ixy))
            f.write('%.12g %.12g 0\n%.12g %.12g 0\n' % (h * c, h * s, -h * c, -h * s))
            f.write('%.12g\n' % b)


if __name__ == '__main__':
    main()
