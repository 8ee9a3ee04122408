// LoopChoice: which of two interchangeable loops a host runs, chosen by timing both on the work
// at hand. The contact host has two pair loops that give the same sums to the bit (a branch on
// whether a pair is within reach, or the pairs within reach gathered first, without that branch;
// ContactForceField::pairs_in_blocks) and whose costs cross at a list length that depends on the
// CPU: on the AMD family-25 VM of session 15 gathering was the cheaper disc loop at N = 1e4, on
// the family-26 (Zen 5) VM of session 23 branching was, by 4-15 % (docs/performance.md). A fixed
// threshold is right on one machine only, so the host measures.
//
// Protocol: a trial runs the loops alternately, `rounds` times each (loop 0 first), timing each
// run; every pair of consecutive runs (0 then 1) is a round that the faster one wins. After the
// trial the loop that won more rounds (a tie: loop 0) runs untimed for a period, then a new trial
// starts (the scene may have changed: a denser packing lengthens the list). The first period is
// `first_period` evaluations (a run's first evaluations, with their frequent list builds, may
// mislead), and each next one twice the last, up to `period`. Rounds of adjacent runs cancel a
// machine whose speed drifts over seconds, and counting wins rather than summing times keeps one
// slow run (a list build, a preemption) from deciding. The cost: `rounds` runs of the slower loop
// per period (8 in 4096 evaluations once grown). Speed only: whatever it picks, the caller's
// results must be the same.
#pragma once

#include <algorithm>

namespace shearjam {

class LoopChoice {
 public:
  explicit constexpr LoopChoice(int rounds = 8, int first_period = 64, int period = 4096)
      : rounds_(rounds < 1 ? 1 : rounds),
        period_(period < 1 ? 1 : period),
        next_period_(first_period < 1 ? 1 : std::min(first_period, period_)) {}

  /// The loop (0 or 1) the next evaluation runs.
  constexpr int loop() const { return in_trial() ? count_ % 2 : chosen_; }
  /// Whether the next evaluation is a trial run, to be timed and reported to done().
  constexpr bool timing() const { return in_trial(); }
  /// After an evaluation: seconds is the time of its loop when timing() said so (else ignored).
  constexpr void done(double seconds) {
    if (in_trial()) {
      if (count_ % 2 == 0) {
        first_ = seconds;
      } else {
        wins_1_ += seconds < first_;
      }
      if (++count_ == 2 * rounds_) {
        chosen_ = 2 * wins_1_ > rounds_ ? 1 : 0;
        period_left_ = next_period_;
        next_period_ = std::min(2 * next_period_, period_);
      }
      return;
    }
    if (--period_left_ == 0) {  // a new trial
      count_ = 0;
      wins_1_ = 0;
    }
  }
  /// The loop the last trial chose (0 before the first has ended).
  constexpr int chosen() const { return chosen_; }

 private:
  constexpr bool in_trial() const { return count_ < 2 * rounds_; }
  int rounds_, period_, next_period_;
  int count_ = 0;        // runs of this trial so far
  int wins_1_ = 0;       // rounds of this trial that loop 1 won
  int period_left_ = 0;  // evaluations left before the next trial
  int chosen_ = 0;
  double first_ = 0.0;  // the time of this round's run of loop 0
};

}  // namespace shearjam
