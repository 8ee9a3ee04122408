// The Jacobian blocks of the implicit stepper against central differences of the existing force
// code (issue 8): the stiffness of one contact for every shape pair in both argument orders, the
// assembled stiffness of a packing between rough walls (the top wall moving rigidly with x_top,
// H), and the whole force-form backward Euler Jacobian (drag with its orientation dependence,
// Jeffery rotation, affine flow and the stress-control coupling of the wall).
#include <gtest/gtest.h>

#include <cstring>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <shearjam/jacobian/backward_euler_jacobian.hpp>
#include <shearjam/jacobian/block_ldlt.hpp>
#include <shearjam/jacobian/contact_stiffness.hpp>
#include <shearjam/jacobian/overlap_derivatives.hpp>
#include <tuple>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

// ---- one pair
// ------------------------------------------------------------------------------------

/// The generalized contact force on q = (x_i, y_i, theta_i, x_j, y_j, theta_j) as the force code
/// computes it (contact_forces.hpp): -f n on i, +f n on j, torques (cp - c) x F.
template <class SI, class SJ>
Vector6d code_force(const Hookean& law, const SI& si, const SJ& sj, const Vector6d& q,
                    ContactGeometry* out = nullptr) {
  const Pose pi{Vec2{q[0], q[1]}, q[2]}, pj{Vec2{q[3], q[4]}, q[5]};
  const ContactGeometry g = contact(si, pi, sj, pj);
  if (out) *out = g;
  Vector6d G = Vector6d::Zero();
  if (g.signed_distance >= 0.0) return G;
  const Vec2 f = law.force(-g.signed_distance) * g.normal;
  G << -f.x(), -f.y(), SI::has_orientation ? -cross(g.contact_point - pi.centre, f) : 0.0, f.x(),
      f.y(), SJ::has_orientation ? cross(g.contact_point - pj.centre, f) : 0.0;
  return G;
}

/// Which closed-form regime the geometry is in (flank locks and cap branches): a central
/// difference is meaningful only when all its evaluations share it.
template <class S>
int regime(const S& s, const Vec2& n, double theta) {
  if constexpr (S::has_smooth_support) {
    return 0;
  } else {
    const Vec2 e = unit(theta);
    if (s.is_flank_normal(n, e)) return 1;
    return n.dot(e) > 0.0 ? 2 : 3;
  }
}

template <class SI, class SJ>
struct PairCase {
  using first = SI;
  using second = SJ;
};

template <class T>
class PairStiffnessTest : public ::testing::Test {};
using Pairs =
    ::testing::Types<PairCase<Disc, Disc>, PairCase<Disc, Ellipse>, PairCase<Ellipse, Disc>,
                     PairCase<Ellipse, Ellipse>, PairCase<Disc, Spherocylinder>,
                     PairCase<Spherocylinder, Disc>, PairCase<Spherocylinder, Spherocylinder>,
                     PairCase<Ellipse, Spherocylinder>, PairCase<Spherocylinder, Ellipse>>;
TYPED_TEST_SUITE(PairStiffnessTest, Pairs);

template <class S>
S make_shape(double a, double alpha) {
  if constexpr (S::has_orientation)
    return S(a, a / alpha);
  else
    return S(a);
}

TYPED_TEST(PairStiffnessTest, ForceAndStiffnessAreMinusTheFirstAndSecondDerivativesOfTheEnergy) {
  using SI = typename TypeParam::first;
  using SJ = typename TypeParam::second;
  const Hookean law({1e3});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int checked = 0, locked = 0, free_normal = 0;
  for (int trial = 0; trial < 4000 && checked < 60; ++trial) {
    const SI si = make_shape<SI>(0.6 + 0.8 * u01(rng), 2.0 + 2.0 * u01(rng));
    const SJ sj = make_shape<SJ>(0.6 + 0.8 * u01(rng), 2.0 + 2.0 * u01(rng));
    Vector6d q;
    const double reach = si.bounding_radius() + sj.bounding_radius();
    const double angle = 2.0 * pi * u01(rng), dist = reach * u01(rng);
    q << 0.3, -0.2, pi * (2.0 * u01(rng) - 1.0), 0.3 + dist * std::cos(angle),
        -0.2 + dist * std::sin(angle), pi * (2.0 * u01(rng) - 1.0);
    ContactGeometry g;
    const Vector6d G = code_force(law, si, sj, q, &g);
    const double delta = -g.signed_distance;
    const double b_min = std::min(si.width(), sj.width());
    // Shallow contacts (deep crossed ones have several common normals), away from the
    // parallel-flank blend of spherocylinders.
    if (!(delta > 1e-3 * b_min && delta < 0.05 * b_min)) continue;
    if constexpr (!SI::has_smooth_support && !SJ::has_smooth_support) {
      if (std::abs(std::sin(q[5] - q[2])) < 0.05) continue;
    }
    const Pose pi_{Vec2{q[0], q[1]}, q[2]}, pj{Vec2{q[3], q[4]}, q[5]};
    const OverlapDerivatives d = overlap_derivatives(si, pi_, sj, pj, g);
    const int ri = regime(si, g.normal, q[2]), rj = regime(sj, g.normal, q[5]);
    const double eps = 1e-6;
    Matrix6d fd;
    bool same_regime = true;
    for (int k = 0; k < 6; ++k) {
      Vector6d qp = q, qm = q;
      qp[k] += eps;
      qm[k] -= eps;
      ContactGeometry gp, gm;
      const Vector6d Gp = code_force(law, si, sj, qp, &gp), Gm = code_force(law, si, sj, qm, &gm);
      same_regime = same_regime && regime(si, gp.normal, qp[2]) == ri &&
                    regime(si, gm.normal, qm[2]) == ri && regime(sj, gp.normal, qp[5]) == rj &&
                    regime(sj, gm.normal, qm[5]) == rj;
      fd.col(k) = -(Gp - Gm) / (2.0 * eps);
    }
    if (!same_regime) continue;
    ++checked;
    (ri == 1 || rj == 1) ? ++locked : ++free_normal;
    const Vector6d G_analytic = contact_generalized_force(law, delta, d);
    const double fscale = law.force(delta);
    for (int k = 0; k < 6; ++k)
      EXPECT_NEAR(G_analytic[k], G[k], 1e-8 * fscale)
          << "generalized force entry " << k << ", trial " << trial;
    const Matrix6d K = contact_stiffness(law, delta, d);
    const double kscale = K.cwiseAbs().maxCoeff();
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c)
        EXPECT_NEAR(K(r, c), fd(r, c), 1e-5 * kscale)
            << "stiffness entry (" << r << ", " << c << "), trial " << trial
            << (ri == 1 || rj == 1 ? " (flank)" : " (free normal)");
    EXPECT_LT((K - K.transpose()).cwiseAbs().maxCoeff(), 1e-12 * kscale) << "K is a Hessian";
  }
  EXPECT_GE(checked, 30) << "too few contacts sampled";
  if constexpr (!SI::has_smooth_support || !SJ::has_smooth_support) {
    EXPECT_GE(locked, 3) << "no flank contact sampled";
    EXPECT_GE(free_normal, 3) << "no cap contact sampled";
  }
}

template <class S>
class SupportDerivativesTest : public ::testing::Test {};
using SupportShapes = ::testing::Types<Disc, Ellipse, Spherocylinder>;
TYPED_TEST_SUITE(SupportDerivativesTest, SupportShapes);

TYPED_TEST(SupportDerivativesTest, BothFormsAreTheCentralDifferencesOfTheSupportFunction) {
  // Oracle: h(phi) = support(n(phi), theta) differenced in phi (step 1e-4: truncation about
  // 1e-9, round-off about 1e-8 in the second difference), at random normals and orientations
  // away from a spherocylinder's flank normals (where its h is not differentiable). The angle
  // form and the trig-free form (n and the unit axis) must both match it.
  using S = TypeParam;
  static_assert(has_trig_free_support_derivatives<S>);
  const S s = make_shape<S>(1.3, 3.0);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-pi, pi);
  const double eps = 1e-4;
  auto h = [&](double phi, double theta) { return s.support(unit(phi), theta); };
  int checked = 0;
  for (int k = 0; k < 200; ++k) {
    const double phi = angle(rng), theta = angle(rng);
    if (std::abs(std::cos(phi - theta)) < 0.05) continue;
    const double d1 = (h(phi + eps, theta) - h(phi - eps, theta)) / (2.0 * eps);
    const double d2 =
        (h(phi + eps, theta) - 2.0 * h(phi, theta) + h(phi - eps, theta)) / (eps * eps);
    const SupportDerivatives by_angle = s.support_derivatives(phi, theta);
    const SupportDerivatives trig_free = s.support_derivatives_along(unit(phi), unit(theta));
    for (const SupportDerivatives& d : {by_angle, trig_free}) {
      EXPECT_NEAR(d.h, h(phi, theta), 1e-14) << "phi " << phi << ", theta " << theta;
      EXPECT_NEAR(d.dh, d1, 1e-7) << "phi " << phi << ", theta " << theta;
      EXPECT_NEAR(d.d2h, d2, 1e-5) << "phi " << phi << ", theta " << theta;
    }
    ++checked;
  }
  EXPECT_GT(checked, 150);
}

TEST(PairStiffness, DiscPairMatchesTheClosedForm) {
  // U = k delta^2 / 2, delta = R - |r|: K_rr = k n n^T - k delta (I - n n^T) / |r| on c_j.
  const Hookean law({2.0});
  const Disc a(1.0), b(1.4);
  const Pose pa{Vec2{0.0, 0.0}, 0.0}, pb{Vec2{0.9, 0.6}, 0.0};
  const ContactGeometry g = contact(a, pa, b, pb);
  const double d = std::hypot(0.9, 0.6), delta = 1.2 - d;
  const Vec2 n{0.9 / d, 0.6 / d};
  const Matrix6d K = contact_stiffness(law, delta, overlap_derivatives(a, pa, b, pb, g));
  const Eigen::Matrix2d P = Eigen::Matrix2d::Identity() - n * n.transpose();
  const Eigen::Matrix2d expect = 2.0 * n * n.transpose() - 2.0 * delta / d * P;
  EXPECT_LT((K.block<2, 2>(3, 3) - expect).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((K.block<2, 2>(0, 3) + expect).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(K.col(2).cwiseAbs().maxCoeff(), 0.0) << "a disc has no orientation";
}

// ---- a packing between walls
// ---------------------------------------------------------------------

using Walls = RoughWalls<Ellipse>;
using System = OverdampedSystem<Ellipse, Hookean, StokesDrag, Walls>;

/// 24 ellipses compressed at P = 5 with soft contacts (k = 100): many contacts, wall ones too.
struct Packing {
  System sys;
  state_type x;
};
const Packing& packed() {
  static const Packing p = [] {
    auto sim = testing::walled_scene<Ellipse, Ellipse, Dopri5>(
        24, 3.0, 0.4, 5, {Control::pressure, 0.0, 5.0, 0.0},
        {.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0}, 100.0);
    sim.advance_to(20.0);
    Packing out{sim.system(), sim.state()};
    out.sys.force_rebuild(out.x);
    return out;
  }();
  return p;
}
System packing() { return packed().sys; }
const state_type& packing_state() { return packed().x; }

/// The generalized contact force on every state entry: (F_x, F_y, T) per particle, then the
/// contact force of the particles on the top wall (x_top, H).
Eigen::VectorXd generalized_forces(System& sys, const state_type& x) {
  state_type v(x.size());
  sys.evaluate(x, v, 0.0);
  const auto& cf = sys.contact_forces();
  const std::int32_t n = sys.particle_count();
  Eigen::VectorXd G(static_cast<Eigen::Index>(x.size()));
  for (std::int32_t i = 0; i < n; ++i)
    G.segment<3>(3 * i) << cf.fx()[i], cf.fy()[i], cf.torque()[i];
  G[3 * n] = sys.last_evaluation().force_top.x();
  G[3 * n + 1] = sys.last_evaluation().force_top.y();
  return G;
}

TEST(SystemStiffness, AssembledStiffnessIsMinusTheDerivativeOfTheForcesIncludingTheWalls) {
  System sys = packing();
  const state_type& x = packing_state();
  std::vector<PairStiffness> pairs;
  sys.contact_stiffness(x, true, pairs);
  const std::int32_t n = sys.particle_count();
  int top = 0, bottom = 0;
  const Eigen::Index m = static_cast<Eigen::Index>(x.size());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(m, m);
  for (const auto& p : pairs) {
    if (p.j >= n) (p.dof[3] >= 0 ? top : bottom)++;
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 6; ++b)
        if (p.dof[a] >= 0 && p.dof[b] >= 0) K(p.dof[a], p.dof[b]) += p.K(a, b);
  }
  ASSERT_GT(static_cast<int>(pairs.size()), 2 * n) << "the packing has too few contacts";
  ASSERT_GT(top, 0) << "no contact with the top wall";
  ASSERT_GT(bottom, 0) << "no contact with the bottom wall";
  const double eps = 1e-7;
  Eigen::MatrixXd fd(m, m);
  for (Eigen::Index k = 0; k < m; ++k) {
    state_type xp = x, xm = x;
    xp[k] += eps;
    xm[k] -= eps;
    fd.col(k) = -(generalized_forces(sys, xp) - generalized_forces(sys, xm)) / (2.0 * eps);
  }
  const double scale = K.cwiseAbs().maxCoeff();
  for (Eigen::Index r = 0; r < m; ++r)
    for (Eigen::Index c = 0; c < m; ++c)
      ASSERT_NEAR(K(r, c), fd(r, c), 1e-5 * scale) << "entry (" << r << ", " << c << ")";
}

TEST(SystemStiffness, HoldsExactlyThePairsThatOverlapByABruteForceSearch) {
  // Oracle: contact() without a warm start (the solver's global path) on every pair of bodies,
  // nearest periodic image, particles and wall bodies alike. The state is moved off the one the
  // warm starts were made at, so that the separation certificate (which contact_stiffness uses
  // to skip pairs) works with stale normals; it must still skip only pairs that are apart.
  System sys = packing();
  state_type x = packing_state();
  state_type v(x.size());
  sys.evaluate(x, v, 0.0);  // warm starts at x
  const std::int32_t n = sys.particle_count();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 2e-3);
  for (std::int32_t i = 0; i < 3 * n; ++i) x[static_cast<std::size_t>(i)] += noise(rng);
  std::vector<PairStiffness> pairs;
  sys.contact_stiffness(x, true, pairs);
  const auto& shapes = sys.particles().shape;
  const double L = sys.boundary().length();
  auto pose = [&](std::int32_t i) { return Pose({x[3 * i], x[3 * i + 1]}, x[3 * i + 2]); };
  std::map<std::pair<std::int32_t, std::int32_t>, double> overlapping;  // pair -> overlap
  for (std::int32_t i = 0; i < n; ++i) {
    for (std::int32_t j = i + 1; j < n; ++j) {
      Pose pj = pose(j);
      pj.centre.x() -= L * std::round((pj.centre.x() - x[3 * i]) / L);
      const ContactGeometry g = contact(shapes[i], pose(i), shapes[j], pj);
      if (g.signed_distance < 0.0) overlapping[{i, j}] = -g.signed_distance;
    }
    for (std::int32_t w = 0; w < sys.wall_count(); ++w) {
      Pose pw = sys.wall_pose(x, w);
      pw.centre.x() -= L * std::round((pw.centre.x() - x[3 * i]) / L);
      const ContactGeometry g = contact(shapes[i], pose(i), sys.wall_shape(w), pw);
      if (g.signed_distance < 0.0) overlapping[{i, n + w}] = -g.signed_distance;
    }
  }
  ASSERT_GT(overlapping.size(), static_cast<std::size_t>(2 * n)) << "too few contacts";
  ASSERT_EQ(pairs.size(), overlapping.size());
  for (const PairStiffness& p : pairs) {
    const auto it = overlapping.find({p.i, p.j});
    ASSERT_NE(it, overlapping.end()) << "pair " << p.i << ", " << p.j << " does not overlap";
    EXPECT_NEAR(p.overlap, it->second, 1e-12) << "pair " << p.i << ", " << p.j;
  }
  // Non-vacuity: the certificate proves many listed pairs within reach apart at this state.
  int certified = 0;
  for (const NeighbourPair& pair : sys.neighbours().pairs()) {
    if (pair.j >= n) continue;
    Pose pj = pose(pair.j);
    pj.centre.x() -= L * std::round((pj.centre.x() - x[3 * pair.i]) / L);
    certified +=
        separation::certified_apart(shapes[pair.i], pose(pair.i), shapes[pair.j], pj, pair.warm);
  }
  EXPECT_GT(certified, n / 2);
}

// ---- the backward Euler Jacobian
// -----------------------------------------------------------------

/// E(z) = D(z) [(z - z^n)/h - v(z)] on the free entries (force form of the step).
Eigen::VectorXd step_residual(System& sys, const state_type& z, const state_type& zn, double h,
                              const WallCoupling& wc) {
  state_type v(z.size());
  sys.evaluate(z, v, 0.0);
  const double g = sys.last_evaluation().shear_rate;
  const std::int32_t n = sys.particle_count();
  Eigen::VectorXd E = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(z.size()));
  for (std::int32_t i = 0; i < n; ++i) {
    Eigen::Vector3d r;
    for (int a = 0; a < 3; ++a) r[a] = (z[3 * i + a] - zn[3 * i + a]) / h - v[3 * i + a];
    E.segment<3>(3 * i) = sys.drag_terms(i, z, g).D * r;
  }
  if (wc.x_top_free()) E[3 * n] = wc.zeta_x * ((z[3 * n] - zn[3 * n]) / h - v[3 * n]);
  if (wc.height_free())
    E[3 * n + 1] = wc.zeta_H * ((z[3 * n + 1] - zn[3 * n + 1]) / h - v[3 * n + 1]);
  return E;
}

void expect_jacobian_matches(Control control) {
  System sys = packing();
  sys.set_driving({control, 0.05, 5.0, 0.3});
  const state_type& z = packing_state();
  const std::int32_t n = sys.particle_count();
  const WallCoupling wc = sys.wall_coupling(z);
  const double h = 0.05;
  // A start state off the solution (so that the residual, and with it dD/dtheta, is not zero).
  state_type zn = z;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (auto& v : zn) v += noise(rng);
  zn[3 * n + 1] = z[3 * n + 1];
  state_type v(z.size());
  sys.evaluate(z, v, 0.0);
  const double g = sys.last_evaluation().shear_rate;
  BackwardEulerMatrix<> M;
  M.assemble(sys, z, h, g, true, wc);
  const Eigen::Index m = static_cast<Eigen::Index>(z.size());
  Eigen::MatrixXd J = M.dense_symmetric();
  J += M.low_rank_u() * M.low_rank_k().transpose();
  for (std::int32_t i = 0; i < n; ++i) {
    const DragTerms d = sys.drag_terms(i, z, g);
    Eigen::Vector3d dq_h;
    for (int a = 0; a < 3; ++a) dq_h[a] = (z[3 * i + a] - zn[3 * i + a]) / h;
    J.block<3, 3>(3 * i, 3 * i) += drag_block(d, dq_h, h) - d.D / h;
  }
  const auto& free = M.free();
  const double eps = 1e-7;
  const double scale = J.cwiseAbs().maxCoeff();
  for (Eigen::Index k = 0; k < m; ++k) {
    if (!free[k]) continue;
    state_type zp = z, zm = z;
    zp[k] += eps;
    zm[k] -= eps;
    const Eigen::VectorXd col =
        (step_residual(sys, zp, zn, h, wc) - step_residual(sys, zm, zn, h, wc)) / (2.0 * eps);
    for (Eigen::Index r = 0; r < m; ++r) {
      if (!free[r]) continue;
      ASSERT_NEAR(J(r, k), col[r], 1e-6 * scale)
          << "entry (" << r << ", " << k << "), control " << to_string(control);
    }
  }
  if (control == Control::stress) {
    EXPECT_GT(M.low_rank_u().cwiseAbs().maxCoeff(), 0.0) << "stress control couples the wall";
  } else {
    EXPECT_EQ(M.low_rank_u().cwiseAbs().maxCoeff(), 0.0);
  }
}

// ---- the stiffness at the state just evaluated
// --------------------------------------------------------

/// A compressed packing of 24 particles between rough walls of the same shape (soft contacts,
/// many of them, wall ones too), for each shape whose force host records contacts in its own
/// way (disc pairs inline, ellipse pairs in batches, spherocylinder pairs one by one).
template <class Shape>
class StiffnessAtTheEvaluatedState : public ::testing::Test {
 protected:
  using System = OverdampedSystem<Shape, Hookean, StokesDrag, RoughWalls<Shape>>;
  static const std::pair<System, state_type>& packed() {
    static const std::pair<System, state_type> p = [] {
      auto sim = testing::walled_scene<Shape, Shape, Dopri5>(
          24, 3.0, 0.4, 5, {Control::pressure, 0.0, 5.0, 0.0},
          {.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0}, 100.0);
      sim.advance_to(20.0);
      std::pair<System, state_type> out{sim.system(), sim.state()};
      out.first.force_rebuild(out.second);
      return out;
    }();
    return p;
  }
  /// Two copies of the packing evaluated at its state: one recording its contacts, one not.
  static std::pair<System, System> evaluated() {
    const auto& [packing, x] = packed();
    std::pair<System, System> s{packing, packing};
    s.first.set_contact_recording(true);
    state_type v(x.size());
    s.first.evaluate(x, v, 0.0);
    s.second.evaluate(x, v, 0.0);
    return s;
  }
};
using RecordingShapes = ::testing::Types<Disc, Ellipse, Spherocylinder>;
TYPED_TEST_SUITE(StiffnessAtTheEvaluatedState, RecordingShapes);

TYPED_TEST(StiffnessAtTheEvaluatedState,
           ReusesTheEvaluationsContactsAndAgreesWithSolvingThemAgain) {
  // Oracle: the same system without recording, which solves every contact again (from the warm
  // starts the evaluation left). The reused contacts are the evaluation's solutions, the solved
  // ones a second solve of the same contacts: the same pairs in the same order, the stiffness to
  // the contact solver's tolerance.
  const state_type& x = TestFixture::packed().second;
  auto [recording, solving] = TestFixture::evaluated();
  auto nothing = [](auto&&...) {};
  ASSERT_TRUE(recording.contact_forces().visit_recorded_contacts(x, nothing));
  ASSERT_FALSE(solving.contact_forces().visit_recorded_contacts(x, nothing));
  std::vector<PairStiffness> reused, solved;
  recording.contact_stiffness(x, true, reused);
  solving.contact_stiffness(x, true, solved);
  const std::int32_t n = recording.particle_count();
  int walls = 0;
  for (const auto& p : solved) walls += p.j >= n;
  ASSERT_GT(static_cast<int>(solved.size()), n) << "the packing has too few contacts";
  ASSERT_GT(walls, 0) << "no wall contact";
  ASSERT_EQ(reused.size(), solved.size());
  double scale = 0.0;
  for (const auto& p : solved) scale = std::max(scale, p.K.cwiseAbs().maxCoeff());
  for (std::size_t c = 0; c < solved.size(); ++c) {
    ASSERT_EQ(reused[c].i, solved[c].i) << "contact " << c;
    ASSERT_EQ(reused[c].j, solved[c].j) << "contact " << c;
    ASSERT_EQ(reused[c].dof, solved[c].dof) << "contact " << c;
    EXPECT_NEAR(reused[c].overlap, solved[c].overlap, 1e-12) << "contact " << c;
    EXPECT_LT((reused[c].K - solved[c].K).cwiseAbs().maxCoeff(), 1e-9 * scale) << "contact " << c;
  }
}

TYPED_TEST(StiffnessAtTheEvaluatedState, AtAnyOtherStateSolvesTheContactsThere) {
  // The record belongs to the state evaluated: moved by 1e-3, the recording system must give
  // what the one without recording gives (both solve from the same warm starts: the same bits).
  const state_type& x = TestFixture::packed().second;
  auto [recording, solving] = TestFixture::evaluated();
  state_type moved = x;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (std::int32_t i = 0; i < 3 * recording.particle_count(); ++i)
    moved[static_cast<std::size_t>(i)] += noise(rng);
  std::vector<PairStiffness> a, b;
  recording.contact_stiffness(moved, true, a);
  solving.contact_stiffness(moved, true, b);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (std::size_t c = 0; c < a.size(); ++c) {
    ASSERT_EQ(a[c].i, b[c].i) << "contact " << c;
    ASSERT_EQ(a[c].j, b[c].j) << "contact " << c;
    ASSERT_EQ(a[c].overlap, b[c].overlap) << "contact " << c;
    ASSERT_EQ(a[c].K, b[c].K) << "contact " << c;
  }
}

TEST(BackwardEulerJacobian, StressControlMatchesCentralDifferencesWithTheRankOneWallCoupling) {
  expect_jacobian_matches(Control::stress);
}
TEST(BackwardEulerJacobian, RateControlMatchesCentralDifferences) {
  expect_jacobian_matches(Control::rate);
}
TEST(BackwardEulerJacobian, PressureControlMatchesCentralDifferences) {
  expect_jacobian_matches(Control::pressure);
}

TEST(BackwardEulerJacobian, SymmetricPartIsPositiveDefiniteWithoutTheGeometricStiffness) {
  System sys = packing();
  sys.set_driving({Control::stress, 0.0, 0.0, 0.3});
  const state_type& z = packing_state();
  BackwardEulerMatrix<> M;
  const WallCoupling wc = sys.wall_coupling(z);
  M.assemble(sys, z, 1e3, 0.0, false, wc);  // a huge step: A ~ K, which is only PSD
  const Eigen::MatrixXd A = M.dense_symmetric();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}

TEST(BackwardEulerJacobian, ThePatternHoldsTheTouchingPairsOnlyAndIsMadeAgainForANewContact) {
  System sys = packing();
  sys.set_driving({Control::stress, 0.0, 0.0, 0.3});
  state_type z = packing_state();
  const std::int32_t n = sys.particle_count();
  const WallCoupling wc = sys.wall_coupling(z);
  auto body = [&](int dof) { return dof < 3 * n ? dof / 3 : n; };  // n: the top wall
  auto touching = [&](const BackwardEulerMatrix<>& M, int a, int b) {
    for (const PairStiffness& p : M.contacts()) {
      const int i = p.i, j = p.j < n ? p.j : n;
      if ((i == a && j == b) || (i == b && j == a)) return true;
    }
    return false;
  };
  BackwardEulerMatrix<> M;
  M.assemble(sys, z, 0.05, 0.0, true, wc);
  ASSERT_EQ(M.pattern_builds(), 1);
  // Every stored entry coupling two bodies belongs to a touching pair (the others add fill).
  const auto& A = M.matrix();
  int coupling_entries = 0;
  for (int c = 0; c < A.outerSize(); ++c)
    for (BackwardEulerMatrix<>::SparseMatrix::InnerIterator it(A, c); it; ++it) {
      const int bi = body(static_cast<int>(it.row())), bj = body(static_cast<int>(it.col()));
      if (bi == bj) continue;
      ++coupling_entries;
      ASSERT_TRUE(touching(M, bi, bj)) << "entry of bodies " << bi << ", " << bj;
    }
  EXPECT_GT(coupling_entries, 0);
  // The same touching pairs at a nearby state: the pattern is kept.
  for (std::int32_t i = 0; i < n; ++i) z[3 * i] += 1e-9 * std::sin(i);
  M.assemble(sys, z, 0.05, 0.0, true, wc);
  EXPECT_EQ(M.pattern_builds(), 1);
  // A listed pair that did not touch is brought into contact: the pattern is made again.
  const NeighbourPair* fresh = nullptr;
  for (const NeighbourPair& p : sys.neighbours().pairs())
    if (p.j < n && !touching(M, p.i, p.j)) {
      fresh = &p;
      break;
    }
  ASSERT_NE(fresh, nullptr);
  const std::int32_t i = fresh->i, j = fresh->j;
  z[3 * j] = z[3 * i] + 0.5 * (z[3 * j] - z[3 * i]);
  z[3 * j + 1] = z[3 * i + 1] + 0.5 * (z[3 * j + 1] - z[3 * i + 1]);
  M.assemble(sys, z, 0.05, 0.0, true, wc);
  EXPECT_EQ(M.pattern_builds(), 2);
  EXPECT_TRUE(touching(M, i, j));
}

TEST(BackwardEulerJacobian, ANewPatternKeepsTheLastOnesPairsWhileWithinTheSlack) {
  // Pattern P1 = the contacts C0 of z; at `apart` fewer pairs touch (P1 is kept); then a pair
  // that touched at neither is brought into contact (contacts C2): the new pattern is C0 u C2
  // while |C0 u C2| <= (1 + slack) |C2|, else C2 alone.
  using PairSet = std::set<std::pair<std::int64_t, std::int64_t>>;
  System sys = packing();
  sys.set_driving({Control::stress, 0.0, 0.0, 0.3});
  const state_type z = packing_state();
  const std::int32_t n = sys.particle_count();
  const WallCoupling wc = sys.wall_coupling(z);
  auto pattern_pairs = [](const BackwardEulerMatrix<>& M) {
    const std::vector<std::int64_t> m = M.pattern_memory();  // size, |fixed|, |pairs|, ...
    PairSet p;
    for (std::size_t k = 3 + static_cast<std::size_t>(m[1]); k + 1 < m.size(); k += 2)
      p.insert({m[k], m[k + 1]});
    EXPECT_EQ(p.size(), static_cast<std::size_t>(m[2]));
    return p;
  };
  auto contact_pairs = [](const BackwardEulerMatrix<>& M) {
    PairSet p;
    for (const PairStiffness& c : M.contacts()) p.insert({c.i, c.j});
    return p;
  };
  state_type apart = z;
  for (std::int32_t i = 0; i < n; ++i) apart[3 * i] *= 1.002;
  BackwardEulerMatrix<> probe;
  probe.assemble(sys, z, 0.05, 0.0, true, wc);
  const PairSet c0 = contact_pairs(probe);
  probe.assemble(sys, apart, 0.05, 0.0, true, wc);
  const PairSet c1 = contact_pairs(probe);
  ASSERT_LT(c1.size(), c0.size());
  const NeighbourPair* fresh = nullptr;
  for (const NeighbourPair& p : sys.neighbours().pairs())
    if (p.j < n && !c0.count({p.i, p.j}) && !c1.count({p.i, p.j})) {
      fresh = &p;
      break;
    }
  ASSERT_NE(fresh, nullptr);
  state_type closer = apart;
  const std::int32_t i = fresh->i, j = fresh->j;
  closer[3 * j] = closer[3 * i] + 0.5 * (closer[3 * j] - closer[3 * i]);
  closer[3 * j + 1] = closer[3 * i + 1] + 0.5 * (closer[3 * j + 1] - closer[3 * i + 1]);
  probe.assemble(sys, closer, 0.05, 0.0, true, wc);
  const PairSet c2 = contact_pairs(probe);
  ASSERT_TRUE(c2.count({i, j}));
  PairSet both = c0;
  both.insert(c2.begin(), c2.end());
  ASSERT_GT(both.size(), c2.size()) << "some pairs of C0 must have come apart";
  const double ratio = static_cast<double>(both.size()) / static_cast<double>(c2.size()) - 1.0;
  for (const double slack : {0.0, ratio * (1.0 - 1e-6), ratio * (1.0 + 1e-9), 10.0}) {
    BackwardEulerMatrix<> M(slack);
    M.assemble(sys, z, 0.05, 0.0, true, wc);
    EXPECT_EQ(pattern_pairs(M), c0);
    M.assemble(sys, apart, 0.05, 0.0, true, wc);
    EXPECT_EQ(M.pattern_builds(), 1);
    M.assemble(sys, closer, 0.05, 0.0, true, wc);
    EXPECT_EQ(M.pattern_builds(), 2);
    EXPECT_EQ(pattern_pairs(M), slack >= ratio ? both : c2) << "slack " << slack;
  }
  EXPECT_THROW(BackwardEulerMatrix<>(-0.1), std::invalid_argument);
  EXPECT_THROW(BackwardEulerMatrix<>(std::nan("")), std::invalid_argument);
}

TEST(BackwardEulerJacobian, AMatrixGivenThePatternMemorySolvesBitForBitAsTheOriginal) {
  // The ordering is a function of the pattern, so a fresh matrix handed the pattern of one that
  // kept pairs no longer touching factorises and solves exactly as that one does.
  System sys = packing();
  sys.set_driving({Control::stress, 0.0, 0.0, 0.3});
  state_type z = packing_state();
  const std::int32_t n = sys.particle_count();
  const WallCoupling wc = sys.wall_coupling(z);
  BackwardEulerMatrix<> M;
  state_type apart = z;  // every particle a little farther from the centre: fewer contacts
  for (std::int32_t i = 0; i < n; ++i) apart[3 * i] *= 1.002;
  M.assemble(sys, z, 0.05, 0.0, true, wc);
  const std::size_t touching_before = M.contacts().size();
  M.assemble(sys, apart, 0.05, 0.0, true, wc);
  ASSERT_LT(M.contacts().size(), touching_before);
  ASSERT_EQ(M.pattern_builds(), 1) << "the first pattern covers the fewer contacts";
  BackwardEulerMatrix<> fresh, plain;
  fresh.restore_pattern(M.pattern_memory());
  fresh.assemble(sys, apart, 0.05, 0.0, true, wc);
  plain.assemble(sys, apart, 0.05, 0.0, true, wc);  // its own, smaller pattern
  EXPECT_EQ(fresh.nonzeros(), M.nonzeros());
  EXPECT_LT(plain.nonzeros(), M.nonzeros());
  ASSERT_TRUE(M.factorize() && fresh.factorize() && plain.factorize());
  Eigen::VectorXd b(static_cast<Eigen::Index>(z.size())), x1, x2, x3;
  for (Eigen::Index k = 0; k < b.size(); ++k) b[k] = std::cos(0.7 * static_cast<double>(k));
  ASSERT_TRUE(M.solve(b, x1) && fresh.solve(b, x2) && plain.solve(b, x3));
  for (Eigen::Index k = 0; k < b.size(); ++k) ASSERT_EQ(x1[k], x2[k]) << "entry " << k;
  EXPECT_LT((x1 - x3).cwiseAbs().maxCoeff(), 1e-9 * x1.cwiseAbs().maxCoeff());
  // Control: the smaller pattern orders the elimination differently, so its round-off differs
  // (which is why a resumed stepper must get the pattern back, not make its own).
  EXPECT_NE(x1, x3);
  // A malformed memory is refused.
  std::vector<std::int64_t> bad = M.pattern_memory();
  bad.pop_back();
  EXPECT_THROW(fresh.restore_pattern(bad), std::runtime_error);
}

/// The Newton matrices of the packing's contacts at three states (three patterns) and two step
/// sizes (h = 1e6: a tiny drag term, which the geometric stiffness makes indefinite at some
/// states): f(M, state, h) for each.
template <class F>
void for_each_packing_newton_matrix(F&& f) {
  System sys = packing();
  sys.set_driving({Control::stress, 0.0, 0.0, 0.3});
  const state_type z0 = packing_state();
  const WallCoupling wc = sys.wall_coupling(z0);
  for (int s = 0; s < 3; ++s) {
    state_type z = z0;
    for (std::size_t k = 0; k < z.size(); ++k) z[k] *= 1.0 + 1e-3 * s;  // other contacts
    for (const double h : {0.05, 1e6}) {
      BackwardEulerMatrix<> M;
      M.assemble(sys, z, h, 0.0, true, wc);
      f(static_cast<const BackwardEulerMatrix<>&>(M), s, h);
    }
  }
}

/// Right-hand side r of a test solve: entries of both signs and three scales.
Eigen::VectorXd test_rhs(Eigen::Index n, int r) {
  Eigen::VectorXd b(n);
  for (Eigen::Index k = 0; k < n; ++k)
    b[k] = std::cos(0.7 * static_cast<double>(k) + r) * (1.0 + static_cast<double>(k % 3));
  return b;
}

TEST(SimplicialLdltSolver, FactorsAndSolvesBitForBitAsEigensOwnOrderedLdlt) {
  // Oracle: Eigen::SimplicialLDLT<Lower> with its own AMD ordering on the same matrices (the
  // solver orders, permutes and solves itself, with the same operations), several right-hand
  // sides, and indefinite matrices among them.
  int indefinite = 0;
  for_each_packing_newton_matrix([&](const BackwardEulerMatrix<>& M, int s, double h) {
    const NewtonSparseMatrix& A = M.matrix();
    SimplicialLdltSolver mine;
    mine.analyze(A);
    Eigen::SimplicialLDLT<NewtonSparseMatrix, Eigen::Lower> eigen;
    eigen.analyzePattern(A);
    const bool ok = mine.factorize(A);
    eigen.factorize(A);
    ASSERT_EQ(eigen.info(), Eigen::Success);
    ASSERT_EQ(ok, eigen.vectorD().minCoeff() > 0.0) << "state " << s << ", h " << h;
    indefinite += !ok;
    for (int r = 0; r < 3; ++r) {
      const Eigen::VectorXd b = test_rhs(A.rows(), r);
      Eigen::VectorXd x;
      ASSERT_TRUE(mine.solve(b, x));
      const Eigen::VectorXd y = eigen.solve(b);
      for (Eigen::Index k = 0; k < b.size(); ++k)
        ASSERT_EQ(x[k], y[k]) << "state " << s << ", h " << h << ", entry " << k;
    }
  });
  EXPECT_GT(indefinite, 0) << "no indefinite matrix was tried";
}

/// The lower triangle of a dense symmetric matrix, stored sparsely.
NewtonSparseMatrix lower_of(const Eigen::MatrixXd& M) {
  const Eigen::MatrixXd L = M.triangularView<Eigen::Lower>();
  NewtonSparseMatrix A = L.sparseView();
  A.makeCompressed();
  return A;
}

/// max |A x - b| / (max |A| max |x|): the backward error a stable factorisation keeps near the
/// unit round-off.
double relative_residual(const Eigen::MatrixXd& M, const Eigen::VectorXd& x,
                         const Eigen::VectorXd& b) {
  return (M * x - b).cwiseAbs().maxCoeff() / (M.cwiseAbs().maxCoeff() * x.cwiseAbs().maxCoeff());
}

TEST(BlockLdltSolver, SolvesTheNewtonMatricesToRoundOffAndRefusesExactlyTheIndefiniteOnes) {
  // Oracles: the dense matrix's smallest eigenvalue says whether A is positive definite, and
  // the dense residual A x - b whether x solves it. The packing's Newton matrices (the walls'
  // two entries make a padded last block), indefinite ones among them.
  int indefinite = 0, definite = 0;
  for_each_packing_newton_matrix([&](const BackwardEulerMatrix<>& M, int s, double h) {
    const NewtonSparseMatrix& A = M.matrix();
    ASSERT_EQ(A.rows() % 3, 2) << "the wall entries make a last block of 2";
    const Eigen::MatrixXd dense = M.dense_symmetric();
    const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense).eigenvalues()[0];
    BlockLdltSolver solver;
    solver.analyze(A);
    const bool ok = solver.factorize(A);
    ASSERT_EQ(ok, lowest > 0.0) << "state " << s << ", h " << h << ", lowest " << lowest;
    indefinite += !ok;
    if (!ok) return;
    ++definite;
    for (int r = 0; r < 3; ++r) {
      const Eigen::VectorXd b = test_rhs(A.rows(), r);
      Eigen::VectorXd x;
      ASSERT_TRUE(solver.solve(b, x));
      EXPECT_LT(relative_residual(dense, x, b), 1e-14) << "state " << s << ", h " << h;
    }
  });
  EXPECT_GT(indefinite, 0) << "no indefinite matrix was tried";
  EXPECT_GT(definite, 0) << "no positive definite matrix was tried";
}

TEST(BlockLdltSolver, TheAvx2KernelFactorsAndSolvesBitForBitAsThePortableOne) {
  // The AVX2 update makes each entry with the portable (Eigen) kernel's operations in its
  // order: the same verdicts and the same solutions to the bit, on the packing's matrices.
  if (!BlockLdltSolver::avx2_kernel_available()) GTEST_SKIP() << "no AVX2 on this CPU";
  int compared = 0;
  for_each_packing_newton_matrix([&](const BackwardEulerMatrix<>& M, int s, double h) {
    const NewtonSparseMatrix& A = M.matrix();
    BlockLdltSolver avx2, portable;
    portable.set_kernel(BlockLdltSolver::Kernel::portable);
    avx2.analyze(A);
    portable.analyze(A);
    const bool ok = avx2.factorize(A);
    ASSERT_EQ(ok, portable.factorize(A)) << "state " << s << ", h " << h;
    if (!ok) return;
    for (int r = 0; r < 3; ++r) {
      const Eigen::VectorXd b = test_rhs(A.rows(), r);
      Eigen::VectorXd x_avx2, x_portable;
      ASSERT_TRUE(avx2.solve(b, x_avx2));
      ASSERT_TRUE(portable.solve(b, x_portable));
      ASSERT_EQ(x_avx2.size(), x_portable.size());
      EXPECT_EQ(std::memcmp(x_avx2.data(), x_portable.data(),
                            static_cast<std::size_t>(x_avx2.size()) * sizeof(double)),
                0)
          << "state " << s << ", h " << h;
      ++compared;
    }
  });
  EXPECT_GT(compared, 0);
}

TEST(BlockLdltSolver, SolvesBlockSparseMatricesOfEverySizeAndKeepsTheirFactorsSparse) {
  // Random sparse symmetric positive definite matrices (diagonally dominant) of sizes 3m, 3m + 1
  // and 3m + 2: a full last block and the two padded ones. Oracle: the dense residual. And a
  // path of blocks (each coupled to the next only), which minimum degree eliminates from its
  // ends without fill: L holds exactly the path's blocks below the diagonal.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const int n : {3, 4, 5, 30, 31, 32, 301}) {
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < 3 * n; ++k) {
      const int i = static_cast<int>(rng() % n), j = static_cast<int>(rng() % n);
      const double v = u(rng);
      M(i, j) += v;
      if (i != j) M(j, i) += v;
    }
    M.diagonal().array() += M.cwiseAbs().rowwise().sum().array() + 1.0;
    BlockLdltSolver solver;
    const NewtonSparseMatrix A = lower_of(M);
    solver.analyze(A);
    ASSERT_TRUE(solver.factorize(A)) << "n " << n;
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
    Eigen::VectorXd x;
    ASSERT_TRUE(solver.solve(b, x));
    EXPECT_LT(relative_residual(M, x, b), 1e-14) << "n " << n;
    // The same matrix with one diagonal entry negated (then e_k^T M e_k < 0): refused.
    Eigen::MatrixXd bad = M;
    bad(n / 2, n / 2) = -bad(n / 2, n / 2);
    BlockLdltSolver refused;
    refused.analyze(lower_of(bad));
    EXPECT_FALSE(refused.factorize(lower_of(bad))) << "n " << n;
  }
  // A path of 40 blocks: 39 blocks below the diagonal, none filled in.
  Eigen::MatrixXd path = 10.0 * Eigen::MatrixXd::Identity(120, 120);
  for (int k = 0; k + 3 < 120; ++k) path(k + 3, k) = path(k, k + 3) = 1.0;
  BlockLdltSolver solver;
  solver.analyze(lower_of(path));
  EXPECT_EQ(solver.factor_blocks(), 39);
  // A matrix that holds its upper triangle is refused with a message.
  NewtonSparseMatrix upper = lower_of(path).transpose();
  EXPECT_THROW(solver.analyze(upper), std::invalid_argument);
}

}  // namespace
}  // namespace shearjam
