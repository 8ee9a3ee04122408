// The paper's shear-reversal protocol for one realization (SI "Model and simulations"):
//
//   1. (done by the caller) random placement without overlaps
//   2. preparation: pressure control (imposed P_ext, imposed shear rate); after
//      preparation_strain the shear rate is steered, gammadot <- gammadot exp(clamp((phi -
//      phi_target) / 0.02, -0.25, 0.25)) once per interval (0.1 strain, at least the wall's
//      response time), phi sampled every 0.01 strain near the target, until |phi - phi_target|
//      < 1e-3; then H is locked. Without steering (steer_phi = false) H is locked after
//      preparation_strain at the first rate, counted from when the packing first carries half
//      the pressure to the bottom wall: phi is then that of steady flow at the viscous
//      number J = eta_f gammadot / P_ext. The shear stress on the top wall
//      over the last strain of preparation is sigma_auto = eta_f gammadot - F_contact,x(top) / L.
//   3. constant sigma for strain_before_reversal; reversal sigma -> -sigma; shear until
//      strain_after_reversal or arrest; optionally a second reversal (-sigma -> sigma) of the
//      realizations that arrested after the first.
//   4. arrest: the strain gained over a time window W = arrest_window / <gammadot> (the forward
//      phase's mean rate) is below arrest_threshold.
// Everything the protocol needs to continue after a restart is in ProtocolProgress, which a
// checkpoint stores together with the simulation's state.
#pragma once

#include <atomic>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <shearjam/observables/observables.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

namespace shearjam {

enum class Phase : int {
  preparation = 0,
  forward = 1,
  reversed = 2,
  second_reversal = 3,
  done = 4
};

inline const char* to_string(Phase p) {
  switch (p) {
    case Phase::preparation:
      return "preparation";
    case Phase::forward:
      return "forward";
    case Phase::reversed:
      return "reversed";
    case Phase::second_reversal:
      return "second_reversal";
    case Phase::done:
      return "done";
  }
  return "?";
}

struct ProtocolSettings {
  double phi_target = 0.86;
  double pressure = 1.0;
  double shear_rate = 1e-3;  // first preparation rate; rate control: the imposed rate
  double eta_f = 1.0;
  Control control = Control::stress;
  double sigma = 0.0;  // <= 0: automatic (the prepared state's shear stress)
  double preparation_strain = 3.0;
  double preparation_max_strain = 60.0;
  bool steer_phi = true;  // false: lock H after preparation_strain at the first rate
  double strain_before_reversal = 10.0;
  double strain_after_reversal = 10.0;
  int reversals = 1;
  double arrest_window = 1.0;
  double arrest_threshold = 0.01;
  double output_every = 0.02;   // strain per row (at the reference rate)
  double snapshot_every = 1.0;  // strain per snapshot; 0: none
  double phi_tolerance = 1e-3;
  ObservableSettings observables;
};

/// Where a realization stands; plain values, so a checkpoint can store it as it is.
struct ProtocolProgress {
  Phase phase = Phase::preparation;
  double shear_rate = 0.0;      // preparation: the current imposed rate
  double prep_strain = 0.0;     // preparation: strain sheared so far
  double sigma = 0.0;           // the stress of the forward phase
  double reference_rate = 0.0;  // <gammadot> of the forward phase (or the preparation's)
  double phase_start_time = 0.0;
  double phase_start_strain = 0.0;
  double reversal_time = 0.0;  // time of the first reversal
  double x_top_origin = 0.0;   // strain origin
  double next_snapshot_strain = 0.0;
  long rows = 0;  // time-series rows written
  long snapshots = 0;
  // forward-phase averages over its second half: sums and count
  // (the mean shear rate is the strain gained over the window divided by its duration: the
  // instantaneous rate of a stress-controlled wall fluctuates with every contact on it)
  double sum_pressure = 0.0, sum_Z = 0.0, sum_theta = 0.0, sum_S2 = 0.0;
  long samples = 0;
  double average_start_time = 0.0, average_start_strain = 0.0;
  double average_end_time = 0.0, average_end_strain = 0.0;
  double sigma_sum = 0.0;      // preparation: strain-weighted shear-stress sum over the last strain
  double sigma_weight = 0.0;   // and its weight (strain)
  double steer_clock = 0.0;    // preparation: time since the last change of the shear rate
  double loaded_strain = 0.0;  // steady preparation: strain since the packing first carried
                               // the pressure to the bottom wall
  // verdicts
  int arrested_forward = 0, arrested_reversed = 0, arrested_second = 0;
  double arrest_strain_reversed = 0.0, arrest_strain_second = 0.0;
  // arrest window history is rebuilt from the last rows after a restart
  // preparation: phi was within 0.01 of its target at the last sample, so the next interval is
  // the short one (kept here, not in a local, so that a continued run takes the same intervals)
  int steer_near = 0;
};

struct RealizationSummary {
  std::string verdict;  // "flowing" or "arrested after strain X"
  double mean_rate = 0.0, mean_pressure = 0.0, mean_Z = 0.0, mean_theta = 0.0, mean_S2 = 0.0;
  double arrest_strain = 0.0;  // |strain since reversal| at arrest; 0 if flowing
  bool arrested = false;
  std::string second_verdict;  // after the second reversal ("" if none)
};

inline RealizationSummary summarize(const ProtocolProgress& p) {
  RealizationSummary s;
  const double n = p.samples > 0 ? static_cast<double>(p.samples) : 1.0;
  const double span = p.average_end_time - p.average_start_time;
  s.mean_rate = span > 0.0 ? (p.average_end_strain - p.average_start_strain) / span : 0.0;
  s.mean_pressure = p.sum_pressure / n;
  s.mean_Z = p.sum_Z / n;
  s.mean_theta = p.sum_theta / n;
  s.mean_S2 = p.sum_S2 / n;
  s.arrested = p.arrested_reversed != 0;
  s.arrest_strain = p.arrest_strain_reversed;
  auto verdict = [](int arrested, double strain) {
    if (!arrested) return std::string("flowing");
    std::ostringstream v;
    v.precision(4);
    v << "arrested after strain " << strain;
    return v.str();
  };
  s.verdict = p.arrested_forward ? std::string("arrested before reversal")
                                 : verdict(p.arrested_reversed, p.arrest_strain_reversed);
  return s;
}

/// What the protocol emits; the run command writes each to its file.
struct ProtocolSink {
  std::function<void(const Observables&, Phase, double rescaled_time)> row;
  std::function<void(const Observables&)> preparation_row;
  std::function<void()> snapshot;
  std::function<void(const ProtocolProgress&)> checkpoint_due;  // called between chunks
  std::function<void(const ProtocolProgress&, const Observables&)> progress;
};

class ProtocolInterrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class PreparationFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Runs (or continues) the protocol on sim. Throws ProtocolInterrupted when stop becomes true
/// (after calling checkpoint_due), PreparationFailed when phi cannot be reached.
template <class Sim>
RealizationSummary run_reversal_protocol(Sim& sim, const ProtocolSettings& ps, ProtocolProgress& pr,
                                         const ProtocolSink& sink, const std::atomic<bool>& stop,
                                         std::deque<std::pair<double, double>>* history = nullptr) {
  using system_type = typename Sim::system_type;
  static_assert(system_type::has_walls, "the reversal protocol needs walls");
  const std::int32_t n = sim.system().particle_count();
  const double L = sim.system().boundary().length();
  auto x_top = [&] { return sim.state()[3 * n]; };
  auto height = [&] { return sim.state()[3 * n + 1]; };
  auto strain_now = [&] { return (x_top() - pr.x_top_origin) / height(); };
  auto observe = [&] {
    ObservableSettings os = ps.observables;
    os.x_top_origin = pr.x_top_origin;
    return measure(sim, os);
  };
  auto check_stop = [&] {
    if (sink.checkpoint_due) sink.checkpoint_due(pr);
    if (stop.load()) throw ProtocolInterrupted("interrupted");
  };
  std::deque<std::pair<double, double>> local_history;
  auto& hist = history ? *history : local_history;

  // ---- 2. preparation ---------------------------------------------------------------------------
  if (pr.phase == Phase::preparation) {
    if (pr.shear_rate <= 0.0) pr.shear_rate = ps.shear_rate;
    // The rate is changed at most once per steering interval: 0.1 strain, and at least the time
    // the top wall needs to move by one particle length under the full pressure
    // (zeta_H <a> / (P L)), so that phi has responded to the last change before the next one.
    // phi is sampled every interval, and every 0.01 strain once it is within 0.01 of the target,
    // so that its fluctuations through the tolerance band are caught.
    const double wall_time = sim.system().parameters().wall_drag / (ps.pressure * L);
    double phi = 0.0;
    while (true) {
      const bool near = pr.steer_near != 0;
      sim.set_driving({Control::pressure, pr.shear_rate, ps.pressure, 0.0});
      const double interval = std::max(0.1 / pr.shear_rate, wall_time);
      const double duration = near ? std::min(0.01 / pr.shear_rate, interval) : interval;
      sim.advance_to(sim.time() + duration);
      pr.prep_strain += duration * pr.shear_rate;
      pr.steer_clock += duration;
      const Observables o = observe();
      phi = o.phi;
      pr.steer_near = ps.steer_phi && std::abs(phi - ps.phi_target) < 0.01;
      if (sink.preparation_row) sink.preparation_row(o);
      if (sink.progress) sink.progress(pr, o);
      // Shear stress on the top wall under rate control, eta gammadot - F_x / L, averaged with
      // strain weights over about the last strain.
      const double sigma_wall =
          ps.eta_f * pr.shear_rate - sim.system().last_evaluation().force_top.x() / L;
      const double weight = duration * pr.shear_rate;
      pr.sigma_sum += sigma_wall * weight;
      pr.sigma_weight += weight;
      if (pr.sigma_weight > 1.0) {
        pr.sigma_sum /= pr.sigma_weight;
        pr.sigma_weight = 1.0;
      }
      if (!ps.steer_phi) {
        // Steady preparation: preparation_strain of shear counted from the first time the
        // packing carries at least half the pressure through to the bottom wall (before that it
        // is still being compressed).
        if (pr.loaded_strain > 0.0 || o.pressure_bottom >= 0.5 * ps.pressure)
          pr.loaded_strain += weight;
        if (pr.loaded_strain >= ps.preparation_strain * (1.0 - 1e-12)) break;
      } else if (pr.prep_strain >= ps.preparation_strain) {
        if (std::abs(phi - ps.phi_target) < ps.phi_tolerance) break;
        if (pr.steer_clock >= interval * (1.0 - 1e-9)) {
          const double step = std::clamp((phi - ps.phi_target) / 0.02, -0.25, 0.25);
          pr.shear_rate *= std::exp(step);
          pr.steer_clock = 0.0;
        }
      }
      if (pr.prep_strain >= ps.preparation_max_strain || pr.shear_rate < 1e-6 * ps.shear_rate ||
          pr.shear_rate > 1e4 * ps.shear_rate) {
        std::ostringstream msg;
        msg << "key 'phi' = " << ps.phi_target << " could not be prepared: after a strain of "
            << pr.prep_strain << " at P_ext = " << ps.pressure << " the packing fraction is " << phi
            << " at shear rate " << pr.shear_rate
            << " (above the shear-jamming point phi cannot be reached at any rate; far below it "
            << "only at a larger shear_rate or lower pressure)";
        throw PreparationFailed(msg.str());
      }
      check_stop();
    }
    // Lock H: constant volume from here on.
    pr.sigma = ps.sigma > 0.0 ? ps.sigma : pr.sigma_sum / pr.sigma_weight;
    pr.reference_rate = pr.shear_rate;
    pr.x_top_origin = x_top();
    pr.phase = Phase::forward;
    pr.phase_start_time = sim.time();
    pr.phase_start_strain = 0.0;
    pr.next_snapshot_strain = 0.0;
    check_stop();
  }

  auto driving_for = [&](Phase ph) {
    Driving d;
    if (ps.control == Control::stress) {
      const double sign = ph == Phase::reversed ? -1.0 : 1.0;
      d = {Control::stress, 0.0, 0.0, sign * pr.sigma};
    } else {
      const double sign = ph == Phase::reversed ? -1.0 : 1.0;
      d = {Control::rate, sign * pr.reference_rate, 0.0, 0.0};
    }
    return d;
  };

  // ---- 3. forward, reversed, second reversal
  // -----------------------------------------------------
  while (pr.phase != Phase::done) {
    const Phase ph = pr.phase;
    sim.set_driving(driving_for(ph));
    const double target =
        ph == Phase::forward ? ps.strain_before_reversal : ps.strain_after_reversal;
    const double dt_row = ps.output_every / std::abs(pr.reference_rate);
    bool arrested = false;
    // A phase ends on the row that reaches its target strain; under rate control the rows land on
    // the target exactly, up to round-off in the strain, which must not add one more row.
    const double target_reached = target - 1e-9 * std::max(target, ps.output_every);
    while (true) {
      const double gained = std::abs(strain_now() - pr.phase_start_strain);
      if (gained >= target_reached) break;
      sim.advance_to(sim.time() + dt_row);
      const Observables o = observe();
      const double rescaled = (sim.time() - pr.reversal_time) * pr.reference_rate;
      if (sink.row) sink.row(o, ph, rescaled);
      ++pr.rows;
      if (sink.progress) sink.progress(pr, o);
      if (ph == Phase::forward &&
          std::abs(o.strain - pr.phase_start_strain) >= 0.5 * ps.strain_before_reversal) {
        if (pr.samples == 0) {
          pr.average_start_time = o.t;
          pr.average_start_strain = o.strain;
        }
        pr.average_end_time = o.t;
        pr.average_end_strain = o.strain;
        pr.sum_pressure += 0.5 * (o.pressure_top + o.pressure_bottom);
        pr.sum_Z += o.Z;
        pr.sum_theta += o.theta_deg;
        pr.sum_S2 += o.S2;
        ++pr.samples;
      }
      if (ps.snapshot_every > 0.0 &&
          std::abs(o.strain - pr.phase_start_strain) >= pr.next_snapshot_strain) {
        if (sink.snapshot) sink.snapshot();
        ++pr.snapshots;
        pr.next_snapshot_strain += ps.snapshot_every;
      }
      // Arrest: strain gained over the last window W.
      hist.emplace_back(sim.time(), o.strain);
      const double window = ps.arrest_window / std::abs(pr.reference_rate);
      while (hist.size() > 2 && hist[1].first <= sim.time() - window) hist.pop_front();
      if (sim.time() - pr.phase_start_time >= window && hist.front().first <= sim.time() - window &&
          std::abs(o.strain - hist.front().second) < ps.arrest_threshold) {
        arrested = true;
        break;
      }
      check_stop();
    }
    const double gained = std::abs(strain_now() - pr.phase_start_strain);
    if (ph == Phase::forward) {
      pr.arrested_forward = arrested ? 1 : 0;
      if (pr.samples > 1) pr.reference_rate = summarize(pr).mean_rate;
      if (!(std::abs(pr.reference_rate) > 0.0)) pr.reference_rate = pr.shear_rate;
      pr.reversal_time = sim.time();
    } else if (ph == Phase::reversed) {
      pr.arrested_reversed = arrested ? 1 : 0;
      pr.arrest_strain_reversed = arrested ? gained : 0.0;
    } else {
      pr.arrested_second = arrested ? 1 : 0;
      pr.arrest_strain_second = arrested ? gained : 0.0;
    }
    if (sink.snapshot) {
      sink.snapshot();
      ++pr.snapshots;
    }
    // Next phase.
    Phase next = Phase::done;
    if (ph == Phase::forward && ps.reversals >= 1 && !arrested) next = Phase::reversed;
    // The second reversal is the paper's test of an arrested state (Fig. 1d inset): does it
    // flow again at once? A realization still flowing after the first reversal is done.
    if (ph == Phase::reversed && ps.reversals >= 2 && arrested) next = Phase::second_reversal;
    pr.phase = next;
    pr.phase_start_time = sim.time();
    pr.phase_start_strain = strain_now();
    pr.next_snapshot_strain = ps.snapshot_every;
    hist.clear();
    check_stop();
  }
  RealizationSummary s = summarize(pr);
  if (ps.reversals >= 2 && pr.arrested_reversed)
    s.second_verdict = pr.arrested_second
                           ? "arrested after strain " + std::to_string(pr.arrest_strain_second)
                           : "flowing";
  return s;
}

}  // namespace shearjam
