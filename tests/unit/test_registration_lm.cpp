// SPDX-License-Identifier: BSD-3-Clause
// The hand-eye solve's one Levenberg-Marquardt (spherecal/registration/detail/hand_eye_lm.h),
// in every configuration of its problem (both setups; sphere centre estimated or given;
// extras none, R_eff, scale): the analytic Jacobian of the whitened residual against central
// finite differences along applyStep's increment, and the normal equations against that
// Jacobian and the cost.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "spherecal/registration/detail/hand_eye_lm.h"
#include "support/hand_eye_synth.h"

namespace {

namespace detail = spherecal::detail;
using detail::Extra;
using SetupKind = spherecal::Setup;
using Config = std::tuple<SetupKind, bool, Extra>;  // setup, p estimated, extras

struct Case {
  detail::Problem pb;
  detail::Rigid x;
  double scale = 1;  ///< |W| |u|: size of the whitened terms, for the rounding bound
  double w_max = 1;  ///< max |W_i|, 1/mm
  double d3 = 0;     ///< max |d'''(R_eff)| = 3 R r^2 / d^5 over the sections, 1/mm^2
};

/// A noisy synthetic problem, evaluated away from the truth (rotation off by ~1 deg, t and p
/// by ~1 mm, R_eff by 0.3 mm, scale by ~1e-3) so that residuals are large and every Jacobian
/// block matters.
spherecal::test::SynthConfig synthConfig(SetupKind setup) {
  spherecal::test::SynthConfig cfg;
  cfg.setup = setup;
  cfg.n = 12;
  cfg.random_sides = true;
  return cfg;
}

Case makeCase(const Config& config, unsigned seed) {
  const auto [setup, estimate_p, extra] = config;
  const spherecal::test::SynthConfig cfg = synthConfig(setup);
  const spherecal::test::SynthData s = spherecal::test::makeHandEye(cfg, seed);
  Case c;
  c.pb = detail::buildProblem(s.obs, s.true_sides, setup, 0.05, estimate_p, extra);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  c.x.R = s.T_true.linear() *
          Eigen::AngleAxisd(0.02, Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized()).toRotationMatrix();
  c.x.t = s.T_true.translation() + Eigen::Vector3d(n(rng), n(rng), n(rng));
  c.x.p = s.p_true + Eigen::Vector3d(n(rng), n(rng), n(rng));
  c.x.radius = cfg.sphere_radius + 0.3;
  c.x.sx = 1 + 1e-3 * n(rng);
  c.x.sz = 1 + 1e-3 * n(rng);
  double w = 0, u = 0;
  for (int i = 0; i < c.pb.n; ++i) {
    w = std::max(w, c.pb.W[static_cast<std::size_t>(i)].norm());
    u = std::max(u, c.pb.b[static_cast<std::size_t>(i)].norm() + c.x.p.norm() + c.x.t.norm());
  }
  c.scale = w * u;
  c.w_max = w;
  for (const spherecal::HandEyeObservation& o : s.obs) {
    const double d = std::sqrt(c.x.radius * c.x.radius - o.r * o.r);
    c.d3 = std::max(c.d3, 3 * c.x.radius * o.r * o.r / std::pow(d, 5));
  }
  return c;
}

/// The width of the step and of the Jacobian: 9 without extras (p pinned when given),
/// unknowns() with them.
int width(const detail::Problem& pb) { return pb.extra == Extra::None ? 9 : pb.unknowns(); }

Eigen::VectorXd unit(const detail::Problem& pb, int j, double h) {
  Eigen::VectorXd d = Eigen::VectorXd::Zero(width(pb));
  d(j) = h;
  return d;
}

/// The analytic Jacobian in either form, as a dynamic matrix.
Eigen::MatrixXd jacobian(const Case& c, int i, Eigen::Vector3d& r) {
  if (c.pb.extra == Extra::None) {
    detail::Jac9 J;
    r = detail::whitenedJacobian(c.pb, i, c.x, &J);
    return J;
  }
  Eigen::MatrixXd J;
  r = detail::whitenedJacobian(c.pb, i, c.x, &J);
  return J;
}

// Central differences: truncation h^2 |r'''| / 6 and rounding eps |r| / h. Steps: 1e-6 rad
// (|r'''| ~ |W| |u| ~ 1e5 whitened units: 2e-8) and 1e-4 mm (r is linear in t and p:
// truncation 0, rounding ~1e-16 x 1e5 / 1e-4 = 1e-7); the bound is 10x the larger term. The
// extras: R_eff enters through d_i = sqrt(R^2 - r_i^2), third derivative 3 R r^2 / d^5
// (Case::d3, times |W|); the scales are linear (truncation 0).
constexpr double kStepRotation = 1e-6, kStepLinear = 1e-4;
double stepOf(int j) { return j < 3 ? kStepRotation : kStepLinear; }
double tolerance(const Case& c, int j) {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const double h = stepOf(j);
  const bool radius = c.pb.extra == Extra::Radius && j == c.pb.extraColumn();
  const double truncation = j < 3 ? h * h * c.scale / 6 : radius ? h * h * c.w_max * c.d3 / 6 : 0.0;
  return 10 * std::max(truncation, eps * c.scale / h);
}

std::string name(const Config& config) {
  const auto [setup, estimate_p, extra] = config;
  std::string s = setup == SetupKind::EyeToHand ? "EyeToHand" : "EyeInHand";
  s += estimate_p ? "CentreEstimated" : "CentreGiven";
  s += extra == Extra::None ? "Rigid" : extra == Extra::Radius ? "Radius" : "Scale";
  return s;
}

class HandEyeLm : public ::testing::TestWithParam<Config> {};

TEST_P(HandEyeLm, JacobianMatchesFiniteDifferences) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Case c = makeCase(GetParam(), seed);
    ASSERT_EQ(width(c.pb), c.pb.extra == Extra::None ? 9 : c.pb.unknowns());
    for (int i = 0; i < c.pb.n; ++i) {
      Eigen::Vector3d r;
      const Eigen::MatrixXd J = jacobian(c, i, r);
      ASSERT_EQ(J.cols(), width(c.pb));
      // the same residual (whitened() multiplies by R^T unmaterialised: other rounding)
      EXPECT_LE((r - detail::whitened(c.pb, i, c.x)).norm(), 64 * std::numeric_limits<double>::epsilon() * c.scale);
      for (int j = 0; j < width(c.pb); ++j) {
        SCOPED_TRACE("sample " + std::to_string(i) + ", unknown " + std::to_string(j));
        if (!c.pb.pColumns() && j >= 6 && j < 9 && c.pb.extra == Extra::None) continue;
        const double h = stepOf(j);
        const Eigen::Vector3d fd = (detail::whitened(c.pb, i, detail::applyStep(c.pb, c.x, unit(c.pb, j, h))) -
                                    detail::whitened(c.pb, i, detail::applyStep(c.pb, c.x, unit(c.pb, j, -h)))) /
                                   (2 * h);
        EXPECT_LE((J.col(j) - fd).norm(), tolerance(c, j))
            << "analytic " << J.col(j).transpose() << ", finite difference " << fd.transpose();
      }
    }
  }
}

TEST_P(HandEyeLm, NormalEquationsAreTheJacobiansAndTheCostGradient) {
  const Case c = makeCase(GetParam(), 7);
  const int k = width(c.pb);
  std::vector<char> mask(static_cast<std::size_t>(c.pb.n), 1);
  mask[2] = 0;  // a masked sample takes no part
  for (const detail::Loss loss : {detail::Loss::Squared, detail::Loss::Cauchy}) {
    SCOPED_TRACE(loss == detail::Loss::Squared ? "squared" : "cauchy");
    const double k2 = 4.0;  // Cauchy constant^2, whitened units: residuals here are >> 2
    Eigen::MatrixXd H;
    Eigen::VectorXd g;
    double cost = 0;
    if (c.pb.extra == Extra::None) {
      detail::Mat9 H9;
      detail::Vec9 g9;
      cost = detail::normalEquations(c.pb, mask, c.x, loss, k2, &H9, &g9);
      H = H9;
      g = g9;
    } else {
      cost = detail::normalEquations(c.pb, mask, c.x, loss, k2, &H, &g);
    }
    ASSERT_EQ(H.rows(), k);
    Eigen::MatrixXd H_ref = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd g_ref = Eigen::VectorXd::Zero(k);
    double cost_ref = 0;
    for (int i = 0; i < c.pb.n; ++i) {
      if (!mask[static_cast<std::size_t>(i)]) continue;
      Eigen::Vector3d r;
      const Eigen::MatrixXd J = jacobian(c, i, r);
      const double s2 = r.squaredNorm();
      const bool sq = loss == detail::Loss::Squared;
      const double w = sq ? 1.0 : 1.0 / (1.0 + s2 / k2);  // rho'(s2): IRLS weight
      cost_ref += sq ? s2 : k2 * std::log1p(s2 / k2);
      H_ref += w * J.transpose() * J;
      g_ref += w * J.transpose() * r;
    }
    // Same sums in the same order: rounding of a few ulps of the largest term at most.
    constexpr double eps = std::numeric_limits<double>::epsilon();
    EXPECT_LE(std::abs(cost - cost_ref), 64 * eps * cost_ref);
    EXPECT_LE((H - H_ref).norm(), 64 * eps * H_ref.norm());
    EXPECT_LE((g - g_ref).norm(), 64 * eps * g_ref.norm());
    // The cost's gradient along the increment is 2 g (d rho(|r|^2) = 2 rho' J^T r). Central
    // differences of the cost: rounding of r is eps x scale, so of the cost 2 sum |r_i| eps
    // scale <= 2 sqrt(n cost) eps scale, over h; the truncation (~h^2) is estimated from the
    // same difference at h / 2 (Richardson: fd(h) - fd(h/2) = 3/4 of fd(h)'s truncation).
    auto centralDifference = [&](int j, double h) {
      const double cp = detail::normalEquations(c.pb, mask, detail::applyStep(c.pb, c.x, unit(c.pb, j, h)), loss,
                                                k2, static_cast<Eigen::MatrixXd*>(nullptr), nullptr);
      const double cm = detail::normalEquations(c.pb, mask, detail::applyStep(c.pb, c.x, unit(c.pb, j, -h)), loss,
                                                k2, static_cast<Eigen::MatrixXd*>(nullptr), nullptr);
      return (cp - cm) / (2 * h);
    };
    for (int j = 0; j < k; ++j) {
      SCOPED_TRACE("unknown " + std::to_string(j));
      if (c.pb.extra == Extra::None && !c.pb.estimate_p && j >= 6) continue;  // p pinned: not an unknown
      const double h = stepOf(j);
      const double fd = centralDifference(j, h);
      const double rounding = 2 * std::sqrt(c.pb.n * cost_ref) * eps * c.scale / h;
      const double truncation = 4.0 / 3.0 * std::abs(fd - centralDifference(j, h / 2));
      const double tol = 10 * (2 * rounding + truncation);
      EXPECT_NEAR(2 * g(j), fd, tol);
    }
  }
}

TEST_P(HandEyeLm, RefineLowersTheCostFromAPerturbedStart) {
  Case c = makeCase(GetParam(), 11);
  // A given centre is the true one (the step cannot move it); the rest starts off the truth.
  if (!c.pb.estimate_p) c.x.p = spherecal::test::makeHandEye(synthConfig(std::get<0>(GetParam())), 11).p_true;
  const std::vector<char> mask(static_cast<std::size_t>(c.pb.n), 1);
  Eigen::MatrixXd* none = nullptr;
  const double before = detail::normalEquations(c.pb, mask, c.x, detail::Loss::Squared, 0, none, nullptr);
  int iterations = 0;
  const detail::Rigid y = detail::refine(c.pb, mask, c.x, detail::Loss::Squared, 0, 100, &iterations);
  const double after = detail::normalEquations(c.pb, mask, y, detail::Loss::Squared, 0, none, nullptr);
  EXPECT_GT(iterations, 0);
  // 12 samples x 3 whitened components, unknowns() fitted: the expectation of the cost at the
  // optimum is 3 n - k; the start is ~1 mm off, i.e. far above it.
  EXPECT_LT(after, before);
  EXPECT_LT(after, 5.0 * (3 * c.pb.n));
  if (!c.pb.estimate_p) {
    EXPECT_EQ(y.p, c.x.p);  // a given centre stays where it is
  }
}

INSTANTIATE_TEST_SUITE_P(EveryConfiguration, HandEyeLm,
                         ::testing::Combine(::testing::Values(SetupKind::EyeToHand, SetupKind::EyeInHand),
                                            ::testing::Bool(),
                                            ::testing::Values(Extra::None, Extra::Radius, Extra::Scale)),
                         [](const ::testing::TestParamInfo<Config>& info) { return name(info.param); });

}  // namespace
