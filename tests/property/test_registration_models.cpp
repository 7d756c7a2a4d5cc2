// SPDX-License-Identifier: BSD-3-Clause
// Model choice by honest leave-one-out: each model is chosen on data it explains
// and not on data the simpler one explains; R_eff and the scales are recovered within 5 x
// the standard deviation the solver reports (STYLE.md 7: tolerance from the injected noise,
// through s^2 (J^T J)^-1).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "support/error_of.h"
#include "support/hand_eye_synth.h"
#include "spherecal/error.h"
#include "spherecal/registration/detail/fold_threads.h"
#include "spherecal/registration/hand_eye_models.h"

namespace spherecal {
namespace {

using test::makeHandEye;
using test::SynthConfig;
using test::SynthData;

HandEyeOptions optionsFor(const SynthConfig& cfg) {
  HandEyeOptions o;
  o.setup = cfg.setup;
  o.robot_sigma = std::max(cfg.robot_sigma, 1e-3);
  return o;
}

const HandEyeModelScore& scoreOf(const HandEyeModelSolution& s, HandEyeModel m) {
  for (const HandEyeModelScore& sc : s.scores)
    if (sc.model == m) return sc;
  throw std::logic_error("no score for " + toString(m));
}

SynthConfig baseConfig(Setup setup) {
  SynthConfig cfg;
  cfg.setup = setup;
  cfg.n = 30;
  cfg.robot_sigma = 0.01;
  return cfg;
}

TEST(HandEyeModels, NamesRoundTripAndABadNameIsNamed) {
  for (HandEyeModel m : allHandEyeModels()) EXPECT_EQ(parseHandEyeModel(toString(m)), m);
  try {
    parseHandEyeModel("rigid+shear");
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("'rigid+shear'"), std::string::npos) << e.what();
  }
}

TEST(HandEyeModels, RadiusOffsetChoosesRigidRadiusAndRecoversTheEffectiveRadius) {
  for (spherecal::Setup setup : {spherecal::Setup::EyeToHand, spherecal::Setup::EyeInHand})
    for (unsigned seed : {1u, 2u, 3u}) {
      SCOPED_TRACE(toString(setup) + " seed " + std::to_string(seed));
      SynthConfig cfg = baseConfig(setup);
      cfg.radius_offset = 0.2;  // 10 sigma_r: a probing error of size a laser shows
      const SynthData data = makeHandEye(cfg, seed);
      const HandEyeModelSolution s = solveHandEyeModels(data.obs, optionsFor(cfg));
      EXPECT_EQ(s.model, HandEyeModel::RigidRadius);
      ASSERT_TRUE(s.sphere_radius_effective && s.sigma_sphere_radius_effective);
      EXPECT_NEAR(*s.sphere_radius_effective, cfg.sphere_radius + cfg.radius_offset,
                  5 * *s.sigma_sphere_radius_effective);
      EXPECT_LT(scoreOf(s, HandEyeModel::RigidRadius).loo_mean, scoreOf(s, HandEyeModel::Rigid).loo_mean);
      ASSERT_TRUE(s.solution.loo_mean);
      EXPECT_DOUBLE_EQ(*s.solution.loo_mean, scoreOf(s, HandEyeModel::RigidRadius).loo_mean);
      EXPECT_TRUE(scoreOf(s, HandEyeModel::RigidRadius).chosen);
    }
}

TEST(HandEyeModels, ScannerScaleChoosesRigidScaleAndRecoversIt) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SynthConfig cfg = baseConfig(spherecal::Setup::EyeToHand);
    cfg.scale_x = 1.004;  // 0.16 mm over the +-40 mm line, 8 sigma_xz
    cfg.scale_z = 0.997;  // 0.24 mm across the 80 mm depth range
    const SynthData data = makeHandEye(cfg, seed);
    const HandEyeModelSolution s = solveHandEyeModels(data.obs, optionsFor(cfg));
    EXPECT_EQ(s.model, HandEyeModel::RigidScale);
    ASSERT_TRUE(s.scanner_scale && s.sigma_scanner_scale);
    EXPECT_NEAR((*s.scanner_scale)(0), cfg.scale_x, 5 * (*s.sigma_scanner_scale)(0));
    EXPECT_NEAR((*s.scanner_scale)(1), cfg.scale_z, 5 * (*s.sigma_scanner_scale)(1));
    // The scale is folded into the matrix: R diag(s_x, 1, s_z).
    EXPECT_FALSE(s.solution.transform.isRigid()) << "R diag(s) is affine";
    const Eigen::Matrix3d M = s.solution.transform.matrix().topLeftCorner<3, 3>();
    EXPECT_NEAR(M.col(0).norm(), (*s.scanner_scale)(0), 1e-12);
    EXPECT_NEAR(M.col(1).norm(), 1.0, 1e-12);
    EXPECT_NEAR(M.col(2).norm(), (*s.scanner_scale)(1), 1e-12);
    const Eigen::Vector3d dt = s.solution.transform.matrix().topRightCorner<3, 1>() - data.T_true.translation();
    for (int a = 0; a < 3; ++a) EXPECT_LT(std::abs(dt(a)), 5 * (*s.solution.sigma_translation_mm)(a));
  }
}

TEST(HandEyeModels, RigidDataChoosesRigid) {
  // The over-fitting guard: on data the rigid model explains, no model with more unknowns
  // is chosen, though their full-set residuals are lower.
  for (spherecal::Setup setup : {spherecal::Setup::EyeToHand, spherecal::Setup::EyeInHand})
    for (unsigned seed = 1; seed <= 6; ++seed) {
      SCOPED_TRACE(toString(setup) + " seed " + std::to_string(seed));
      const SynthConfig cfg = baseConfig(setup);
      const SynthData data = makeHandEye(cfg, seed);
      const HandEyeModelSolution s = solveHandEyeModels(data.obs, optionsFor(cfg));
      EXPECT_EQ(s.model, HandEyeModel::Rigid);
      EXPECT_EQ(s.scores.size(), 4u);
      EXPECT_FALSE(s.sphere_radius_effective.has_value());
    }
}

TEST(HandEyeModels, FoldsOnThreadsGiveTheSameFiguresBitForBit) {
  // batch runs the folds of a dataset on its spare workers: every fold's error,
  // the means and the choice must not depend on the thread count.
  for (unsigned seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SynthConfig cfg = baseConfig(Setup::EyeToHand);
    cfg.scale_x = 1.004;
    const SynthData data = makeHandEye(cfg, seed);
    detail::setFoldThreads(1);
    const HandEyeModelSolution one = solveHandEyeModels(data.obs, optionsFor(cfg));
    detail::setFoldThreads(3);
    const HandEyeModelSolution three = solveHandEyeModels(data.obs, optionsFor(cfg));
    detail::setFoldThreads(1);
    EXPECT_EQ(one.model, three.model);
    ASSERT_EQ(one.scores.size(), three.scores.size());
    for (std::size_t m = 0; m < one.scores.size(); ++m) {
      ASSERT_EQ(one.scores[m].fold_errors.size(), three.scores[m].fold_errors.size());
      for (std::size_t k = 0; k < one.scores[m].fold_errors.size(); ++k) {
        const double a = one.scores[m].fold_errors[k], b = three.scores[m].fold_errors[k];
        EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << "model " << m << " fold " << k;
      }
      EXPECT_EQ(one.scores[m].loo_mean, three.scores[m].loo_mean);
      EXPECT_EQ(one.scores[m].loo_max, three.scores[m].loo_max);
    }
  }
}

TEST(HandEyeModels, FoldsFromTheFullSolutionStandForTheColdOnes) {
  // The folds from the full solution (HandEyeOptions::fast_leave_one_out) against
  // the cold folds, on data that exercise each path: rigid data, a radius offset and a scale
  // (the extended models' two Gauss-Newton steps), outliers (the gate, and the cold fold where
  // it would change), automatic sides, both setups. The bound is 1 % of a model's
  // leave-one-out mean; 1e-3 of the mean per fold is ten times tighter and still leaves the
  // two Gauss-Newton steps their truncation, and it caught the affine started from the full
  // weights (another eq. 11-13 fixed point: folds 30-50 % off).
  struct Case {
    std::string name;
    SynthConfig cfg;
  };
  std::vector<Case> cases;
  for (spherecal::Setup setup : {spherecal::Setup::EyeToHand, spherecal::Setup::EyeInHand}) {
    const std::string s = toString(setup);
    cases.push_back({s + " rigid", baseConfig(setup)});
    SynthConfig radius = baseConfig(setup);
    radius.radius_offset = 0.2;
    cases.push_back({s + " radius offset", radius});
    SynthConfig scale = baseConfig(setup);
    scale.scale_x = 1.004;
    cases.push_back({s + " scale", scale});
    SynthConfig outliers = baseConfig(setup);
    outliers.outlier_samples = 3;
    cases.push_back({s + " outliers", outliers});
    // Few samples and little rotation: folds at the observability limits, which the cold
    // solve refuses (no figure) and the folds from the full solution must refuse too.
    SynthConfig few = baseConfig(setup);
    few.n = 6;
    few.rotation_spread_deg = 5;
    cases.push_back({s + " few samples", few});
  }
  for (const Case& c : cases)
    for (unsigned seed : {1u, 2u, 3u}) {
      SCOPED_TRACE(c.name + " seed " + std::to_string(seed));
      SynthData data = makeHandEye(c.cfg, seed);
      if (c.name.find("outliers") != std::string::npos)
        for (std::size_t i = 0; i < data.obs.size(); i += 3) data.obs[i].side = kSideAuto;
      HandEyeOptions from_full = optionsFor(c.cfg);
      from_full.fast_leave_one_out = true;
      HandEyeModelSolution cold, fast;
      try {
        cold = solveHandEyeModels(data.obs, optionsFor(c.cfg));
      } catch (const DegenerateData&) {  // the full set refused: so is it either way
        EXPECT_THROW(solveHandEyeModels(data.obs, from_full), DegenerateData);
        continue;
      }
      fast = solveHandEyeModels(data.obs, from_full);
      EXPECT_EQ(fast.model, cold.model);
      ASSERT_EQ(fast.scores.size(), cold.scores.size());
      for (std::size_t m = 0; m < cold.scores.size(); ++m) {
        const HandEyeModelScore &a = cold.scores[m], &b = fast.scores[m];
        SCOPED_TRACE(toString(a.model));
        ASSERT_EQ(a.available, b.available);
        if (!a.available) continue;
        EXPECT_NEAR(b.loo_mean, a.loo_mean, 1e-3 * a.loo_mean);
        ASSERT_EQ(a.fold_errors.size(), b.fold_errors.size());
        for (std::size_t k = 0; k < a.fold_errors.size(); ++k) {
          EXPECT_EQ(std::isfinite(a.fold_errors[k]), std::isfinite(b.fold_errors[k])) << "fold " << k;
          if (std::isfinite(a.fold_errors[k])) {
            EXPECT_NEAR(b.fold_errors[k], a.fold_errors[k], 1e-3 * a.loo_mean) << "fold " << k;
          }
        }
      }
    }
}

TEST(HandEyeModels, AFixedModelIsKeptAndEveryModelIsStillScored) {
  const SynthConfig cfg = baseConfig(spherecal::Setup::EyeToHand);
  const SynthData data = makeHandEye(cfg, 4);
  HandEyeModelOptions mo;
  mo.model = HandEyeModel::Affine;
  const HandEyeModelSolution s = solveHandEyeModels(data.obs, optionsFor(cfg), mo);
  EXPECT_EQ(s.model, HandEyeModel::Affine);
  EXPECT_TRUE(scoreOf(s, HandEyeModel::Affine).chosen);
  EXPECT_FALSE(scoreOf(s, HandEyeModel::Rigid).chosen);
  for (const HandEyeModelScore& sc : s.scores) EXPECT_GT(sc.loo_mean, 0) << toString(sc.model);
}

TEST(HandEyeModels, RadiusEstimationRecoversTheRadius) {
  // The HandEyeSync case: the certificate is unknown; start from a nominal 1 mm off.
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SynthConfig cfg = baseConfig(spherecal::Setup::EyeInHand);
    cfg.sphere_radius = 16;     // nominal
    cfg.radius_offset = -1.0;   // true 15
    const SynthData data = makeHandEye(cfg, seed);
    HandEyeModelOptions mo;
    mo.estimate_radius = true;
    HandEyeOptions o = optionsFor(cfg);
    o.leave_one_out = false;
    const HandEyeModelSolution s = solveHandEyeModels(data.obs, o, mo);
    EXPECT_EQ(s.model, HandEyeModel::RigidRadius);
    ASSERT_TRUE(s.sphere_radius_effective);
    EXPECT_NEAR(*s.sphere_radius_effective, 15.0, 5 * *s.sigma_sphere_radius_effective);
    ASSERT_TRUE(s.solution.transform.isRigid()) << "R_eff changes d, not the rotation";
    const Eigen::Vector3d dt = s.solution.transform.isometry().translation() - data.T_true.translation();
    for (int a = 0; a < 3; ++a) EXPECT_LT(std::abs(dt(a)), 5 * (*s.solution.sigma_translation_mm)(a));
  }
}

TEST(HandEyeModels, RadiusEstimationRefusesSectionsOfOneRadius) {
  SynthConfig cfg = baseConfig(spherecal::Setup::EyeInHand);
  cfg.min_r_ratio = cfg.max_r_ratio = 0.6;  // every section at the same distance
  const SynthData data = makeHandEye(cfg, 7);
  HandEyeModelOptions mo;
  mo.estimate_radius = true;
  try {
    solveHandEyeModels(data.obs, optionsFor(cfg), mo);
    FAIL() << "no throw";
  } catch (const DegenerateData& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("sphere radius cannot be estimated"), std::string::npos) << what;
    EXPECT_NE(what.find("section radii"), std::string::npos) << what;
  }
  // Not fixed: rigid+radius is left out of the comparison with its reason, rigid chosen.
  const HandEyeModelSolution s = solveHandEyeModels(data.obs, optionsFor(cfg));
  EXPECT_FALSE(scoreOf(s, HandEyeModel::RigidRadius).available);
  EXPECT_NE(s.model, HandEyeModel::RigidRadius);
}

TEST(HandEyeCovariance, SigmasStayHonestWithSmoothRobotError) {
  // A smooth pose-dependent robot error (0.05 mm scale, above 0.01 mm repeatability) is
  // mostly absorbed by the unknowns; the reported translation sigmas must still cover the
  // error: rms of (estimate - truth) / sigma per axis over 60 seeds within 0.7-1.6. On the
  // simulator's poses the rms is 0.88-1.22 (1000 seeds, bench/README.md); on this generator's
  // (random axes up to 35 deg) it reads 1.10-1.22 eye-to-hand and 1.18-1.46 eye-in-hand (x), against
  // ~2-2.7 for the plain s^2 (J^T J)^-1 on the simulator: the bound is the worst seen plus 2
  // standard errors of an rms over 60 draws (~ 1/sqrt(120) = 9 %).
  for (spherecal::Setup setup : {spherecal::Setup::EyeToHand, spherecal::Setup::EyeInHand}) {
    SCOPED_TRACE(toString(setup));
    SynthConfig cfg = baseConfig(setup);
    cfg.robot_systematic = 0.05;
    Eigen::Vector3d sum2 = Eigen::Vector3d::Zero();
    const int seeds = 60;
    for (int seed = 1; seed <= seeds; ++seed) {
      const SynthData data = makeHandEye(cfg, static_cast<unsigned>(seed));
      HandEyeOptions o = optionsFor(cfg);
      o.leave_one_out = false;
      const HandEyeSolution s = solveHandEye(data.obs, o);
      ASSERT_TRUE(s.sigma_translation_mm);
      const Eigen::Vector3d dt = s.transform.matrix().topRightCorner<3, 1>() - data.T_true.translation();
      sum2 += dt.cwiseQuotient(*s.sigma_translation_mm).cwiseAbs2();
    }
    const Eigen::Vector3d rms = (sum2 / seeds).cwiseSqrt();
    for (int a = 0; a < 3; ++a) {
      EXPECT_GT(rms(a), 0.7) << "axis " << a;
      EXPECT_LT(rms(a), 1.6) << "axis " << a;
    }
  }
}

TEST(HandEyeModels, WithSphereRadiusRecomputesDFromR) {
  HandEyeObservation o;
  o.r = 12;
  o.sigma_r = 0.02;
  o.sphere_radius = 15;
  o.d = 9;
  o.covariance(1, 1) = std::pow(12.0 / 9.0 * 0.02, 2);
  const HandEyeObservation q = withSphereRadius(o, 13);
  EXPECT_NEAR(q.d, 5.0, 1e-12);
  EXPECT_NEAR(std::sqrt(q.covariance(1, 1)), 12.0 / 5.0 * 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(q.sphere_radius, 13);
  HandEyeObservation unknown = o;
  unknown.r = 0;
  EXPECT_DOUBLE_EQ(withSphereRadius(unknown, 13).d, 9);
}

}  // namespace
}  // namespace spherecal
