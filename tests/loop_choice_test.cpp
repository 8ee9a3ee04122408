// LoopChoice (core/loop_choice.hpp): the measured choice between two interchangeable loops, fed
// with made-up times, so that what it picks is known in advance.
#include <gtest/gtest.h>

#include <shearjam/core/loop_choice.hpp>

namespace shearjam {
namespace {

/// Runs one trial of c: each round's run of loop 0 takes t0(round) seconds and loop 1's
/// t1(round). Checks that the trial alternates the loops, 0 first, and times every run.
template <class T0, class T1>
void run_trial(LoopChoice& c, int rounds, T0 t0, T1 t1) {
  for (int r = 0; r < rounds; ++r) {
    ASSERT_TRUE(c.timing()) << "round " << r;
    ASSERT_EQ(c.loop(), 0) << "round " << r;
    c.done(t0(r));
    ASSERT_TRUE(c.timing()) << "round " << r;
    ASSERT_EQ(c.loop(), 1) << "round " << r;
    c.done(t1(r));
  }
}

/// Evaluations until the next trial, checking that each runs `loop` untimed.
int untimed_run(LoopChoice& c, int loop) {
  int n = 0;
  while (!c.timing()) {
    EXPECT_EQ(c.loop(), loop) << "evaluation " << n << " after the trial";
    c.done(123.0);  // ignored
    if (++n > 1 << 20) break;
  }
  return n;
}

TEST(LoopChoice, PicksTheFasterLoopAndHoldsItForPeriodsThatDoubleUpToTheLongest) {
  LoopChoice c(4, 16, 64);
  run_trial(
      c, 4, [](int) { return 2.0; }, [](int) { return 1.0; });
  EXPECT_EQ(c.chosen(), 1);
  EXPECT_EQ(untimed_run(c, 1), 16);
  // the next trial finds loop 0 faster: the choice follows
  run_trial(
      c, 4, [](int) { return 1.0; }, [](int) { return 2.0; });
  EXPECT_EQ(c.chosen(), 0);
  EXPECT_EQ(untimed_run(c, 0), 32);
  run_trial(
      c, 4, [](int) { return 1.0; }, [](int) { return 2.0; });
  EXPECT_EQ(untimed_run(c, 0), 64);
  run_trial(
      c, 4, [](int) { return 1.0; }, [](int) { return 2.0; });
  EXPECT_EQ(untimed_run(c, 0), 64);  // capped
}

TEST(LoopChoice, OneSlowRunDoesNotDecideTheTrial) {
  // Loop 0 is faster in 7 rounds of 8, but one of its runs was held up 100-fold: the sums of the
  // times would pick loop 1 (109 against 16), the rounds won pick loop 0.
  LoopChoice c(8, 10, 10);
  run_trial(
      c, 8, [](int r) { return r == 3 ? 100.0 : 1.0; }, [](int) { return 2.0; });
  EXPECT_EQ(c.chosen(), 0);
  EXPECT_EQ(untimed_run(c, 0), 10);
}

TEST(LoopChoice, RoundsCompareAdjacentRunsSoThatADriftingMachineCancels) {
  // The machine slows down 3-fold over the trial; loop 1 is 10 % faster than loop 0 in every
  // round, though slower than loop 0's early runs: it wins every round.
  LoopChoice c(8, 10, 10);
  auto speed = [](int r) { return 1.0 + 0.25 * r; };
  run_trial(
      c, 8, [&](int r) { return 1.0 * speed(r); }, [&](int r) { return 0.9 * speed(r); });
  EXPECT_EQ(c.chosen(), 1);
}

TEST(LoopChoice, ATieKeepsLoopZero) {
  LoopChoice c(4, 10, 10);
  run_trial(
      c, 4, [](int r) { return r < 2 ? 1.0 : 2.0; }, [](int r) { return r < 2 ? 2.0 : 1.0; });
  EXPECT_EQ(c.chosen(), 0);
  EXPECT_EQ(untimed_run(c, 0), 10);
}

}  // namespace
}  // namespace shearjam
