// The reversal protocol's preparation modes and its second reversal
// (include/shearjam/protocol/reversal_protocol.hpp):
// - steady preparation (preparation = steady): the imposed shear rate is never changed, and H is
//   locked once preparation_strain has been sheared after the packing first carried half the
//   pressure to the bottom wall;
// - the second reversal is taken by realizations that arrested after the first only.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <shearjam/observables/observables.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
#include <vector>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

using testing::walled_scene;
using DiscSim = testing::WalledSimulation<Disc, Disc, Euler>;

Driving pressure(double g, double p) { return {Control::pressure, g, p, 0.0}; }

DiscSim loose_discs(unsigned seed) {
  // 30 discs at phi = 0.4 between disc walls, k / P = 100 (soft: a cheap test)
  return walled_scene<Disc, Disc, Euler>(30, 1.0, 0.4, seed, pressure(0.05, 1.0), {.dt = 2e-3},
                                         100.0);
}

TEST(SteadyPreparation, KeepsTheImposedRateAndLocksHAfterTheLoadedStrain) {
  auto sim = loose_discs(3);
  ProtocolSettings ps;
  ps.steer_phi = false;
  ps.phi_target = 0.5;  // far from anything the flow reaches: steering would change the rate
  ps.shear_rate = 0.05;
  ps.preparation_strain = 0.5;
  ps.strain_before_reversal = 0.2;
  ps.reversals = 0;
  struct Row {
    double rate, pressure_bottom, prep_strain;
  };
  std::vector<Row> rows;  // one per preparation interval, after it
  ProtocolSink sink;
  sink.progress = [&](const ProtocolProgress& p, const Observables& o) {
    if (p.phase == Phase::preparation)
      rows.push_back({sim.system().driving().shear_rate, o.pressure_bottom, p.prep_strain});
  };
  double H_locked = -1.0;
  bool H_constant = true;
  const std::int32_t n = sim.system().particle_count();
  sink.row = [&](const Observables&, Phase, double) {
    if (H_locked < 0.0) H_locked = sim.state()[3 * n + 1];
    H_constant = H_constant && sim.state()[3 * n + 1] == H_locked;
  };
  ProtocolProgress pr;
  std::atomic<bool> never{false};
  run_reversal_protocol(sim, ps, pr, sink, never);
  ASSERT_GE(rows.size(), 2u);
  for (const Row& r : rows) ASSERT_EQ(r.rate, 0.05) << "the steady preparation changed the rate";
  // the packing was still being compressed at first: the loaded strain starts later than 0
  std::size_t first_loaded = 0;
  while (first_loaded < rows.size() && rows[first_loaded].pressure_bottom < 0.5) ++first_loaded;
  ASSERT_LT(first_loaded, rows.size()) << "the pressure never reached the bottom wall";
  ASSERT_GT(first_loaded, 0u) << "a packing placed at phi = 0.4 cannot carry P at once";
  // loaded strain: the strain of the intervals from the one that first carried the pressure to
  // the lock
  const double loaded = rows.back().prep_strain - rows[first_loaded - 1].prep_strain;
  const double last_interval = rows.back().prep_strain - rows[rows.size() - 2].prep_strain;
  EXPECT_NEAR(pr.loaded_strain, loaded, 1e-9);
  EXPECT_GE(pr.loaded_strain, ps.preparation_strain * (1.0 - 1e-12));
  EXPECT_LT(pr.loaded_strain - last_interval, ps.preparation_strain)
      << "the preparation went on for a whole interval after the loaded strain was reached";
  EXPECT_TRUE(H_constant) << "H moved after it was locked";
}

std::vector<Phase> phases_of_rows(auto& sim, ProtocolSettings ps, ProtocolProgress pr,
                                  RealizationSummary& summary) {
  std::vector<Phase> phases;
  ProtocolSink sink;
  sink.row = [&](const Observables&, Phase ph, double) { phases.push_back(ph); };
  std::atomic<bool> never{false};
  summary = run_reversal_protocol(sim, ps, pr, sink, never);
  return phases;
}

TEST(SecondReversal, IsSkippedByARealizationThatFlowsAfterTheFirst) {
  // Loose discs (no contacts to speak of) at sigma = 0.05: the reversed phase flows at about
  // sigma / eta_f and reaches its strain.
  auto sim = loose_discs(5);
  ProtocolSettings ps;
  ps.strain_after_reversal = 0.3;
  ps.reversals = 2;
  ps.arrest_window = 0.1;
  RealizationSummary s;
  const auto phases =
      phases_of_rows(sim, ps, testing::progress_from_here(sim, Phase::reversed, 0.05, 0.05), s);
  ASSERT_FALSE(phases.empty());
  for (Phase ph : phases) EXPECT_EQ(ph, Phase::reversed);
  EXPECT_EQ(s.verdict, "flowing");
  EXPECT_EQ(s.second_verdict, "");
}

TEST(SecondReversal, IsTakenByARealizationThatArrestedAfterTheFirst) {
  // Discs compressed at P = 1 without shear jam; at sigma far below their yield stress the
  // reversed phase arrests, and the second reversal (also far below yield) runs and arrests.
  auto sim =
      walled_scene<Disc, Disc, Euler>(40, 1.0, 0.4, 7, pressure(0.0, 1.0), {.dt = 2e-3}, 100.0);
  sim.advance_to(400.0);
  ASSERT_GT(measure(sim, {}).phi, 0.75) << "the packing did not compress";
  ProtocolSettings ps;
  ps.strain_after_reversal = 1.0;
  ps.reversals = 2;
  ps.arrest_window = 0.5;
  ps.output_every = 0.02;
  RealizationSummary s;
  const auto phases =
      phases_of_rows(sim, ps, testing::progress_from_here(sim, Phase::reversed, 1e-4, 1e-2), s);
  ASSERT_FALSE(phases.empty());
  EXPECT_EQ(phases.front(), Phase::reversed);
  EXPECT_EQ(phases.back(), Phase::second_reversal);
  EXPECT_TRUE(s.arrested);
  EXPECT_EQ(s.second_verdict.rfind("arrested after strain", 0), 0u) << s.second_verdict;
}

}  // namespace
}  // namespace shearjam
