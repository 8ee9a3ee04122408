// Simulation<Shape, ContactLaw, Hydrodynamics, Boundary, Integrator[, System]>: a composed run.
// System defaults to the overdamped right-hand side; NewtonianSystem (newtonian_system.hpp) is the
// other host, with particle mass and lubrication.
//
// It owns the system (the right-hand side), the state, the time and the stepper, and advances
// them segment by segment: advance_to(t) steps until exactly t, keeping the neighbour list valid
// between steps. A change of driving (a reversal sigma -> -sigma) is a discontinuity: the
// stepper is restarted there (set_driving).
#pragma once

#include <policies/integrator/integrator_concept.hpp>
#include <shearjam/overdamped_system.hpp>
#include <type_traits>

namespace shearjam {

template <ShapePolicy Shape, ContactLawPolicy ContactLaw, HydrodynamicsPolicy Hydrodynamics,
          BoundaryPolicy Boundary, IntegratorPolicy Integrator,
          class System = OverdampedSystem<Shape, ContactLaw, Hydrodynamics, Boundary>>
class Simulation {
 public:
  // ---- the table of contents of a run --------------------------------------------------------
  using shape_type = Shape;                               // flowing particles
  using contact_law_type = ContactLaw;                    // overlap -> normal force
  using hydrodynamics_type = Hydrodynamics;               // forces -> velocities
  using boundary_type = Boundary;                         // walls (or none), periodic in x
  using wall_shape_type = typename Boundary::wall_shape;  // shape of the wall particles
  using integrator_type = Integrator;                     // odeint stepper policy
  using system_type = System;                             // the right-hand side
  using particles_type = typename system_type::particles_type;
  using stepping_type = typename Integrator::stepping;  // one accepted step at a time
  using state_type = shearjam::state_type;              // flat (x, y, theta)... (+ walls)

  Simulation(system_type system, state_type x0, IntegratorSettings settings, double t0 = 0.0)
      : system_(std::move(system)),
        x_(std::move(x0)),
        t_(t0),
        stepping_(settings),
        settings_(settings) {
    if (x_.size() != system_.state_size())
      throw std::invalid_argument("initial state has the wrong size");
    system_.force_rebuild(x_);
  }

  /// Step until the time is exactly t_end. Returns the number of steps taken.
  long advance_to(double t_end) {
    long taken = 0;
    while (t_ < t_end) {
      if constexpr (requires { stepping_.lead_state(x_); })
        system_.refresh_neighbours(stepping_.lead_state(x_));
      else
        system_.refresh_neighbours(x_);
      stepping_.step(system_, x_, t_, t_end);
      ++taken;
    }
    steps_ += taken;
    return taken;
  }

  /// Change the driving; the right-hand side jumps, so the stepper restarts here. The same
  /// driving again is no change: the stepper keeps its memory (so a run resumed inside a phase,
  /// which sets its phase's driving again, steps as the uninterrupted run did).
  void set_driving(const Driving& d) {
    if (d == system_.driving()) return;
    system_.set_driving(d);
    stepping_.reset();
  }
  /// Replace the state (e.g. after a change made from outside); restarts the stepper.
  void set_state(state_type x) {
    x_ = std::move(x);
    system_.force_rebuild(x_);
    stepping_.reset();
  }

  /// Continue from a checkpoint: state, time, step count, driving, the next step size, the
  /// neighbour list and the stepper's memory exactly as they were (bit-identical continuation
  /// for the fixed steppers and for the steppers that remember, RemembersSteps).
  void restore(state_type x, double t, long steps, const Driving& d, double next_dt,
               NeighbourList::Snapshot neighbours, const SteppingMemory& memory = {}) {
    x_ = std::move(x);
    t_ = t;
    steps_ = steps;
    system_.set_driving(d);
    system_.neighbours().restore(std::move(neighbours));
    stepping_.reset();
    stepping_.set_next_dt(next_dt);
    if constexpr (RemembersSteps<stepping_type>) stepping_.recall(memory);
  }
  /// What a checkpoint must keep of the stepper besides next_dt (empty for most steppers).
  SteppingMemory stepping_memory() const {
    if constexpr (RemembersSteps<stepping_type>)
      return stepping_.memory();
    else
      return {};
  }

  /// Evaluate the right-hand side at the current state (fills system().last_evaluation()).
  const EvaluationRecord& evaluate_now() {
    scratch_.resize(x_.size());
    system_.refresh_neighbours(x_);
    system_.evaluate(x_, scratch_, t_);
    return system_.last_evaluation();
  }

  const state_type& state() const { return x_; }
  double time() const { return t_; }
  long steps() const { return steps_; }
  const system_type& system() const { return system_; }
  system_type& system() { return system_; }
  const stepping_type& stepping() const { return stepping_; }
  stepping_type& stepping() { return stepping_; }
  const IntegratorSettings& settings() const { return settings_; }

 private:
  system_type system_;
  state_type x_;
  double t_;
  stepping_type stepping_;
  IntegratorSettings settings_;
  long steps_ = 0;
  state_type scratch_;
};

}  // namespace shearjam
