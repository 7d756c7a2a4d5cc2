// SPDX-License-Identifier: BSD-3-Clause
// Profile fitting: time per profile and accuracy relative to the KCR (Cramer-Rao) bound,
// side by side on the same generated arcs, and the sphere-centre error versus
// the section radius r/R that sets RadiusBand's default band.
//
//   bench_fit --benchmark_counters_tabular=true
//
// Counters: r_kcr = RMS radius error / KCR std of r; c_kcr = RMS centre error / KCR std of
// the centre (sqrt of the trace), over kAccuracyArcs arcs (clean points' bound: the
// contaminated points carry no information). For BM_CentreVsRadius: e_centre = RMS 3-D
// sphere-centre error (mm), e_y its y part.
#include <cmath>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_circle.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/profile/impl/profile_fit.hpp"  // detail::bestDecisionOptions
#include "spherecal/geometry/arc_ends.h"
#include "spherecal/geometry/section.h"
#include "spherecal/sample_consensus/sac_model_tukey_circle.h"
#include "support/arc_synth.h"

namespace {

using namespace spherecal;
using test::Arc;
using test::ArcSpec;

constexpr int kAccuracyArcs = 200;
constexpr int kTimingArcs = 16;

ArcSpec spec(int n, bool spikes) {
  ArcSpec s;
  s.n = n;
  s.noise = 0.01;
  s.half_angle_deg = 75;
  s.spike_fraction = spikes ? 0.05 : 0.0;
  return s;
}

enum class Method {
  DirectFit,
  DirectFitOnPoints,
  DirectBest,
  DirectBestNoFinal,  ///< best with ProfileFitOptions::final_tuning = 0 (its cost, side by side)
  PaperTukey,
  LeastSquares,
  OurModelRansac,
  PclCircle2D
};

/// pcl clouds: XOZ for our model, XOY (x, z stored in x, y) for PCL's Circle2D.
struct Prepared {
  Arc arc;
  pcl::PointCloud<pcl::PointXYZI>::Ptr xoz;
  pcl::PointCloud<pcl::PointXYZ>::Ptr xoz_plain, xoy;
};

Prepared prepare(const ArcSpec& s, unsigned seed) {
  std::mt19937 rng(seed);
  Prepared p;
  p.arc = test::makeArc(s, rng);
  p.xoz = test::toCloud<pcl::PointXYZI>(p.arc);
  p.xoz_plain = test::toCloud<pcl::PointXYZ>(p.arc);
  p.xoy.reset(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Eigen::Vector2d& q : p.arc.points)
    p.xoy->push_back(pcl::PointXYZ(float(q.x()), float(q.y()), 0.0f));
  return p;
}

/// PCL RANSAC (1000 iterations) with `model`, then the model's own refinement of the
/// consensus set: how both SAC rows are run.
template <typename Model>
Circle ransacThenOptimize(const Model& model, double threshold) {
  pcl::RandomSampleConsensus<pcl::PointXYZ> sac(model, threshold);
  sac.setMaxIterations(1000);
  sac.computeModel();
  Eigen::VectorXf c, r;
  pcl::Indices in;
  sac.getModelCoefficients(c);
  sac.getInliers(in);
  model->optimizeModelCoefficients(in, c, r);
  return Circle{r[0], r[1], r[2]};
}

Circle run(Method m, const Prepared& p, double threshold) {
  switch (m) {
    case Method::DirectFit: {
      // The direct robust fit of the library: Hyper + biweight geometric IRLS, c = 4.
      std::vector<Eigen::Vector2d> pts;
      pts.reserve(p.xoz->size());
      for (const auto& q : *p.xoz) pts.emplace_back(q.x, q.z);
      CircleFitOptions o;
      o.tuning = 4.0;
      return fitCircle(pts, o).circle;
    }
    case Method::DirectFitOnPoints: {
      // The same fit on points already in memory as (x, z) doubles: the algorithm alone,
      // like BM_AlgebraicOnly (direct_fit above also copies the PCL cloud into points).
      CircleFitOptions o;
      o.tuning = 4.0;
      return fitCircle(p.arc.points, o).circle;
    }
    case Method::DirectBest:
    case Method::DirectBestNoFinal:
    case Method::PaperTukey:
    case Method::LeastSquares: {
      ProfileFitOptions o;
      o.sphere_radius = 15;
      if (m == Method::DirectBestNoFinal) o.final_tuning = 0;
      o.method = m == Method::DirectBest || m == Method::DirectBestNoFinal ? ProfileFitMethod::Best
                 : m == Method::PaperTukey ? ProfileFitMethod::PaperTukey
                                           : ProfileFitMethod::LeastSquares;
      return fitProfile(*p.xoz, o).fit.circle;
    }
    case Method::OurModelRansac: {
      auto model = pcl::make_shared<SampleConsensusModelTukeyCircle<pcl::PointXYZ>>(p.xoz_plain);
      CircleFitOptions o;
      o.tuning = 4.0;
      model->setFitOptions(o);
      return ransacThenOptimize(model, threshold);
    }
    case Method::PclCircle2D:
      return ransacThenOptimize(
          pcl::make_shared<pcl::SampleConsensusModelCircle2D<pcl::PointXYZ>>(p.xoy), threshold);
  }
  return {};
}

void BM_Fit(benchmark::State& state, Method m) {
  const int n = static_cast<int>(state.range(0));
  const bool spikes = state.range(1) != 0;
  const ArcSpec s = spec(n, spikes);
  const double threshold = 3 * s.noise;
  // Accuracy (not timed).
  double er = 0, ec = 0, kr = 0, kc = 0;
  for (int k = 0; k < kAccuracyArcs; ++k) {
    const Prepared p = prepare(s, 10000 + k);
    const Circle c = run(m, p, threshold);
    const Eigen::Matrix3d P = test::predictedCovariance(test::cleanPoints(p.arc), p.arc.truth, s.noise);
    er += std::pow(c.r - s.r, 2);
    ec += std::pow(c.x - s.cx, 2) + std::pow(c.z - s.cz, 2);
    kr += P(2, 2);
    kc += P(0, 0) + P(1, 1);
  }
  state.counters["r_kcr"] = std::sqrt(er / kr);
  state.counters["c_kcr"] = std::sqrt(ec / kc);
  std::vector<Prepared> arcs;
  for (int k = 0; k < kTimingArcs; ++k) arcs.push_back(prepare(s, 20000 + k));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(run(m, arcs[i++ % arcs.size()], threshold));
  }
}

void args(benchmark::internal::Benchmark* b) {
  for (int n : {800, 3200})
    for (int spikes : {0, 1}) b->Args({n, spikes});
  b->ArgNames({"n", "spikes"})->Unit(benchmark::kMicrosecond);
}

BENCHMARK_CAPTURE(BM_Fit, direct_fit, Method::DirectFit)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, direct_fit_on_points, Method::DirectFitOnPoints)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, profile_best, Method::DirectBest)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, profile_best_final_tuning_off, Method::DirectBestNoFinal)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, profile_paper, Method::PaperTukey)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, profile_least_squares, Method::LeastSquares)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, our_model_pcl_ransac, Method::OurModelRansac)->Apply(args);
BENCHMARK_CAPTURE(BM_Fit, pcl_circle2d_ransac_lm, Method::PclCircle2D)->Apply(args);

void BM_AlgebraicOnly(benchmark::State& state) {
  const Prepared p = prepare(spec(static_cast<int>(state.range(0)), false), 1);
  for (auto _ : state) benchmark::DoNotOptimize(fitCircleAlgebraic(p.arc.points, AlgebraicFit::Hyper));
}
BENCHMARK(BM_AlgebraicOnly)->Arg(800)->Arg(3200)->Unit(benchmark::kMicrosecond);

/// The residual correlation that decides best's final wider fit (profile_fit.cpp,
/// finalWiderFit), alone: what the decision costs on every profile best fits.
void BM_ResidualCorrelation(benchmark::State& state) {
  const Prepared p = prepare(spec(static_cast<int>(state.range(0)), false), 30000);
  const CircleFit fit = fitCircle(p.arc.points, detail::bestDecisionOptions());
  for (auto _ : state) benchmark::DoNotOptimize(residualCorrelation(p.arc.points, fit));
}
BENCHMARK(BM_ResidualCorrelation)->Arg(800)->Arg(3200)->Unit(benchmark::kMicrosecond);

/// Sphere-centre error vs r/R: R = 15 mm, noise 0.01 mm, point spacing fixed along the line
/// (n = 800 r/R points on a lit arc of +-75 degrees), Best fit + eq. (3).
void BM_CentreVsRadius(benchmark::State& state) {
  const double R = 15, rho = state.range(0) / 100.0;
  ArcSpec s = spec(std::max(20, static_cast<int>(std::lround(800 * rho))), true);
  s.r = rho * R;
  double e = 0, ey = 0;
  const int arcs = 300;
  for (int k = 0; k < arcs; ++k) {
    std::mt19937 rng(40000 + k);
    const Arc a = test::makeArc(s, rng);
    ProfileFitOptions o;
    o.sphere_radius = R;
    try {
      const ProfileFitResult r = fitProfile(*test::toCloud<pcl::PointXYZI>(a), o);
      const SectionCenter c = sectionToSphereCenter(r.fit, R, Side::Plus);
      const Eigen::Vector3d truth(s.cx, std::sqrt(R * R - s.r * s.r), s.cz);
      e += (c.center - truth).squaredNorm();
      ey += std::pow(c.center.y() - truth.y(), 2);
    } catch (const std::exception&) {
      e += R * R;  // a rejected profile counts as a gross error
    }
  }
  state.counters["e_centre"] = std::sqrt(e / arcs);
  state.counters["e_y"] = std::sqrt(ey / arcs);
  for (auto _ : state) benchmark::DoNotOptimize(rho);
}
BENCHMARK(BM_CentreVsRadius)
    ->DenseRange(10, 90, 10)
    ->Arg(95)
    ->Arg(98)
    ->Iterations(1)
    ->ArgName("r_over_R_pct");

}  // namespace

BENCHMARK_MAIN();
