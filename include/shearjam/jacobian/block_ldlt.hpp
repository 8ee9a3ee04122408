// BlockLdltSolver: sparse LDL^T of the Newton matrix A in 3 x 3 blocks, one per particle.
//
// A's state entries come in triples (x, y, theta of particle i: entries 3i, 3i+1, 3i+2), and a
// pair's coupling fills the whole 3 x 3 block of the two particles, so A is a sparse matrix of
// dense 3 x 3 blocks. The entries after the last full triple (the top wall's x and H) form one
// last block, padded to 3 x 3 with a unit diagonal that touches nothing (zero right-hand side,
// zero solution). This class factorises
//   P A P^T = L D L^T,   L unit lower block triangular, D block diagonal (3 x 3 blocks),
// with P the AMD ordering of the block graph (Eigen's AMDOrdering on the particles' pattern,
// a third of the size of the scalar one), by the up-looking algorithm of Davis's LDL (the one
// Eigen's SimplicialLDLT uses) with every scalar operation a 3 x 3 one:
//   for each block column k: solve L(0:k,0:k) Y = A(0:k, k) along the elimination tree,
//   L(k, i) = Y_i^T D_i^-1,   D_k = A_kk - sum_i L(k, i) Y_i.
// The same flops as the scalar factorisation, but one index per 9 values instead of one per
// value, and dense 3 x 3 arithmetic the compiler unrolls.
// Positive definite <=> every D_k is (a block LDL^T is a congruence): each D_k is factorised
// by Cholesky, and a pivot that is not > 0 (NaN included) makes factorize() return false.
// The round-off is not the scalar LDL^T's (another elimination order within a block and
// another ordering), so solutions agree with SimplicialLdltSolver's to round-off, not to the bit;
// for a given pattern the operations are fixed, so a run is reproducible bit for bit.
#pragma once

#include <Eigen/Core>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <shearjam/jacobian/linear_solvers.hpp>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

// numeric() has an AVX2 copy, chosen at run time (GCC on x86-64). Not in a build that lets Eigen
// fuse multiply-adds (-mfma, -march=native): Eigen's portable kernel then rounds otherwise, and
// the two would not give the same bits.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__FMA__)
#define SHEARJAM_BLOCK_LDLT_AVX2 1
#endif

namespace shearjam {

class BlockLdltSolver {
 public:
  static constexpr std::string_view name = "block_ldlt";
  static constexpr int block = 3;  // state entries per block (a particle's x, y, theta)

  /// Orders the block graph of A's pattern (lower triangle stored), makes the elimination tree,
  /// the pattern of L and where each stored value of A goes.
  void analyze(const NewtonSparseMatrix& A) {
    n_ = static_cast<int>(A.rows());
    nb_ = (n_ + block - 1) / block;
    const std::size_t nb = static_cast<std::size_t>(nb_);
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    // The block pattern below the diagonal by block columns (edge e: rows edge_row[e] > j of
    // block column j, sorted), marking each block row once per block column.
    std::vector<int> edge_begin(nb + 1, 0), edge_row, mark(nb, -1);
    for (int j = 0; j < nb_; ++j) {
      const int first = static_cast<int>(edge_row.size());
      for (int c = block * j; c < std::min(n_, block * j + block); ++c)
        for (int s = outer[c]; s < outer[c + 1]; ++s) {
          if (inner[s] < c)
            throw std::invalid_argument("BlockLdltSolver: A must hold its lower triangle only");
          const int i = inner[s] / block;
          if (i != j && mark[i] != j) {
            mark[i] = j;
            edge_row.push_back(i);
          }
        }
      std::sort(edge_row.begin() + first, edge_row.end());
      edge_begin[j + 1] = static_cast<int>(edge_row.size());
    }
    const int edges = edge_begin[nb_];
    {
      // AMD on the block graph (Eigen symmetrises the lower pattern, diagonal included).
      std::vector<int> graph_outer(nb + 1), graph_inner;
      graph_inner.reserve(static_cast<std::size_t>(edges) + nb);
      for (int j = 0; j < nb_; ++j) {
        graph_inner.push_back(j);
        graph_inner.insert(graph_inner.end(), edge_row.begin() + edge_begin[j],
                           edge_row.begin() + edge_begin[j + 1]);
        graph_outer[j + 1] = static_cast<int>(graph_inner.size());
      }
      const std::vector<double> ones(graph_inner.size(), 1.0);
      const NewtonSparseMatrix graph =
          Eigen::Map<const NewtonSparseMatrix>(nb_, nb_, static_cast<int>(graph_inner.size()),
                                               graph_outer.data(), graph_inner.data(), ones.data());
      Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> inverse_order;
      Eigen::AMDOrdering<int> amd;
      amd(graph, inverse_order);  // inverse_order(new) = old, as Eigen's m_Pinv
      old_of_new_.assign(inverse_order.indices().data(), inverse_order.indices().data() + nb_);
    }
    new_of_old_.assign(nb, 0);
    for (int k = 0; k < nb_; ++k) new_of_old_[static_cast<std::size_t>(old_of_new_[k])] = k;
    // The upper block pattern of P A P^T by columns (rows i < k of column k, in no particular
    // order: the factorisation does not need them sorted) and the place of each edge in it.
    up_.assign(nb + 1, 0);
    auto upper_of = [&](int e, int j) {
      const int a = new_of_old_[static_cast<std::size_t>(edge_row[e])],
                b = new_of_old_[static_cast<std::size_t>(j)];
      return std::pair{std::max(a, b), std::min(a, b)};  // (column, row)
    };
    for (int j = 0; j < nb_; ++j)
      for (int e = edge_begin[j]; e < edge_begin[j + 1]; ++e) ++up_[upper_of(e, j).first + 1];
    for (int k = 0; k < nb_; ++k) up_[k + 1] += up_[k];
    ui_.resize(static_cast<std::size_t>(edges));
    std::vector<int> edge_place(static_cast<std::size_t>(edges));  // each edge's place in ui_
    {
      std::vector<int> next(up_.begin(), up_.end() - 1);
      for (int j = 0; j < nb_; ++j)
        for (int e = edge_begin[j]; e < edge_begin[j + 1]; ++e) {
          const auto [col, row] = upper_of(e, j);
          edge_place[e] = next[col]++;
          ui_[edge_place[e]] = row;
        }
    }
    // Where each stored scalar of A goes: the element (a, b) of a diagonal block (and its mirror
    // (b, a)) or of the upper block (row node < column node) it lies in, transposed when its
    // row node comes after its column node in the new order.
    target_.clear();
    mirror_.clear();
    target_.reserve(static_cast<std::size_t>(A.nonZeros()));
    std::vector<int> place(nb, -1);
    for (int j = 0; j < nb_; ++j) {
      for (int e = edge_begin[j]; e < edge_begin[j + 1]; ++e) place[edge_row[e]] = edge_place[e];
      const int nj = new_of_old_[static_cast<std::size_t>(j)];
      for (int c = block * j; c < std::min(n_, block * j + block); ++c)
        for (int s = outer[c]; s < outer[c + 1]; ++s) {
          const int r = inner[s], i = r / block;
          const int a = r % block, b = c % block;
          if (i == j) {
            target_.push_back(diagonal_offset(nj) + a + block * b);  // column-major 3 x 3
            mirror_.push_back(a == b ? -1 : diagonal_offset(nj) + b + block * a);
          } else {
            const bool ahead = new_of_old_[static_cast<std::size_t>(i)] < nj;  // i's rows on top
            target_.push_back(upper_offset(place[i]) + (ahead ? a + block * b : b + block * a));
            mirror_.push_back(-1);
          }
        }
    }
    values_.assign(static_cast<std::size_t>(block_size) * (nb + static_cast<std::size_t>(edges)),
                   0.0);
    padded_.clear();
    for (int e = n_; e < nb_ * block; ++e)
      padded_.push_back(diagonal_offset(new_of_old_[static_cast<std::size_t>(e / block)]) +
                        (e % block) * (block + 1));
    symbolic();
    analysed_ = true;
  }
  bool analysed() const { return analysed_; }

  /// L and D of A's values (A with the pattern given to analyze); false when A is not positive
  /// definite (a pivot of some D_k is not > 0, or not finite).
  bool factorize(const NewtonSparseMatrix& A) {
    std::fill(values_.begin(), values_.end(), 0.0);
    const double* from = A.valuePtr();
    for (std::size_t s = 0; s < target_.size(); ++s) {
      values_[static_cast<std::size_t>(target_[s])] = from[s];
      if (mirror_[s] >= 0) values_[static_cast<std::size_t>(mirror_[s])] = from[s];
    }
    for (const int e : padded_) values_[static_cast<std::size_t>(e)] = 1.0;
    return numeric();
  }

  /// x = A^-1 b with the last factorisation.
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const {
    work_.assign(static_cast<std::size_t>(block * nb_), 0.0);
    for (int e = 0; e < n_; ++e) work_[static_cast<std::size_t>(entry_of(e))] = b[e];
    // L z = P b (column by column), z <- D^-1 z, L^T y = z (row by row).
    double* const w = work_.data();
    for (int j = 0; j < nb_; ++j) {
      const Vec3 zj = Vec3Map(w + block * j);
      for (int p = lp_[j]; p < lp_[j + 1]; ++p)
        Vec3Map(w + block * li_[p]).noalias() -= ConstBlockMap(lx_.data() + block_size * p) * zj;
    }
    for (int j = 0; j < nb_; ++j) {
      const Vec3 zj = Vec3Map(w + block * j);
      Vec3Map(w + block * j).noalias() = ConstBlockMap(inverse_d_.data() + block_size * j) * zj;
    }
    for (int j = nb_ - 1; j >= 0; --j) {
      Vec3 yj = Vec3Map(w + block * j);
      for (int p = lp_[j]; p < lp_[j + 1]; ++p)
        yj.noalias() -=
            ConstBlockMap(lx_.data() + block_size * p).transpose() * Vec3Map(w + block * li_[p]);
      Vec3Map(w + block * j) = yj;
    }
    x.resize(n_);
    for (int e = 0; e < n_; ++e) x[e] = work_[static_cast<std::size_t>(entry_of(e))];
    return true;
  }

  /// Which update kernel numeric() uses: the best the CPU has, or the portable one (for tests
  /// and benchmarks; the factors are the same to the bit).
  enum class Kernel { best, portable };
  void set_kernel(Kernel k) { kernel_ = k; }
  /// Whether best means the AVX2 kernel on this CPU.
  static bool avx2_kernel_available() {
#if defined(SHEARJAM_BLOCK_LDLT_AVX2)
    return cpu_has_avx2();
#else
    return false;
#endif
  }

  /// Stored blocks of L (below the diagonal), for reports and tests.
  int factor_blocks() const { return analysed_ ? lp_[nb_] : 0; }

 private:
  static constexpr int block_size = block * block;
  using Block = Eigen::Matrix<double, block, block>;
  using BlockMap = Eigen::Map<Block>;
  using ConstBlockMap = Eigen::Map<const Block>;
  using Vec3 = Eigen::Matrix<double, block, 1>;
  using Vec3Map = Eigen::Map<Vec3>;
  static constexpr int y_block_size = 4 * block;  // numeric()'s Y: 4 x 3, column stride 4
  using YMap = Eigen::Map<Block, 0, Eigen::OuterStride<4>>;

  int diagonal_offset(int k) const { return block_size * k; }
  /// Where state entry e lies in a permuted, padded vector.
  int entry_of(int e) const {
    return block * new_of_old_[static_cast<std::size_t>(e / block)] + e % block;
  }
  int upper_offset(int q) const { return block_size * (nb_ + q); }

  /// Elimination tree and column counts of L (Davis's ldl_symbolic on the block pattern).
  void symbolic() {
    const std::size_t nb = static_cast<std::size_t>(nb_);
    parent_.assign(nb, -1);
    std::vector<int> count(nb, 0);
    flag_.assign(nb, -1);
    for (int k = 0; k < nb_; ++k) {
      flag_[k] = k;
      for (int p = up_[k]; p < up_[k + 1]; ++p)
        for (int i = ui_[p]; flag_[i] != k; i = parent_[i]) {
          if (parent_[i] == -1) parent_[i] = k;
          ++count[i];
          flag_[i] = k;
        }
    }
    lp_.assign(nb + 1, 0);
    for (int k = 0; k < nb_; ++k) lp_[k + 1] = lp_[k] + count[k];
    li_.assign(static_cast<std::size_t>(lp_[nb_]), 0);
    // One value more than L's blocks: the AVX2 update loads each column of a block 4 wide.
    lx_.assign(static_cast<std::size_t>(block_size) * static_cast<std::size_t>(lp_[nb_]) + 1, 0.0);
    inverse_d_.assign(static_cast<std::size_t>(block_size) * nb, 0.0);
    y_.assign(static_cast<std::size_t>(y_block_size) * nb, 0.0);
    pattern_.assign(nb, 0);
    filled_.assign(nb, 0);
  }

  /// Davis's ldl_numeric, block by block, with the update kernel of the best instruction set
  /// (the AVX2 one where the CPU has it and the kernel is best). Both kernels make every entry of
  /// an update with the operations and order of Eigen's 3 x 3 lazy product: with a_k =
  /// L_rk y_kc, (a_0 + a_1) + a_2 in rows 0 and 1 and a_0 + (a_1 + a_2) in row 2, subtracted
  /// from Y_rc (and the build has no FMA contraction, -ffp-contract=off), so the factors are the
  /// same to the bit either way (tests/jacobian_test.cpp).
  bool numeric() {
#if defined(SHEARJAM_BLOCK_LDLT_AVX2)
    if (kernel_ == Kernel::best && cpu_has_avx2()) return numeric_avx2();
#endif
    return numeric_loop<false>();
  }
#if defined(SHEARJAM_BLOCK_LDLT_AVX2)
  static bool cpu_has_avx2() {
    static const bool has = __builtin_cpu_supports("avx2");
    return has;
  }
  [[gnu::target("avx2")]] bool numeric_avx2() { return numeric_loop<true>(); }
#endif

  /// The up-looking loop. Y holds one 4 x 3 block per node (column stride 4, the fourth row
  /// unused), so that the AVX2 kernel reads and writes whole columns.
  template <bool Avx2>
  [[gnu::always_inline]] bool numeric_loop() {
    std::fill(filled_.begin(), filled_.end(), 0);
    std::fill(flag_.begin(), flag_.end(), -1);
    for (int k = 0; k < nb_; ++k) {
      // Scatter column k of the upper pattern into Y; the rows of L(k, :) in topological order.
      int top = nb_;
      flag_[k] = k;
      for (int p = up_[k]; p < up_[k + 1]; ++p) {
        int i = ui_[p];
        YMap(y_.data() + y_block_size * i) = BlockMap(values_.data() + upper_offset(p));
        int len = 0;
        for (; flag_[i] != k; i = parent_[i]) {
          pattern_[len++] = i;
          flag_[i] = k;
        }
        while (len > 0) pattern_[--top] = pattern_[--len];
      }
      Block d = BlockMap(values_.data() + diagonal_offset(k));
      for (; top < nb_; ++top) {
        const int i = pattern_[top];
        double* const y_i = y_.data() + y_block_size * i;
        const Block yi = YMap(y_i);
        std::fill(y_i, y_i + y_block_size, 0.0);
        const int end = lp_[i] + filled_[i];
        // Y_t -= L(t, i) Y_i for the rows t of L's column i made so far.
        if constexpr (Avx2) {
          update_avx2(lp_[i], end, yi);
        } else {
          for (int p = lp_[i]; p < end; ++p)
            YMap(y_.data() + y_block_size * li_[p]).noalias() -=
                BlockMap(lx_.data() + block_size * p).lazyProduct(yi);
        }
        // L(k, i) = Y_i^T D_i^-1; D_k -= L(k, i) Y_i.
        BlockMap l_ki(lx_.data() + block_size * end);
        l_ki.noalias() = yi.transpose().lazyProduct(BlockMap(inverse_d_.data() + block_size * i));
        d.noalias() -= l_ki.lazyProduct(yi);
        li_[end] = k;
        ++filled_[i];
      }
      if (!invert_positive_definite(d, inverse_d_.data() + block_size * k)) return false;
    }
    return true;
  }

#if defined(SHEARJAM_BLOCK_LDLT_AVX2)
  /// The AVX2 update: each column of L(t, i) and of Y_t in one register of 4 (the fourth lane
  /// reads the next value of L, or lx_'s extra one, and lands in Y's unused fourth row).
  [[gnu::always_inline]] void update_avx2(int p0, int p1, const Block& yi) {
    typedef double V4 __attribute__((vector_size(32)));
    typedef long long M4 __attribute__((vector_size(32)));
    // Eigen's order, row by row (its packet path for rows 0-1, its scalar redux for row 2).
#define SHEARJAM_SUM3(a, b, c) \
  __builtin_shuffle(((a) + (b)) + (c), (a) + ((b) + (c)), M4{0, 1, 6, 3})
#define SHEARJAM_SPLAT(a) \
  V4 { a, a, a, a }
    const V4 b00 = SHEARJAM_SPLAT(yi(0, 0)), b10 = SHEARJAM_SPLAT(yi(1, 0)),
             b20 = SHEARJAM_SPLAT(yi(2, 0)), b01 = SHEARJAM_SPLAT(yi(0, 1)),
             b11 = SHEARJAM_SPLAT(yi(1, 1)), b21 = SHEARJAM_SPLAT(yi(2, 1)),
             b02 = SHEARJAM_SPLAT(yi(0, 2)), b12 = SHEARJAM_SPLAT(yi(1, 2)),
             b22 = SHEARJAM_SPLAT(yi(2, 2));
#undef SHEARJAM_SPLAT
    for (int p = p0; p < p1; ++p) {
      const double* l = lx_.data() + block_size * p;
      double* t = y_.data() + y_block_size * li_[p];
      V4 l0, l1, l2, t0, t1, t2;
      __builtin_memcpy(&l0, l, sizeof l0);
      __builtin_memcpy(&l1, l + 3, sizeof l1);
      __builtin_memcpy(&l2, l + 6, sizeof l2);
      __builtin_memcpy(&t0, t, sizeof t0);
      __builtin_memcpy(&t1, t + 4, sizeof t1);
      __builtin_memcpy(&t2, t + 8, sizeof t2);
      t0 = t0 - SHEARJAM_SUM3(l0 * b00, l1 * b10, l2 * b20);
      t1 = t1 - SHEARJAM_SUM3(l0 * b01, l1 * b11, l2 * b21);
      t2 = t2 - SHEARJAM_SUM3(l0 * b02, l1 * b12, l2 * b22);
      __builtin_memcpy(t, &t0, sizeof t0);
      __builtin_memcpy(t + 4, &t1, sizeof t1);
      __builtin_memcpy(t + 8, &t2, sizeof t2);
    }
#undef SHEARJAM_SUM3
  }
#endif

  /// inverse = d^-1 of a symmetric 3 x 3 block (its lower triangle read) by Cholesky d = G G^T;
  /// false when a pivot is not > 0 (d not positive definite, or not finite).
  static bool invert_positive_definite(const Block& d, double* inverse) {
    const double p0 = d(0, 0);
    if (!(p0 > 0.0)) return false;
    const double g00 = std::sqrt(p0);
    const double g10 = d(1, 0) / g00, g20 = d(2, 0) / g00;
    const double p1 = d(1, 1) - g10 * g10;
    if (!(p1 > 0.0)) return false;
    const double g11 = std::sqrt(p1);
    const double g21 = (d(2, 1) - g20 * g10) / g11;
    const double p2 = d(2, 2) - g20 * g20 - g21 * g21;
    if (!(p2 > 0.0)) return false;
    const double g22 = std::sqrt(p2);
    // H = G^-1 (lower), d^-1 = H^T H.
    const double h00 = 1.0 / g00, h11 = 1.0 / g11, h22 = 1.0 / g22;
    const double h10 = -g10 * h00 * h11;
    const double h21 = -g21 * h11 * h22;
    const double h20 = -(g20 * h00 + g21 * h10) * h22;
    BlockMap m(inverse);
    m(0, 0) = h00 * h00 + h10 * h10 + h20 * h20;
    m(1, 0) = m(0, 1) = h11 * h10 + h21 * h20;
    m(2, 0) = m(0, 2) = h22 * h20;
    m(1, 1) = h11 * h11 + h21 * h21;
    m(2, 1) = m(1, 2) = h22 * h21;
    m(2, 2) = h22 * h22;
    return std::isfinite(m(0, 0) + m(1, 1) + m(2, 2) + m(1, 0) + m(2, 0) + m(2, 1));
  }

  int n_ = 0, nb_ = 0;
  bool analysed_ = false;
  std::vector<int> old_of_new_, new_of_old_;  // the block ordering P and its inverse
  std::vector<int> up_, ui_;                  // upper block pattern of P A P^T, by columns
  std::vector<int> target_, mirror_;          // where A's s-th stored value goes in values_
  std::vector<int> padded_;                   // the padding's unit diagonal entries in values_
  std::vector<double> values_;                // P A P^T: nb diagonal blocks, then upper blocks
  std::vector<int> parent_, lp_, li_;         // elimination tree, L's block columns and rows
  std::vector<double> lx_, inverse_d_;        // L's blocks, D_k^-1
  std::vector<double> y_;                     // numeric(): one block per node
  std::vector<int> pattern_, flag_, filled_;  // numeric(): the reach, marks, blocks made per column
  mutable std::vector<double> work_;          // solve()
  Kernel kernel_ = Kernel::best;
};

static_assert(NewtonLinearSolver<BlockLdltSolver>);

}  // namespace shearjam
