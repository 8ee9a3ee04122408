// The Newton matrix of a backward Euler step of the overdamped system, assembled sparsely.
//
// The step solves, for every free state entry (drag_jacobian.hpp, wall_coupling.hpp),
//   E(z) = D(z) [ (z - z^n) / h - v(z) ] = 0,
// v the system's right-hand side (so the solution is exactly backward Euler of the explicit
// steppers' ODE). Its Jacobian splits into
//   dE/dz = A + u k^T + N,
//   A = blockdiag(D_i) / h + K + (zeta_x or zeta_H) / h on a free wall entry     (symmetric)
//   u k^T: the stress-control coupling (rank one; zero under rate and pressure control)
//   N: the orientation dependence of D and the derivatives of the affine velocity (non-symmetric,
//      relative size strain per step; drag_block() of drag_jacobian.hpp has them).
// This class assembles A (lower triangle) on a sparsity pattern that covers the touching pairs
// (made again, with its ordering and symbolic analysis, only when a contact forms outside it,
// then with the last pattern's pairs kept within a slack: make_pattern_set; the pairs of the
// neighbour list that do not touch would only add fill), factorises it with the LinearSolver
// policy (block_ldlt.hpp, linear_solvers.hpp; default BlockLdltSolver, chosen by measurement),
// and solves (A + u k^T) x = b by Sherman-Morrison with two solves against the one
// factorisation; N stays in the residual.
// Fixed entries (the wall's under rate control, H under stress control) get a unit diagonal and
// no coupling, so their correction is zero.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cstdint>
#include <iterator>
#include <memory>
#include <shearjam/core/bucket_sort.hpp>
#include <shearjam/core/state.hpp>
#include <shearjam/jacobian/block_ldlt.hpp>
#include <shearjam/jacobian/contact_stiffness.hpp>
#include <shearjam/jacobian/drag_jacobian.hpp>
#include <shearjam/jacobian/linear_solvers.hpp>
#include <shearjam/jacobian/wall_coupling.hpp>
#include <stdexcept>
#include <utility>
#include <vector>

namespace shearjam {

template <NewtonLinearSolver LinearSolver = BlockLdltSolver>
class BackwardEulerMatrix {
 public:
  using SparseMatrix = NewtonSparseMatrix;
  using linear_solver = LinearSolver;

  /// pattern_slack >= 0: how many more pairs than are touching a new pattern may hold, as a
  /// fraction of the touching ones (make_pattern_set); 0 makes it of the touching pairs alone.
  explicit BackwardEulerMatrix(double pattern_slack = 0.0) : pattern_slack_(pattern_slack) {
    if (!(pattern_slack >= 0.0))
      throw std::invalid_argument("BackwardEulerMatrix: pattern_slack must be >= 0");
  }

  /// Which state entries are unknowns of the step.
  static std::vector<char> free_entries(std::size_t size, const WallCoupling& wc) {
    std::vector<char> f(size, 1);
    if (wc.has_walls) {
      const std::size_t w = 3 * static_cast<std::size_t>(wc.particles);
      f[w] = wc.x_top_free();
      f[w + 1] = wc.height_free();
    }
    return f;
  }

  /// A, u and k at state z for step h and shear rate gammadot (that of the last evaluation).
  template <class System>
  void assemble(System& sys, const state_type& z, double h, double gammadot, bool geometric,
                const WallCoupling& wc) {
    const std::int32_t N = wc.particles;
    const std::size_t n = z.size();
    free_ = free_entries(n, wc);
    sys.contact_stiffness(z, geometric, contacts_);
    // The pattern is kept while it covers every touching pair (pairs that came apart stay in it
    // as zeros); otherwise it is made again (make_pattern_set).
    const bool same_layout = n == size_ && free_ == pattern_free_;
    const bool covers = same_layout && find_pattern_pairs();
    if (!covers) {
      make_contact_set();
      make_pattern_set(same_layout);
      size_ = n;
      pattern_free_ = free_;
      build_pattern(sys);
      if (!find_pattern_pairs())
        throw std::logic_error("BackwardEulerMatrix: a new pattern misses a contact");
    } else if (!solver_.analysed()) {
      build_pattern(sys);  // a copy or a recalled pattern: the same pattern, the same ordering
    }
    double* const value = A_.valuePtr();
    std::fill(value, value + A_.nonZeros(), 0.0);
    coupled_ = wc.x_top_free();
    u_.setZero(static_cast<Eigen::Index>(n));
    k_.setZero(static_cast<Eigen::Index>(n));
    for (std::int32_t i = 0; i < N; ++i) {
      const DragTerms d = sys.drag_terms(i, z, gammadot);
      const std::array<int, 6>& slot = block_slots_[static_cast<std::size_t>(i)];
      for (int a = 0, e = 0; a < 3; ++a)
        for (int b = 0; b <= a; ++b) value[slot[e++]] += d.D(a, b) / h;
      if (coupled_) u_.segment<3>(3 * i) = d.D * d.dw_dgammadot / wc.eta_L;
    }
    if (wc.has_walls) {
      const int w = 3 * N;
      at(w, w) += wc.x_top_free() ? wc.zeta_x / h : 1.0;
      at(w + 1, w + 1) += wc.height_free() ? wc.zeta_H / h : 1.0;
    }
    // Each contact's block: entry (a, b) of K into its stored offset (-1: a coordinate that is
    // not a free state entry, or the upper triangle), in the order a, then b; a top-wall pair's
    // x_top row (coordinate a = 3) also into k.
    const int w = 3 * N;
    for (std::size_t c = 0; c < contacts_.size(); ++c) {
      const PairStiffness& p = contacts_[c];
      const std::array<int, 36>& slot = pair_slots(p, pattern_pair_[c]);
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b < 6; ++b)
          if (slot[6 * a + b] >= 0) value[slot[6 * a + b]] += p.K(a, b);
      if (coupled_ && p.dof[3] == w && free_[w]) {
        for (int b = 0; b < 6; ++b) {
          const int db = p.dof[b];
          if (db >= 0 && free_[db]) k_[db] += p.K(3, b);
        }
      }
    }
  }

  /// Factorises A; false when it is not positive definite (the caller may drop the geometric
  /// stiffness and assemble again).
  bool factorize() {
    if (!solver_.factorize(A_)) return false;
    if (coupled_) {
      if (!solver_.solve(u_, w_)) return false;
      denominator_ = 1.0 + k_.dot(w_);
      if (!(std::abs(denominator_) > 1e-12)) return false;
    }
    return true;
  }

  /// Solves (A + u k^T) x = b; false when the linear solver did not reach its tolerance.
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const {
    if (!solver_.solve(b, x)) return false;
    if (coupled_) x -= w_ * (k_.dot(x) / denominator_);
    return true;
  }

  /// The contacts of the last assembly (their stiffness and who touches whom).
  const std::vector<PairStiffness>& contacts() const { return contacts_; }
  /// A as a dense symmetric matrix, and the rank-one factors (tests).
  Eigen::MatrixXd dense_symmetric() const {
    Eigen::MatrixXd d = Eigen::MatrixXd(A_);
    return d.selfadjointView<Eigen::Lower>();
  }
  const Eigen::VectorXd& low_rank_u() const { return u_; }
  const Eigen::VectorXd& low_rank_k() const { return k_; }
  const std::vector<char>& free() const { return free_; }
  /// The pattern as plain integers, for a stepper's checkpointed memory: (size, |fixed|,
  /// |pairs|, the fixed state entries..., i, j of every pair...); empty before the first
  /// assembly. The ordering, and so every factorisation, is a function of the pattern alone, so
  /// a matrix given it back (restore_pattern) factorises as the one it was taken from.
  std::vector<std::int64_t> pattern_memory() const {
    std::vector<std::int64_t> m;
    if (size_ == 0) return m;
    std::vector<std::int64_t> fixed;
    for (std::size_t k = 0; k < pattern_free_.size(); ++k)
      if (!pattern_free_[k]) fixed.push_back(static_cast<std::int64_t>(k));
    m = {static_cast<std::int64_t>(size_), static_cast<std::int64_t>(fixed.size()),
         static_cast<std::int64_t>(pattern_set_.size())};
    m.insert(m.end(), fixed.begin(), fixed.end());
    for (const auto& [i, j] : pattern_set_) {
      m.push_back(i);
      m.push_back(j);
    }
    return m;
  }
  /// Takes back pattern_memory() (an empty one: no pattern); the next assembly analyses it.
  /// Throws std::runtime_error when it is malformed.
  void restore_pattern(const std::vector<std::int64_t>& m) {
    const auto bad = [] { throw std::runtime_error("Newton matrix: malformed pattern memory"); };
    solver_ = LinearSolver{};
    size_ = 0;
    pattern_free_.clear();
    pattern_set_.clear();
    pattern_row_.clear();
    if (m.empty()) return;
    if (m.size() < 3 || m[0] <= 0 || m[1] < 0 || m[2] < 0) bad();
    const auto n = static_cast<std::size_t>(m[0]), nf = static_cast<std::size_t>(m[1]),
               np = static_cast<std::size_t>(m[2]);
    if (m.size() != 3 + nf + 2 * np) bad();
    std::vector<char> f(n, 1);
    for (std::size_t k = 0; k < nf; ++k) {
      if (m[3 + k] < 0 || static_cast<std::size_t>(m[3 + k]) >= n) bad();
      f[static_cast<std::size_t>(m[3 + k])] = 0;
    }
    std::vector<std::pair<std::int32_t, std::int32_t>> set;
    for (std::size_t k = 0; k < np; ++k) {
      const std::int64_t i = m[3 + nf + 2 * k], j = m[4 + nf + 2 * k];
      if (i < 0 || j <= i || 3 * i + 2 >= static_cast<std::int64_t>(n)) bad();
      set.push_back({static_cast<std::int32_t>(i), static_cast<std::int32_t>(j)});
    }
    if (!std::is_sorted(set.begin(), set.end())) bad();
    size_ = n;
    pattern_free_ = std::move(f);
    pattern_set_ = std::move(set);
    index_pattern_rows();
  }

  /// How often the pattern (and its ordering and symbolic analysis) was made.
  long pattern_builds() const { return pattern_builds_; }
  /// A's lower triangle as stored (its pattern: diagonal blocks, wall entries, touching pairs).
  const SparseMatrix& matrix() const { return A_; }
  Eigen::Index nonzeros() const { return A_.nonZeros(); }

 private:
  /// The pairs of a new pattern, made when a contact formed outside the last one (or the state's
  /// layout changed: same_layout false): the last pattern's pairs and the touching ones, while
  /// they number at most (1 + pattern_slack) times the touching pairs, else the touching pairs
  /// alone. Keeping the
  /// pairs that came apart covers those that touch again soon (a contact relaxing towards zero
  /// overlap flickers between iterates), so fewer patterns (ordering and symbolic analysis) are
  /// made, for a little fill; the bound keeps the fill from growing without end.
  void make_pattern_set(bool same_layout) {
    if (pattern_slack_ > 0.0 && same_layout) {
      union_set_.clear();
      std::set_union(pattern_set_.begin(), pattern_set_.end(), contact_set_.begin(),
                     contact_set_.end(), std::back_inserter(union_set_));
      if (static_cast<double>(union_set_.size()) <=
          (1.0 + pattern_slack_) * static_cast<double>(contact_set_.size())) {
        pattern_set_.swap(union_set_);
        index_pattern_rows();
        return;
      }
    }
    pattern_set_ = contact_set_;
    index_pattern_rows();
  }
  /// Where each particle's pairs (i, j) begin in pattern_set_ (sorted by i, then j): those of i
  /// are pattern_set_[pattern_row_[i], pattern_row_[i + 1]), for i up to the last pair's.
  void index_pattern_rows() {
    const std::size_t rows =
        pattern_set_.empty() ? 0 : static_cast<std::size_t>(pattern_set_.back().first) + 1;
    pattern_row_.assign(rows + 1, 0);
    for (const auto& [i, j] : pattern_set_) ++pattern_row_[static_cast<std::size_t>(i) + 1];
    for (std::size_t r = 0; r < rows; ++r) pattern_row_[r + 1] += pattern_row_[r];
  }

  /// The touching pairs of the last assembly as a sorted set of (i, j) (bucket_sort by i).
  void make_contact_set() {
    contact_set_.clear();
    for (const PairStiffness& p : contacts_) contact_set_.push_back({p.i, p.j});
    bucket_sort(
        contact_set_, [](const std::pair<std::int32_t, std::int32_t>& p) { return p.first; },
        pair_sort_);
  }

  /// Lower-triangle entries of the diagonal blocks, the wall entries and the blocks of the pairs
  /// in pattern_set_ (their state entries from the system's pair_dofs).
  template <class System>
  void build_pattern(const System& sys) {
    const std::size_t n = size_;
    triplets_.clear();
    const int N = static_cast<int>(n / 3);
    for (int i = 0; i < N; ++i)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b <= a; ++b) triplets_.emplace_back(3 * i + a, 3 * i + b, 0.0);
    for (std::size_t k = 3 * static_cast<std::size_t>(N); k < n; ++k)
      triplets_.emplace_back(static_cast<int>(k), static_cast<int>(k), 0.0);
    // A pair's entry (a, b) is stored when both state entries exist and are free, lower triangle.
    auto stored = [&](const std::array<std::int32_t, 6>& d, int a, int b) {
      return d[a] >= 0 && d[b] >= 0 && pattern_free_[d[a]] && pattern_free_[d[b]] && d[a] >= d[b];
    };
    // A pair adds its cross entries (i's coordinates with j's) and, for a wall body, the wall's
    // own block (its entries are the top wall's, in no particle's diagonal block); i's and a
    // particle j's own blocks are in already.
    pattern_dofs_.clear();
    for (const auto& [i, j] : pattern_set_) {
      const std::array<std::int32_t, 6>& d = pattern_dofs_.emplace_back(sys.pair_dofs(i, j));
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b < 6; ++b) {
          const bool own_i = a < 3 && b < 3, own_j = a >= 3 && b >= 3 && j < N;
          if (!own_i && !own_j && stored(d, a, b)) triplets_.emplace_back(d[a], d[b], 0.0);
        }
    }
    A_.resize(static_cast<int>(n), static_cast<int>(n));
    A_.setFromTriplets(triplets_.begin(), triplets_.end());
    A_.makeCompressed();
    // Where assemble() adds each entry: the particles' diagonal blocks (lower triangle, row by
    // row) and every pattern pair's 6 x 6 block in its state entries (-1: not stored).
    block_slots_.resize(static_cast<std::size_t>(N));
    for (int i = 0; i < N; ++i)
      for (int a = 0, e = 0; a < 3; ++a)
        for (int b = 0; b <= a; ++b)
          block_slots_[static_cast<std::size_t>(i)][e++] = offset(3 * i + a, 3 * i + b);
    pattern_slots_.clear();
    for (const std::array<std::int32_t, 6>& d : pattern_dofs_) {
      std::array<int, 36>& slot = pattern_slots_.emplace_back();
      // Down column d[b] a body's rows d[a] are consecutive entries: each is first looked for
      // right after the last one found.
      for (int b = 0; b < 6; ++b)
        for (int a = 0, next = -1; a < 6; ++a) {
          slot[6 * a + b] = stored(d, a, b) ? offset(d[a], d[b], next) : -1;
          if (slot[6 * a + b] >= 0) next = slot[6 * a + b] + 1;
        }
    }
    solver_.analyze(A_);
    ++pattern_builds_;
  }

  /// Where each touching pair of the last assembly is in the pattern (pattern_pair_, among
  /// the few pairs of its particle i); false when one is not (the pattern must be made again).
  bool find_pattern_pairs() {
    pattern_pair_.resize(contacts_.size());
    const std::size_t rows = pattern_row_.empty() ? 0 : pattern_row_.size() - 1;
    for (std::size_t c = 0; c < contacts_.size(); ++c) {
      const auto i = static_cast<std::size_t>(contacts_[c].i);
      if (i >= rows) return false;
      std::size_t q = pattern_row_[i];
      const std::size_t end = pattern_row_[i + 1];
      while (q < end && pattern_set_[q].second != contacts_[c].j) ++q;
      if (q == end) return false;
      pattern_pair_[c] = q;
    }
    return true;
  }
  /// The entry offsets of touching pair p's block: those of its pair q in the pattern, its
  /// state entries checked against the pattern's.
  const std::array<int, 36>& pair_slots(const PairStiffness& p, std::size_t q) const {
    const std::array<std::int32_t, 6>& d = pattern_dofs_[q];
    bool same = pattern_set_[q] == std::pair<std::int32_t, std::int32_t>{p.i, p.j};
    for (int k = 0; k < 6; ++k) same &= d[k] == p.dof[k];
    if (!same) throw std::logic_error("BackwardEulerMatrix: a contact outside the pattern");
    return pattern_slots_[q];
  }

  /// The offset in A_'s values of the stored entry (r, c), r >= c; guess: where it may be.
  int offset(int r, int c, int guess = -1) const {
    const int* rows = A_.innerIndexPtr();
    const int b = A_.outerIndexPtr()[c], e = A_.outerIndexPtr()[c + 1];
    if (guess >= b && guess < e && rows[guess] == r) return guess;
    const int* p = std::lower_bound(rows + b, rows + e, r);
    if (p == rows + e || *p != r)
      throw std::logic_error("BackwardEulerMatrix: entry outside the neighbour-list pattern");
    return static_cast<int>(p - rows);
  }

  /// The stored entry (r, c), r >= c (the wall entries; the blocks use their stored offsets).
  double& at(int r, int c) { return A_.valuePtr()[offset(r, c)]; }

  SparseMatrix A_;
  double pattern_slack_;
  // A copy of an Eigen-backed solver starts afresh (not analysed), and the next assembly
  // rebuilds the same pattern; a BlockLdltSolver copy keeps its analysis of the same pattern.
  LinearSolver solver_;
  Eigen::VectorXd u_, k_, w_;
  double denominator_ = 1.0;
  bool coupled_ = false;
  std::vector<char> free_, pattern_free_;
  std::vector<PairStiffness> contacts_;
  std::vector<std::pair<std::int32_t, std::int32_t>> contact_set_, pattern_set_, union_set_;
  BucketSortScratch<std::pair<std::int32_t, std::int32_t>> pair_sort_;
  std::vector<std::size_t> pattern_pair_;  // each contact's pair in pattern_set_
  std::vector<std::size_t> pattern_row_;   // index_pattern_rows
  std::vector<Eigen::Triplet<double, int>> triplets_;
  // Per pattern: each particle's diagonal-block offsets, each pattern pair's state entries and
  // block offsets (build_pattern).
  std::vector<std::array<int, 6>> block_slots_;
  std::vector<std::array<std::int32_t, 6>> pattern_dofs_;
  std::vector<std::array<int, 36>> pattern_slots_;
  std::size_t size_ = 0;
  long pattern_builds_ = 0;
};

}  // namespace shearjam
