// SPDX-License-Identifier: BSD-3-Clause
// Hand-eye solver on synthetic data with known truth (tests/support/hand_eye_synth.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "spherecal/error.h"
#include "spherecal/registration/hand_eye.h"
#include "support/hand_eye_synth.h"

namespace {

using spherecal::HandEyeMethod;
using spherecal::HandEyeOptions;
using spherecal::HandEyeSolution;
using SetupKind = spherecal::Setup;
using spherecal::test::makeHandEye;
using spherecal::test::SynthConfig;
using spherecal::test::SynthData;

// Exact data: the brief's target, 1e-9 relative to the transform's norm (~2e3 mm here).
constexpr double kExactRel = 1e-9;

std::string name(SetupKind s) { return spherecal::toString(s); }

HandEyeOptions optionsFor(SetupKind setup, HandEyeMethod method, const SynthData* known_center) {
  HandEyeOptions o;
  o.setup = setup;
  o.method = method;
  if (known_center) o.sphere_center = known_center->p_true;
  return o;
}

double relErr(const spherecal::ScannerTransform& m, const Eigen::Isometry3d& t) {
  return (m.matrix() - t.matrix()).norm() / t.matrix().norm();
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// --- exact data -------------------------------------------------------------------------

TEST(HandEye, NoiseFreeRecoversTransformBothSetupsAllMethods) {
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    for (const HandEyeMethod method :
         {HandEyeMethod::Best, HandEyeMethod::Paper, HandEyeMethod::PaperBaseline}) {
      for (const bool given : {true, false}) {
        for (unsigned seed = 1; seed <= 3; ++seed) {
          SCOPED_TRACE(name(setup) + " " + spherecal::toString(method) +
                       (given ? " centre given" : " centre estimated") + " seed " +
                       std::to_string(seed));
          SynthConfig cfg;
          cfg.setup = setup;
          cfg.noise = false;
          cfg.random_sides = true;
          const SynthData d = makeHandEye(cfg, seed);
          const HandEyeSolution s =
              spherecal::solveHandEye(d.obs, optionsFor(setup, method, given ? &d : nullptr));
          EXPECT_LT(relErr(s.transform, d.T_true), kExactRel);
          EXPECT_LT((s.sphere_center - d.p_true).norm() / d.p_true.norm(), kExactRel);
          EXPECT_EQ(s.sphere_center_estimated, !given);
          ASSERT_EQ(s.residuals.size(), d.obs.size());
          for (std::size_t i = 0; i < d.obs.size(); ++i) {
            EXPECT_GT(s.weights[i], 0.0) << i;
            EXPECT_TRUE(s.reasons[i].empty()) << i;
            EXPECT_LT(s.residuals[i], kExactRel * d.T_true.matrix().norm()) << i;
          }
          EXPECT_GT(s.condition_number, 1.0);
          EXPECT_TRUE(std::isfinite(s.condition_number));
          ASSERT_TRUE(s.loo_mean.has_value());
          EXPECT_LT(*s.loo_max, kExactRel * d.T_true.matrix().norm());
        }
      }
    }
  }
}

TEST(HandEye, ResidualsMatchHandEyeResidual) {
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    for (const HandEyeMethod method : {HandEyeMethod::Best, HandEyeMethod::PaperBaseline}) {
      SCOPED_TRACE(name(setup) + " " + spherecal::toString(method));
      SynthConfig cfg;
      cfg.setup = setup;
      cfg.robot_sigma = 0.05;
      cfg.random_sides = true;
      const SynthData d = makeHandEye(cfg, 17);
      const HandEyeSolution s = spherecal::solveHandEye(d.obs, optionsFor(setup, method, nullptr));
      for (std::size_t i = 0; i < d.obs.size(); ++i) {
        const double e = spherecal::handEyeResidual(setup, s.transform, s.sphere_center, d.obs[i]);
        EXPECT_NEAR(e, s.residuals[i], 1e-12 * (1 + e)) << i;
        // With kSideAuto the residual is that of the better side: never larger.
        spherecal::HandEyeObservation a = d.obs[i];
        a.side = spherecal::kSideAuto;
        EXPECT_LE(spherecal::handEyeResidual(setup, s.transform, s.sphere_center, a), e);
      }
    }
  }
}

TEST(HandEye, AutoSideRecoversSidesAndTransform) {
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    for (const bool noisy : {false, true}) {
      for (unsigned seed = 1; seed <= 4; ++seed) {
        SCOPED_TRACE(name(setup) + (noisy ? " noisy" : " exact") + " seed " + std::to_string(seed));
        SynthConfig cfg;
        cfg.setup = setup;
        cfg.noise = noisy;
        cfg.robot_sigma = noisy ? 0.05 : 0.0;
        cfg.random_sides = true;
        SynthData d = makeHandEye(cfg, seed);
        for (auto& o : d.obs) o.side = spherecal::kSideAuto;
        const HandEyeSolution s =
            spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::Best, nullptr));
        ASSERT_EQ(s.sides.size(), d.obs.size());
        for (std::size_t i = 0; i < d.obs.size(); ++i) {
          // A wrong side moves the centre by 2d; where 2d is within the noise the choice is
          // immaterial and not checked (5 sigma of the measured d plus robot noise).
          const double sd = std::sqrt(d.obs[i].covariance(1, 1) + 0.05 * 0.05);
          if (2 * d.obs[i].d > 5 * sd) {
            EXPECT_EQ(s.sides[i], d.true_sides[i]) << i;
          }
        }
        if (!noisy) {
          EXPECT_LT(relErr(s.transform, d.T_true), kExactRel);
        }
      }
    }
  }
}

// --- noise: consistency of the reported covariance ---------------------------------------

TEST(HandEye, ErrorsAreWithinReportedCovarianceOverSeeds) {
  // Normalised estimation error squared (NEES) e^T Sigma^-1 e of the transform (and sphere
  // centre) is chi-square with k dof when Sigma is right: mean k, variance 2k. Over S seeds
  // the mean lies within k +- 5 sqrt(2k / S) (5 sigma), widened by the factor dof/(dof-2)
  // that the estimated residual variance s^2 (dof = 3n - k ~ 80) adds to the mean.
  const int seeds = 150;
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    for (const bool given : {true, false}) {
      SCOPED_TRACE(name(setup) + (given ? " centre given" : " centre estimated"));
      const int k = given ? 6 : 9;
      double nees = 0, nees_t = 0, nees_r = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        SynthConfig cfg;
        cfg.setup = setup;
        cfg.robot_sigma = 0.05;
        cfg.random_sides = true;
        const SynthData d = makeHandEye(cfg, 1000 + seed);
        HandEyeOptions o = optionsFor(setup, HandEyeMethod::Best, given ? &d : nullptr);
        o.leave_one_out = false;
        const HandEyeSolution s = spherecal::solveHandEye(d.obs, o);
        ASSERT_TRUE(s.covariance_valid);
        Eigen::Matrix<double, 9, 1> e;
        const Eigen::Isometry3d T = s.transform.isometry();  // best: rigid
        const Eigen::Matrix3d dR = d.T_true.linear() * T.linear().transpose();
        const Eigen::AngleAxisd aa(dR);
        e.head<3>() = aa.angle() * aa.axis();
        e.segment<3>(3) = d.T_true.translation() - T.translation();
        e.tail<3>() = d.p_true - s.sphere_center;
        const Eigen::MatrixXd C = s.covariance.topLeftCorner(k, k);
        const Eigen::VectorXd ek = e.head(k);
        nees += ek.dot(C.ldlt().solve(ek));
        const Eigen::Vector3d et = e.segment<3>(3);
        nees_t += et.dot(s.covariance.block<3, 3>(3, 3).ldlt().solve(et));
        const Eigen::Vector3d er = e.head<3>();
        nees_r += er.dot(s.covariance.block<3, 3>(0, 0).ldlt().solve(er));
      }
      const double inflate = 80.0 / 78.0;
      auto check = [&](double sum, int dof, const char* what) {
        const double mean = sum / seeds;
        const double bound = 5 * std::sqrt(2.0 * dof / seeds);
        std::printf("[ info     ] NEES %s: %.3f (expected %d, bound +-%.3f)\n", what, mean, dof,
                    bound);
        EXPECT_NEAR(mean, dof * inflate, bound) << what;
      };
      check(nees, k, "full");
      check(nees_t, 3, "translation");
      check(nees_r, 3, "rotation");
    }
  }
}

// --- outliers: best vs paper vs paper-baseline -------------------------------------------

TEST(HandEye, WithOutliersBestBeatsPaperBeatsBaseline) {
  // 3 outlier centres (3 mm) and 2 gross robot poses (10 mm, 2 deg) among 30 samples; error =
  // mean formats.md residual on 200 fresh exact poses (the calibration error a user sees).
  const int seeds = 10;
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    for (const bool given : {true, false}) {
      SCOPED_TRACE(name(setup) + (given ? " centre given" : " centre estimated"));
      SynthConfig cfg;
      cfg.setup = setup;
      cfg.robot_sigma = 0.05;
      cfg.random_sides = true;
      cfg.outlier_samples = 3;
      cfg.gross_poses = 2;
      double err[3] = {0, 0, 0};
      int best_beats_paper = 0;
      const HandEyeMethod methods[3] = {HandEyeMethod::Best, HandEyeMethod::Paper,
                                        HandEyeMethod::PaperBaseline};
      for (int seed = 1; seed <= seeds; ++seed) {
        const SynthData d = makeHandEye(cfg, 200 + seed);
        double e[3];
        for (int m = 0; m < 3; ++m) {
          const HandEyeSolution s =
              spherecal::solveHandEye(d.obs, optionsFor(setup, methods[m], given ? &d : nullptr));
          e[m] =
              spherecal::test::predictionError(cfg, s.transform, s.sphere_center, 200, 9000 + seed);
          err[m] += e[m] / seeds;
          if (methods[m] == HandEyeMethod::Best) {
            for (int i : d.corrupted) {
              EXPECT_EQ(s.weights[static_cast<std::size_t>(i)], 0.0)
                  << "seed " << seed << " " << i;
              EXPECT_TRUE(contains(s.reasons[static_cast<std::size_t>(i)], "mm > threshold"));
            }
          }
        }
        if (e[0] < e[1]) ++best_beats_paper;
      }
      std::printf(
          "[ info     ] %s, centre %s: mean prediction error best %.4f paper %.4f baseline "
          "%.4f mm\n",
          name(setup).c_str(), given ? "given" : "estimated", err[0], err[1], err[2]);
      EXPECT_LT(err[0], err[1]);
      EXPECT_LT(err[1], err[2]);
      EXPECT_GE(best_beats_paper, seeds - 1);
    }
  }
}

TEST(HandEye, CovarianceWeightingUsesThePoorlyKnownY) {
  // Sections near the equator (r -> R) leave y = +-sqrt(R^2 - r^2) poorly known. Weighting by
  // the centre covariance must beat the same solver told every centre is isotropic (same
  // total variance), measured by the prediction error on fresh exact poses.
  const int seeds = 20;
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    SCOPED_TRACE(name(setup));
    SynthConfig cfg;
    cfg.setup = setup;
    cfg.sigma_r = 0.05;
    cfg.max_r_ratio = 0.995;  // sigma_d up to ~10 sigma_r
    cfg.robot_sigma = 0.02;
    cfg.random_sides = true;
    double weighted = 0, isotropic = 0;
    int wins = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      const SynthData d = makeHandEye(cfg, 500 + seed);
      HandEyeOptions o = optionsFor(setup, HandEyeMethod::Best, &d);
      o.robot_sigma = cfg.robot_sigma;
      o.leave_one_out = false;
      auto iso = d.obs;
      for (auto& ob : iso) ob.covariance = Eigen::Matrix3d::Identity() * ob.covariance.trace() / 3;
      const HandEyeSolution a = spherecal::solveHandEye(d.obs, o);
      const HandEyeSolution b = spherecal::solveHandEye(iso, o);
      const double ea =
          spherecal::test::predictionError(cfg, a.transform, a.sphere_center, 200, 7000 + seed);
      const double eb =
          spherecal::test::predictionError(cfg, b.transform, b.sphere_center, 200, 7000 + seed);
      weighted += ea / seeds;
      isotropic += eb / seeds;
      if (ea < eb) ++wins;
    }
    std::printf(
        "[ info     ] %s prediction error: covariance-weighted %.4f, isotropic %.4f mm, "
        "wins %d/%d\n",
        name(setup).c_str(), weighted, isotropic, wins, seeds);
    EXPECT_LT(weighted, isotropic);
    EXPECT_GE(wins, seeds / 2);
  }
}

// --- degenerate and bad input -----------------------------------------------------------

template <typename F>
std::string degenerateMessage(F&& f) {
  try {
    f();
  } catch (const spherecal::DegenerateData& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception: ") + e.what();
  }
  return "no exception";
}

TEST(HandEye, TooFewSamplesThrow) {
  SynthConfig cfg;
  cfg.n = 3;
  const SynthData d = makeHandEye(cfg, 1);
  // Given centre: 3 are enough; estimated centre: not.
  EXPECT_NO_THROW(spherecal::solveHandEye(d.obs, optionsFor(cfg.setup, HandEyeMethod::Best, &d)));
  const std::string m = degenerateMessage(
      [&] { spherecal::solveHandEye(d.obs, optionsFor(cfg.setup, HandEyeMethod::Best, nullptr)); });
  EXPECT_TRUE(contains(m, "3 usable samples, need at least 5")) << m;
  // 4 with the centre estimated: the closed-form start (15 unknowns) was underdetermined and
  // 4 of 48 simulated sets ended far off with status ok (a review of hard datasets).
  SynthConfig cfg4 = cfg;
  cfg4.n = 4;
  const SynthData d4 = makeHandEye(cfg4, 1);
  const std::string m4 = degenerateMessage(
      [&] { spherecal::solveHandEye(d4.obs, optionsFor(cfg4.setup, HandEyeMethod::Best, nullptr)); });
  EXPECT_TRUE(contains(m4, "4 usable samples, need at least 5 (sphere centre estimated: 9 unknowns; the closed-form start solves 15)"))
      << m4;
  spherecal::AlignedVector<spherecal::HandEyeObservation> two(d.obs.begin(), d.obs.begin() + 2);
  const std::string m2 = degenerateMessage(
      [&] { spherecal::solveHandEye(two, optionsFor(cfg.setup, HandEyeMethod::Best, &d)); });
  EXPECT_TRUE(contains(m2, "2 usable samples, need at least 3")) << m2;
  const std::string m3 = degenerateMessage(
      [&] { spherecal::solveHandEye(d.obs, optionsFor(cfg.setup, HandEyeMethod::Paper, &d)); });
  EXPECT_TRUE(contains(m3, "need at least 4")) << m3;
}

// 10,000 rows ran out of memory in the honest covariance's (3m)^2 matrices and ended as an
// internal error (a hostile-input review): more than kMaxHandEyeObservations are refused first.
TEST(HandEye, MoreObservationsThanTheLimitAreRefusedBeforeTheSolve) {
  SynthConfig cfg;
  cfg.n = 20;
  const SynthData d = makeHandEye(cfg, 1);
  spherecal::AlignedVector<spherecal::HandEyeObservation> many;
  while (many.size() <= spherecal::kMaxHandEyeObservations) many.push_back(d.obs[many.size() % d.obs.size()]);
  try {
    spherecal::solveHandEye(many, optionsFor(cfg.setup, HandEyeMethod::Best, nullptr));
    ADD_FAILURE() << "solved";
  } catch (const spherecal::InvalidInput& e) {
    EXPECT_TRUE(contains(e.what(), "1001 calibrate samples, at most 1000")) << e.what();
  }
}

TEST(HandEye, DegeneratePoseSetsThrowWithExplanation) {
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    SCOPED_TRACE(name(setup));
    SynthConfig cfg;
    cfg.setup = setup;
    cfg.noise = false;
    // Rotations all equal.
    cfg.rotation_spread_deg = 0;
    SynthData d = makeHandEye(cfg, 3);
    std::string m = degenerateMessage(
        [&] { spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::Best, nullptr)); });
    EXPECT_TRUE(contains(m, "rotations are all equal")) << m;
    EXPECT_NO_THROW(spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::Best, &d)));
    // Rotations all about one axis: rebuild poses rotating about the same axis only.
    cfg.rotation_spread_deg = 35;
    d = makeHandEye(cfg, 3);
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
    Eigen::Isometry3d T;
    Eigen::Vector3d p;
    spherecal::test::synthTruth(setup, T, p);
    for (std::size_t i = 0; i < d.obs.size(); ++i) {
      auto& o = d.obs[i];
      const Eigen::Vector3d c(o.x, spherecal::sign(o.side) * o.d, o.z);
      const Eigen::Matrix3d Ri =
          Eigen::AngleAxisd(0.05 * static_cast<double>(i), axis).toRotationMatrix();
      o.T_BE.linear() =
          setup == SetupKind::EyeToHand ? Eigen::Matrix3d(Ri) : Eigen::Matrix3d(Ri.transpose());
      if (setup == SetupKind::EyeToHand)
        o.T_BE.translation() = T * c - o.T_BE.linear() * p;
      else
        o.T_BE.translation() = p - o.T_BE.linear() * (T * c);
    }
    m = degenerateMessage(
        [&] { spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::Best, nullptr)); });
    EXPECT_TRUE(contains(m, "all about one axis")) << m;
    // Centres collinear in the scanner frame.
    d = makeHandEye(cfg, 4);
    for (std::size_t i = 0; i < d.obs.size(); ++i) {
      auto& o = d.obs[i];
      o.x = -30 + 2.0 * static_cast<double>(i);
      o.z = 200 + 1.0 * static_cast<double>(i);
      o.d = 8;
      o.side = spherecal::Side::Plus;
    }
    m = degenerateMessage(
        [&] { spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::Best, &d)); });
    EXPECT_TRUE(contains(m, "nearly collinear")) << m;
    // Affine methods: all centres in one plane y = d (one side, one section radius).
    d = makeHandEye(cfg, 5);
    for (auto& o : d.obs) {
      o.d = 8;
      o.side = spherecal::Side::Plus;
    }
    m = degenerateMessage([&] {
      spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::PaperBaseline, &d));
    });
    EXPECT_TRUE(contains(m, "paper-baseline")) << m;
    EXPECT_TRUE(contains(m, "coplanar")) << m;
  }
}

TEST(HandEye, BadInputThrowsInvalidInputNamingObservation) {
  SynthConfig cfg;
  const SynthData d = makeHandEye(cfg, 2);
  auto expectInvalid = [&](spherecal::AlignedVector<spherecal::HandEyeObservation> obs,
                           const HandEyeOptions& o, const std::string& part) {
    try {
      spherecal::solveHandEye(obs, o);
      ADD_FAILURE() << "no throw, expected: " << part;
    } catch (const spherecal::InvalidInput& e) {
      EXPECT_TRUE(contains(e.what(), part)) << e.what();
    }
  };
  const HandEyeOptions o = optionsFor(cfg.setup, HandEyeMethod::Best, nullptr);
  auto obs = d.obs;
  obs[4].x = std::nan("");
  expectInvalid(obs, o, "observation 4: centre");
  obs = d.obs;
  obs[2].d = -1;
  expectInvalid(obs, o, "observation 2: d = -1");
  obs = d.obs;
  obs[7].T_BE.linear() *= 1.01;
  expectInvalid(obs, o, "observation 7: robot pose rotation is not orthonormal");
  obs = d.obs;
  obs[1].covariance(0, 0) = -1;
  expectInvalid(obs, o, "observation 1: centre covariance");
  obs = d.obs;
  obs[3].side = static_cast<spherecal::Side>(2);  // not an enumerator: the check must catch it
  expectInvalid(obs, o, "observation 3: side 2");
  HandEyeOptions bad = o;
  bad.robot_sigma = -0.1;
  expectInvalid(d.obs, bad, "robot_sigma");
  EXPECT_THROW(spherecal::parseHandEyeMethod("fast"), spherecal::InvalidInput);
  for (const HandEyeMethod m :
       {HandEyeMethod::Best, HandEyeMethod::Paper, HandEyeMethod::PaperBaseline})
    EXPECT_EQ(spherecal::parseHandEyeMethod(spherecal::toString(m)), m);
}

// --- properties -------------------------------------------------------------------------

TEST(HandEye, MovingTheBaseMovesTheAnswer) {
  // Eye-to-hand: T_BE -> G T_BE for all poses gives T_BC -> G T_BC, p_E unchanged.
  // Eye-in-hand: T_BE -> G T_BE gives T_EC unchanged, p_B -> G p_B.
  Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
  G.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  G.translation() = Eigen::Vector3d(-300, 120, 45);
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    SCOPED_TRACE(name(setup));
    SynthConfig cfg;
    cfg.setup = setup;
    cfg.robot_sigma = 0.05;
    cfg.outlier_samples = 2;
    const SynthData d = makeHandEye(cfg, 31);
    auto moved = d.obs;
    for (auto& o : moved) o.T_BE = G * o.T_BE;
    const HandEyeOptions o = optionsFor(setup, HandEyeMethod::Best, nullptr);
    const HandEyeSolution a = spherecal::solveHandEye(d.obs, o);
    const HandEyeSolution b = spherecal::solveHandEye(moved, o);
    // Both are converged optima of the same problem: agreement to the LM tolerance.
    const double tol = 1e-8 * d.T_true.matrix().norm();
    if (setup == SetupKind::EyeToHand) {
      EXPECT_LT((b.transform.matrix() - G.matrix() * a.transform.matrix()).norm(), tol);
      EXPECT_LT((b.sphere_center - a.sphere_center).norm(), tol);
    } else {
      EXPECT_LT((b.transform.matrix() - a.transform.matrix()).norm(), tol);
      EXPECT_LT((b.sphere_center - G * a.sphere_center).norm(), tol);
    }
    EXPECT_EQ(a.weights, b.weights);
  }
}

TEST(HandEye, LeaveOneOutExceedsFitResidualOnNoisyData) {
  // LOO predicts each sample from the others: its error must exceed the in-sample residual
  // (which the fit itself shrinks), yet stay within a few noise levels.
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    SCOPED_TRACE(name(setup));
    SynthConfig cfg;
    cfg.setup = setup;
    cfg.robot_sigma = 0.05;
    const SynthData d = makeHandEye(cfg, 77);
    const HandEyeSolution s =
        spherecal::solveHandEye(d.obs, optionsFor(setup, HandEyeMethod::Best, nullptr));
    ASSERT_TRUE(s.loo_mean && s.loo_max);
    double mean = 0;
    for (double e : s.residuals) mean += e / static_cast<double>(s.residuals.size());
    EXPECT_GT(*s.loo_mean, mean);
    EXPECT_GE(*s.loo_max, *s.loo_mean);
    // Per-sample 3-D noise: robot 0.05 + centre ~0.02..0.08 mm per axis: 5 x sqrt(3) x 0.1.
    EXPECT_LT(*s.loo_mean, 5 * std::sqrt(3.0) * 0.1);
  }
}

TEST(HandEye, LeaveOneOutHoldsOutEverySampleIncludingRejected) {
  // The reported LOO is what re-running the solve without each sample in turn
  // gives, the samples the full solve rejected included (their large errors count), with
  // the gate or eq. 11-13 reweighting running inside each fold.
  for (const HandEyeMethod method :
       {HandEyeMethod::Best, HandEyeMethod::Paper, HandEyeMethod::PaperBaseline}) {
    for (const bool given : {true, false}) {
      SCOPED_TRACE(spherecal::toString(method) + (given ? " centre given" : " centre estimated"));
      SynthConfig cfg;
      cfg.setup = SetupKind::EyeToHand;
      cfg.outlier_samples = 2;
      cfg.gross_poses = 1;
      const SynthData d = makeHandEye(cfg, 5);
      HandEyeOptions o = optionsFor(cfg.setup, method, given ? &d : nullptr);
      const HandEyeSolution s = spherecal::solveHandEye(d.obs, o);
      ASSERT_TRUE(s.loo_mean && s.loo_max);
      o.leave_one_out = false;
      spherecal::AlignedVector<spherecal::HandEyeObservation> all = d.obs;
      if (method == HandEyeMethod::Best) {
        // The folds reuse the full set's noise estimate, not their own.
        ASSERT_TRUE(s.robot_noise && s.robot_noise->estimated);
        o.robot_sigma = std::max(s.robot_noise->sigma_mm, 1e-3);  // the whitening's floor
        o.estimate_robot_sigma = false;
        for (spherecal::HandEyeObservation& ob : all)
          ob.covariance *= s.robot_noise->profile_scale * s.robot_noise->profile_scale;
      }
      double sum = 0, mx = 0;
      for (std::size_t k = 0; k < d.obs.size(); ++k) {
        spherecal::AlignedVector<spherecal::HandEyeObservation> fold = all;
        fold.erase(fold.begin() + static_cast<std::ptrdiff_t>(k));
        const HandEyeSolution f = spherecal::solveHandEye(fold, o);
        EXPECT_FALSE(f.loo_mean.has_value());
        spherecal::HandEyeObservation held = d.obs[k];
        held.side = s.sides[k];
        const double e = spherecal::handEyeResidual(cfg.setup, f.transform, f.sphere_center, held);
        sum += e;
        mx = std::max(mx, e);
      }
      const double mean = sum / static_cast<double>(d.obs.size());
      // The same solves: equal to rounding.
      EXPECT_NEAR(*s.loo_mean, mean, 1e-12 * (1 + mean));
      EXPECT_NEAR(*s.loo_max, mx, 1e-12 * (1 + mx));
      // The corrupted samples are predicted badly, so the max is at least their size.
      if (method == HandEyeMethod::Best) {
        EXPECT_GT(*s.loo_max, 0.5 * cfg.outlier_mm);
      }
    }
  }
}

}  // namespace

// --- the noise model estimated from the data ----------------------------------------------

TEST(HandEyeNoise, BothVarianceComponentsAreRecovered) {
  // The centres carry 3x the noise their covariance claims (C_i handed over as C_i / 9, as a
  // white-noise circle fit on correlated residuals does) and the robot 0.1 mm per axis: the
  // estimate finds both. 40 seeds of 30 samples; each estimate's spread is ~10-15 %, so the
  // means are held to 4 standard errors of the seed-wise values.
  for (const SetupKind setup : {SetupKind::EyeToHand, SetupKind::EyeInHand}) {
    SCOPED_TRACE(name(setup));
    std::vector<double> k, s;
    for (int seed = 1; seed <= 40; ++seed) {
      SynthConfig cfg;
      cfg.setup = setup;
      cfg.robot_sigma = 0.1;
      cfg.sigma_xz = 0.06;
      cfg.sigma_r = 0.06;
      SynthData d = makeHandEye(cfg, 7000 + seed);
      for (spherecal::HandEyeObservation& o : d.obs) o.covariance /= 9.0;
      HandEyeOptions o = optionsFor(setup, HandEyeMethod::Best, nullptr);
      const spherecal::RobotNoiseEstimate e = spherecal::estimateRobotNoise(d.obs, o);
      ASSERT_TRUE(e.estimated);
      k.push_back(e.profile_scale);
      s.push_back(e.sigma_mm);
    }
    auto meanSe = [](const std::vector<double>& v, double* se) {
      double m = 0, var = 0;
      for (double x : v) m += x / v.size();
      for (double x : v) var += (x - m) * (x - m) / (v.size() - 1);
      *se = std::sqrt(var / v.size());
      return m;
    };
    double se_k = 0, se_s = 0;
    const double mk = meanSe(k, &se_k), ms = meanSe(s, &se_s);
    std::printf("[ info     ] profile scale %.3f +- %.3f (truth 3), robot sigma %.4f +- %.4f (truth 0.1)\n", mk, se_k,
                ms, se_s);
    EXPECT_NEAR(mk, 3.0, 4 * se_k + 0.05 * 3.0);
    EXPECT_NEAR(ms, 0.1, 4 * se_s + 0.05 * 0.1);
  }
}

TEST(HandEyeNoise, AGivenRobotSigmaIsAnOverride) {
  SynthConfig cfg;
  cfg.robot_sigma = 0.2;
  const SynthData d = makeHandEye(cfg, 11);
  HandEyeOptions o = optionsFor(cfg.setup, HandEyeMethod::Best, nullptr);
  o.robot_sigma = 0.03;
  o.estimate_robot_sigma = false;
  const spherecal::RobotNoiseEstimate e = spherecal::estimateRobotNoise(d.obs, o);
  EXPECT_FALSE(e.estimated);
  EXPECT_EQ(e.sigma_mm, 0.03);
  EXPECT_EQ(e.profile_scale, 1.0);
}
