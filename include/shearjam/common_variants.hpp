// Named compositions for the common cases: the paper's scene, its robustness variants and the
// single-particle checks. Each is one line; a variant of your own is one more such line.
#pragma once

#include <policies/boundary/rough_walls.hpp>
#include <policies/boundary/unbounded.hpp>
#include <policies/contact/hertzian.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/lubrication.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/integrator/semi_implicit_euler.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/newtonian_system.hpp>
#include <shearjam/simulation.hpp>

namespace shearjam {

// The paper: frictionless ellipses between rough ellipse walls, Hookean contacts, Stokes drag,
// explicit Euler at 0.2 t_c (docs/accuracy.md).
using PaperEllipses = Simulation<Ellipse, Hookean, StokesDrag, RoughWalls<Ellipse>, Euler>;
// alpha = 1 (Fig. S1): the disc variant, with closed-form contacts and no torque work.
using PaperDiscs = Simulation<Disc, Hookean, StokesDrag, RoughWalls<Disc>, Euler>;
// Wall roughness (Fig. S4): ellipse walls with flowing discs, disc walls with flowing ellipses.
using DiscsInEllipseWalls = Simulation<Disc, Hookean, StokesDrag, RoughWalls<Ellipse>, Euler>;
using EllipsesInDiscWalls = Simulation<Ellipse, Hookean, StokesDrag, RoughWalls<Disc>, Euler>;
// Lubrication (Fig. S3): Newtonian dynamics at a Stokes number, drag and lubrication implicit.
using LubricatedEllipses =
    NewtonianSimulation<Ellipse, Hookean, Lubrication, RoughWalls<Ellipse>, SemiImplicitEuler>;
// The paper's outlook: spherocylinders.
using Spherocylinders =
    Simulation<Spherocylinder, Hookean, StokesDrag, RoughWalls<Spherocylinder>, Euler>;
// Single particles in unbounded shear (Jeffery orbits), with a tight adaptive stepper.
using FreeEllipses = Simulation<Ellipse, Hookean, StokesDrag, Unbounded, Dopri5>;

}  // namespace shearjam
