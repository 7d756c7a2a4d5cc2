// SPDX-License-Identifier: BSD-3-Clause
// Solver time per hand-eye method on a 30-sample synthetic calibration (tests/support
// generator: realistic centre covariances, 0.05 mm robot noise, 3 outlier samples and 2 gross
// poses), with and without leave-one-out, sphere centre given or estimated, sides known or
// automatic. Figures: bench/results/registration.md.
#include <benchmark/benchmark.h>

#include "spherecal/registration/hand_eye.h"
#include "spherecal/registration/hand_eye_models.h"
#include "spherecal/registration/paired_point.h"
#include "support/hand_eye_synth.h"

namespace {

using spherecal::HandEyeMethod;

// args: method (0 baseline, 1 paper, 2 best), centre given, LOO, auto sides
void BM_SolveHandEye(benchmark::State& state) {
  spherecal::test::SynthConfig cfg;
  cfg.n = 30;
  cfg.robot_sigma = 0.05;
  cfg.random_sides = true;
  cfg.outlier_samples = 3;
  cfg.gross_poses = 2;
  spherecal::test::SynthData d = spherecal::test::makeHandEye(cfg, 42);
  if (state.range(3))
    for (auto& o : d.obs) o.side = spherecal::kSideAuto;
  spherecal::HandEyeOptions opt;
  opt.method = static_cast<HandEyeMethod>(state.range(0));
  if (state.range(1)) opt.sphere_center = d.p_true;
  opt.leave_one_out = state.range(2) != 0;
  for (auto _ : state) {
    spherecal::HandEyeSolution s = spherecal::solveHandEye(d.obs, opt);
    benchmark::DoNotOptimize(s.transform.matrix().data());
  }
  state.SetLabel(spherecal::toString(opt.method) + (state.range(1) ? " p given" : " p estimated") +
                 (state.range(2) ? " +LOO" : "") + (state.range(3) ? " auto sides" : ""));
}
BENCHMARK(BM_SolveHandEye)
    ->ArgNames({"method", "given", "loo", "auto"})
    ->ArgsProduct({{0, 1, 2}, {0, 1}, {0, 1}, {0}})
    ->Args({2, 0, 1, 1})
    ->Args({2, 1, 1, 1})
    ->Unit(benchmark::kMicrosecond);

// Method best with model selection: every model's honest leave-one-out, as
// `spherecal calibrate` does by default. args: auto sides.
void BM_SolveHandEyeModels(benchmark::State& state) {
  spherecal::test::SynthConfig cfg;
  cfg.n = 30;
  cfg.robot_sigma = 0.05;
  cfg.random_sides = true;
  cfg.outlier_samples = 3;
  cfg.gross_poses = 2;
  spherecal::test::SynthData d = spherecal::test::makeHandEye(cfg, 42);
  if (state.range(0))
    for (auto& o : d.obs) o.side = spherecal::kSideAuto;
  spherecal::HandEyeOptions opt;
  for (auto _ : state) {
    spherecal::HandEyeModelSolution s = spherecal::solveHandEyeModels(d.obs, opt);
    benchmark::DoNotOptimize(s.solution.transform.matrix().data());
  }
  state.SetLabel(std::string("best, 4 models +LOO") + (state.range(0) ? " auto sides" : ""));
}
BENCHMARK(BM_SolveHandEyeModels)->ArgNames({"auto"})->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_PairedEstimator(benchmark::State& state) {
  spherecal::test::SynthConfig cfg;
  cfg.n = 30;
  const spherecal::test::SynthData d = spherecal::test::makeHandEye(cfg, 7);
  Eigen::Matrix3Xd src(3, cfg.n), tgt(3, cfg.n);
  for (int i = 0; i < cfg.n; ++i) {
    const auto& o = d.obs[static_cast<std::size_t>(i)];
    src.col(i) = Eigen::Vector3d(o.x, spherecal::sign(o.side) * o.d, o.z);
    tgt.col(i) = o.T_BE * d.p_true;
  }
  const Eigen::VectorXd w = Eigen::VectorXd::Ones(cfg.n);
  for (auto _ : state) {
    Eigen::Matrix4d m;
    switch (state.range(0)) {
      case 0:
        m = spherecal::estimateAffineWeighted(src, tgt, w);
        break;
      case 1:
        m = spherecal::estimateRigidWeighted(src, tgt, w);
        break;
      default:
        m = spherecal::estimateReweighted(src, tgt, w, spherecal::PairedModel::Affine).matrix;
    }
    benchmark::DoNotOptimize(m.data());
  }
  state.SetLabel(state.range(0) == 0   ? "affine"
                 : state.range(0) == 1 ? "rigid"
                                       : "reweighted affine");
}
BENCHMARK(BM_PairedEstimator)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
