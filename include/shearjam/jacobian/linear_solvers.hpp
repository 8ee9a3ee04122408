// Linear solvers for the symmetric part A of the backward Euler Newton matrix
// (backward_euler_jacobian.hpp): A = blockdiag(D_i)/h + K (+ wall entry)/h, units of a drag
// (force time / length, torque time for the angle rows), positive definite when the step is well
// posed (the geometric stiffness may make it indefinite; factorize() then says so and the stepper
// drops that term). Every solver is an Eigen sparse solver behind the same three calls:
//   analyze(A)       once per sparsity pattern (a neighbour-list build): orderings, symbolic work
//   factorize(A)     once per Newton iteration; false when A is not positive definite
//   solve(b, x)      A x = b; false when not solved to the solver's tolerance
// Which one is the default was chosen by measurement (docs/implicit.md, sections 5 and 9):
//   BlockLdltSolver        sparse LDL^T in 3 x 3 particle blocks, AMD ordering of the blocks
//                          (the default; block_ldlt.hpp)
//   SimplicialLdltSolver   sparse LDL^T, AMD ordering (Eigen's, bit for bit)
//   SimplicialLltSolver    sparse Cholesky LL^T, AMD ordering
//   ConjugateGradientSolver<Preconditioner>  preconditioned CG (IncompleteCholesky or Diagonal),
//                          relative residual 1e-10; no factorisation, so it cannot prove A
//                          positive definite (factorize() fails only when the preconditioner does)
#pragma once

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <concepts>
#include <memory>
#include <string_view>
#include <vector>

namespace shearjam {

using NewtonSparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

/// What BackwardEulerMatrix needs of a linear solver for A (lower triangle stored).
template <class S>
concept NewtonLinearSolver = std::default_initializable<S> && std::copy_constructible<S> &&
    requires(S& s, const S& cs, const NewtonSparseMatrix& A, const Eigen::VectorXd& b,
             Eigen::VectorXd& x) {
  { S::name } -> std::convertible_to<std::string_view>;
  s.analyze(A);
  { cs.analysed() } -> std::same_as<bool>;
  { s.factorize(A) } -> std::same_as<bool>;
  { cs.solve(b, x) } -> std::same_as<bool>;
};

namespace detail {
/// An Eigen solver object (not copyable) held so that a copy starts afresh, not analysed.
template <class EigenSolver>
class FreshOnCopy {
 public:
  FreshOnCopy() = default;
  FreshOnCopy(const FreshOnCopy&) : p_(std::make_unique<EigenSolver>()) {}
  FreshOnCopy& operator=(const FreshOnCopy&) {
    p_ = std::make_unique<EigenSolver>();
    analysed = false;
    return *this;
  }
  FreshOnCopy(FreshOnCopy&&) noexcept = default;
  FreshOnCopy& operator=(FreshOnCopy&&) noexcept = default;
  EigenSolver* operator->() const { return p_.get(); }
  EigenSolver& operator*() const { return *p_; }
  bool analysed = false;

 private:
  std::unique_ptr<EigenSolver> p_ = std::make_unique<EigenSolver>();
};
}  // namespace detail

namespace detail {
/// What the two simplicial factorisations share: symbolic analysis once per pattern, a solve.
template <class EigenSolver>
class SimplicialSolverBase {
 public:
  void analyze(const NewtonSparseMatrix& A) {
    s_->analyzePattern(A);
    s_.analysed = true;
  }
  bool analysed() const { return s_.analysed; }
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const {
    x = s_->solve(b);
    return true;
  }

 protected:
  FreshOnCopy<EigenSolver> s_;
};
}  // namespace detail

/// Sparse LDL^T with the AMD ordering, permuted by this class instead of by Eigen. Eigen's
/// SimplicialLDLT<Lower, AMDOrdering> copies A into P A P^T (its upper triangle) at every
/// factorisation, the index work of permute_symm_to_symm and an allocation each time (3 % of the
/// paper's scene, docs/performance.md). Here analyze() orders the pattern as Eigen does (AMD on
/// the symmetric pattern, P = Pinv^-1) and records, for each stored entry of P A P^T, the entry
/// of A it copies; factorize() copies the values (one gather) and factorises with the natural
/// ordering on the upper triangle, which Eigen takes without a copy; solve() applies P before
/// and P^-1 after the triangular solves, as Eigen's solve does. The same operations in the same
/// order as Eigen::SimplicialLDLT<NewtonSparseMatrix, Lower> (AMD): the factors and every
/// solution to the bit (tests/jacobian_test.cpp). Positive definite <=> every D > 0.
class SimplicialLdltSolver {
 public:
  static constexpr std::string_view name = "ldlt";
  void analyze(const NewtonSparseMatrix& A) {
    {
      NewtonSparseMatrix full;
      full = A.selfadjointView<Eigen::Lower>();
      Eigen::AMDOrdering<int> amd;
      amd(full, inverse_order_);
    }
    order_ = inverse_order_.inverse();
    // P A P^T of a matrix holding each stored entry's index: where every value comes from
    // (indices below 2^53 are exact doubles).
    NewtonSparseMatrix index = A;
    for (Eigen::Index k = 0; k < index.nonZeros(); ++k)
      index.valuePtr()[k] = static_cast<double>(k);
    ordered_.resize(A.rows(), A.cols());
    ordered_.selfadjointView<Eigen::Upper>() =
        index.selfadjointView<Eigen::Lower>().twistedBy(order_);
    source_.resize(static_cast<std::size_t>(ordered_.nonZeros()));
    for (std::size_t q = 0; q < source_.size(); ++q)
      source_[q] = static_cast<int>(ordered_.valuePtr()[q]);
    s_->analyzePattern(ordered_);
    s_.analysed = true;
  }
  bool analysed() const { return s_.analysed; }
  bool factorize(const NewtonSparseMatrix& A) {
    const double* from = A.valuePtr();
    double* to = ordered_.valuePtr();
    for (std::size_t q = 0; q < source_.size(); ++q) to[q] = from[source_[q]];
    s_->factorize(ordered_);
    return s_->info() == Eigen::Success && s_->vectorD().minCoeff() > 0.0;
  }
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const {
    ordered_rhs_ = order_ * b;
    x = inverse_order_ * s_->solve(ordered_rhs_);
    return true;
  }

 private:
  using Ordering = Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int>;
  detail::FreshOnCopy<
      Eigen::SimplicialLDLT<NewtonSparseMatrix, Eigen::Upper, Eigen::NaturalOrdering<int>>>
      s_;
  Ordering order_, inverse_order_;  // P (new index of each entry) and P^-1, as Eigen's m_P, m_Pinv
  NewtonSparseMatrix ordered_;      // the upper triangle of P A P^T
  std::vector<int> source_;         // ordered_'s q-th stored value is A's source_[q]-th
  mutable Eigen::VectorXd ordered_rhs_;
};

/// Sparse Cholesky LL^T (Eigen::SimplicialLLT, AMD ordering); fails on a non-positive pivot.
class SimplicialLltSolver
    : public detail::SimplicialSolverBase<Eigen::SimplicialLLT<NewtonSparseMatrix, Eigen::Lower>> {
 public:
  static constexpr std::string_view name = "llt";
  bool factorize(const NewtonSparseMatrix& A) {
    s_->factorize(A);
    return s_->info() == Eigen::Success;
  }
};

/// Preconditioned conjugate gradients on the lower triangle, relative residual 1e-10.
template <class Preconditioner>
class ConjugateGradientSolver {
 public:
  static constexpr double tolerance = 1e-10;
  static constexpr std::string_view name =
      std::is_same_v<Preconditioner, Eigen::DiagonalPreconditioner<double>> ? "cg_diagonal"
                                                                            : "cg_ichol";
  void analyze(const NewtonSparseMatrix& A) {
    s_->setTolerance(tolerance);
    s_->analyzePattern(A);
    s_.analysed = true;
  }
  bool analysed() const { return s_.analysed; }
  bool factorize(const NewtonSparseMatrix& A) {
    s_->factorize(A);
    return s_->info() == Eigen::Success;
  }
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const {
    x = s_->solve(b);
    return s_->info() == Eigen::Success;
  }

 private:
  detail::FreshOnCopy<Eigen::ConjugateGradient<NewtonSparseMatrix, Eigen::Lower, Preconditioner>>
      s_;
};

using CgIncompleteCholeskySolver = ConjugateGradientSolver<
    Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>>>;
using CgDiagonalSolver = ConjugateGradientSolver<Eigen::DiagonalPreconditioner<double>>;

static_assert(NewtonLinearSolver<SimplicialLdltSolver>);
static_assert(NewtonLinearSolver<SimplicialLltSolver>);
static_assert(NewtonLinearSolver<CgIncompleteCholeskySolver>);
static_assert(NewtonLinearSolver<CgDiagonalSolver>);

}  // namespace shearjam
