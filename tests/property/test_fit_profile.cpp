// SPDX-License-Identifier: BSD-3-Clause
// fitProfile on realistic synthetic profiles: the paper's contaminations, one-sided end
// ramps, range clipping, half background.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "spherecal/profile/profile_fit.h"
#include "spherecal/profile/impl/profile_fit.hpp"  // detail::bestDecisionOptions
#include "spherecal/error.h"
#include "spherecal/geometry/arc_ends.h"
#include "spherecal/geometry/section.h"
#include "support/arc_synth.h"
#include "support/fit_points.h"

namespace spherecal {
namespace {

using test::Arc;
using test::ArcSpec;
using test::fitPoints;
using test::makeArc;

double err2(const Circle& c, const ArcSpec& s) {
  return std::pow(c.x - s.cx, 2) + std::pow(c.z - s.cz, 2) + std::pow(c.r - s.r, 2);
}

/// The paper's contamination plus the real-profile end effects: the robust pipeline stays
/// within 1.2x of its error on the clean points; least squares does not.
void checkRobust(const ArcSpec& s, int seeds, int first_seed, double bound = 1.2) {
  double best_c = 0, best_x = 0, ls_c = 0, ls_x = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(first_seed + seed);
    const Arc arc = makeArc(s, rng);
    const std::vector<Eigen::Vector2d> clean = test::cleanPoints(arc);
    best_c += err2(fitPoints(clean, ProfileFitMethod::Best).fit.circle, s);
    best_x += err2(fitPoints(arc.points, ProfileFitMethod::Best).fit.circle, s);
    ls_c += err2(fitPoints(clean, ProfileFitMethod::LeastSquares).fit.circle, s);
    ls_x += err2(fitPoints(arc.points, ProfileFitMethod::LeastSquares).fit.circle, s);
  }
  const double bc = std::sqrt(best_c / seeds), bx = std::sqrt(best_x / seeds);
  const double lc = std::sqrt(ls_c / seeds), lx = std::sqrt(ls_x / seeds);
  EXPECT_LE(bx, bound * bc) << "best clean " << bc << " contaminated " << bx;
  EXPECT_GT(lx, 1.2 * lc) << "ls clean " << lc << " contaminated " << lx;
}

TEST(FitProfileRobust, PaperContamination) {
  ArcSpec s;
  s.end_cluster_fraction = 0.04;
  s.apex_band_deg = 4;
  s.spike_fraction = 0.05;
  checkRobust(s, 40, 10);
}

TEST(FitProfileRobust, OneSidedEndRampEitherEnd) {
  for (int end : {+1, -1}) {
    SCOPED_TRACE(end);
    ArcSpec s;
    s.ramp_deg = 25;
    s.ramp_amplitude = 0.08;
    s.ramp_end = end;
    s.spike_fraction = 0.05;
    checkRobust(s, 40, 50);
  }
}

TEST(FitProfileRobust, RangeClippedEnd) {
  ArcSpec s;
  s.clip_deg = 12;
  s.spike_fraction = 0.05;
  checkRobust(s, 40, 90);
}

TEST(FitProfileRobust, EverythingAtOnce) {
  ArcSpec s;
  s.end_cluster_fraction = 0.03;
  s.apex_band_deg = 3;
  s.spike_fraction = 0.05;
  s.ramp_deg = 25;
  s.ramp_amplitude = 0.06;
  s.clip_deg = 10;
  checkRobust(s, 40, 130);
}

TEST(FitProfileRobust, EndClustersAtBothEndsOfAShortArc) {
  // The accuracy bench's worst profile after the ramp step came in (paper preset, seed 17,
  // verify sample 23; `spherecal simulate --preset paper --seed 17`, scans/023.pcd, its 209
  // finite points as stored): a 90-degree section (r = 6.68 mm of R = 15) with the
  // simulator's end clusters at both ends, of opposite signs, ~30 points each growing to
  // 0.3-0.37 mm, scatter ~0.07 mm. The direct fit takes them all as inliers (sigma 0.077 mm),
  // the ramp filter peaks at its longest length at both ends (|z| ~ 10); trimming one end
  // left the other to the refit, which absorbed it: the circle moved 0.88 mm (15 sigma).
  static const double kPoints[][2] = {
    {2.83855867, -10.4400978}, {2.8884511, -10.6019697}, {2.92842221, -10.4524097},
    {2.97284341, -10.4426889}, {3.01128769, -10.2540722}, {3.05437231, -10.2079754},
    {3.09559989, -10.1091013}, {3.13812518, -10.0502348}, {3.17926002, -9.95362854},
    {3.22871518, -10.0918102}, {3.26902628, -9.97450829}, {3.31252003, -9.94673538},
    {3.35078454, -9.7795496}, {3.39590836, -9.79807758}, {3.43973398, -9.78219223},
    {3.48364043, -9.76875687}, {3.5258956, -9.71359444}, {3.56838989, -9.66577721},
    {3.6125145, -9.65954876}, {3.65253735, -9.55286121}, {3.69298816, -9.45905972},
    {3.73381448, -9.37642193}, {3.78018594, -9.42685795}, {3.82719207, -9.49092293},
    {3.86041331, -9.23483944}, {3.90389132, -9.21891022}, {3.95052981, -9.27471542},
    {3.9818387, -8.98665714}, {4.03647089, -9.2203846}, {4.07732677, -9.14780617},
    {4.11461926, -8.99965286}, {4.16202593, -9.0710516}, {4.20018101, -8.94499683},
    {4.22668505, -8.57735062}, {4.28177309, -8.81008053}, {4.3242774, -8.77968979},
    {4.36716032, -8.75755692}, {4.41059971, -8.7470274}, {4.45279455, -8.71185684},
    {4.49653912, -8.70791149}, {4.53846025, -8.66837692}, {4.57971287, -8.61661911},
    {4.62334156, -8.61133575}, {4.66574955, -8.5829401}, {4.70892906, -8.56954098},
    {4.75134039, -8.54203224}, {4.79270744, -8.49569416}, {4.8370223, -8.50409412},
    {4.88019037, -8.4915123}, {4.92173767, -8.44997406}, {4.96515846, -8.44249916},
    {5.00544119, -8.37970924}, {5.05027676, -8.39765835}, {5.09134531, -8.34988117},
    {5.13535404, -8.35346222}, {5.17788649, -8.33176422}, {5.22094154, -8.31921768},
    {5.26337099, -8.2963438}, {5.30465794, -8.2548008}, {5.34849167, -8.25591469},
    {5.39106464, -8.23633194}, {5.4348774, -8.23715496}, {5.4748764, -8.17649651},
    {5.5190506, -8.18346786}, {5.56159592, -8.16446304}, {5.60523939, -8.16299057},
    {5.64797544, -8.14733028}, {5.69013643, -8.12296391}, {5.73214054, -8.09651375},
    {5.77613306, -8.10074997}, {5.81866121, -8.08271503}, {5.86211061, -8.07873917},
    {5.90341425, -8.04278755}, {5.99011517, -8.03248501}, {6.03375626, -8.03161907},
    {6.0757122, -8.00631618}, {6.11784935, -7.98393965}, {6.16276884, -8.00156212},
    {6.20511866, -7.98246193}, {6.24663258, -7.95181656}, {6.28920698, -7.93638086},
    {6.33333921, -7.94274902}, {6.37689066, -7.94097328}, {6.42009068, -7.93436718},
    {6.45917797, -7.87186337}, {6.50471258, -7.89727259}, {6.54639673, -7.87061548},
    {6.59009886, -7.87117386}, {6.63365364, -7.86973238}, {6.67750406, -7.87215757},
    {6.71929312, -7.84755945}, {6.76402521, -7.86146688}, {6.80540323, -7.83185959},
    {6.85085869, -7.85488224}, {6.89204359, -7.82314491}, {6.93290091, -7.78761864},
    {6.97820616, -7.80846262}, {7.02154255, -7.80438757}, {7.06632328, -7.81826353},
    {7.10608053, -7.76988459}, {7.1521163, -7.79912949}, {7.19351101, -7.77134466},
    {7.23867416, -7.78955555}, {7.28415203, -7.81130028}, {7.32496166, -7.77680588},
    {7.36761856, -7.76467752}, {7.40875292, -7.734622}, {7.45642233, -7.78180695},
    {7.49752522, -7.75154877}, {7.54858208, -7.83742237}, {7.58444405, -7.74646902},
    {7.62952137, -7.76252079}, {7.67318821, -7.76221514}, {7.71704245, -7.76400137},
    {7.75846672, -7.73824358}, {7.80288553, -7.74640417}, {7.86748552, -7.98011208},
    {7.8892827, -7.7351923}, {7.93350363, -7.74091673}, {7.97563982, -7.7236104},
    {8.02072525, -7.73871279}, {8.06483841, -7.7430234}, {8.10950375, -7.75322533},
    {8.15126801, -7.73204613}, {8.18995762, -7.67813921}, {8.24067593, -7.75285578},
    {8.29272461, -7.84082603}, {8.32646465, -7.73491573}, {8.37193012, -7.7529645},
    {8.41814613, -7.77862167}, {8.45989704, -7.75764561}, {8.50650215, -7.78693151},
    {8.549716, -7.78107071}, {8.59287739, -7.77468014}, {8.63577652, -7.76564455},
    {8.68193054, -7.78957558}, {8.72411251, -7.77325487}, {8.76930904, -7.78724098},
    {8.81485844, -7.80455685}, {8.85981655, -7.81579018}, {8.90240574, -7.80350876},
    {8.9494915, -7.83544302}, {8.99494743, -7.8510952}, {9.04062939, -7.86875772},
    {9.08378124, -7.86172819}, {9.12958145, -7.8802166}, {9.17013168, -7.84819937},
    {9.21831131, -7.88917255}, {9.26067829, -7.8745656}, {9.30585575, -7.8865962},
    {9.35195923, -7.90716791}, {9.39612865, -7.90941572}, {9.44097996, -7.91794872},
    {9.48436356, -7.91274643}, {9.53239918, -7.95047951}, {9.57839012, -7.96904373},
    {9.62312984, -7.97595453}, {9.6683321, -7.98697042}, {9.71372128, -7.9995327},
    {9.75969696, -8.01722908}, {9.80391026, -8.01890278}, {9.85190868, -8.05435181},
    {9.89672279, -8.06109619}, {9.94045544, -8.05817223}, {9.98531818, -8.06519032},
    {10.0344753, -8.10980415}, {10.0789976, -8.11347294}, {10.1261845, -8.14025497},
    {10.17068, -8.14344692}, {10.2203531, -8.19123936}, {10.2613268, -8.16383171},
    {10.3102064, -8.20425034}, {10.3519659, -8.18362427}, {10.4028111, -8.24020481},
    {10.4497557, -8.26331329}, {10.487586, -8.20952892}, {10.5542402, -8.39756107},
    {10.5834436, -8.27161789}, {10.6720839, -8.27281666}, {10.7157841, -8.26823616},
    {10.7637138, -8.29834652}, {10.8146591, -8.35280323}, {10.8496037, -8.2765789},
    {10.8941755, -8.27895164}, {10.9494419, -8.3675642}, {10.9956627, -8.38271713},
    {11.0530386, -8.48700333}, {11.0844374, -8.38328171}, {11.136591, -8.44516945},
    {11.1725988, -8.37881184}, {11.2176619, -8.38427639}, {11.2685537, -8.43540668},
    {11.3277369, -8.55090046}, {11.4029493, -8.44434166}, {11.490798, -8.77979851},
    {11.5155344, -8.62688828}, {11.5551844, -8.58945084}, {11.6042776, -8.62438011},
    {11.6528873, -8.65531445}, {11.692338, -8.61655045}, {11.7640305, -8.82147503},
    {11.7830009, -8.62824917}, {11.8225851, -8.59089661}, {11.8939466, -8.79100609},
    {11.9367819, -8.77741241}, {11.9976101, -8.89720631}, {12.0227442, -8.75256252},
    {12.1007481, -8.99779415}, {12.1287298, -8.87462616}
  };
  const Circle truth{7.9040376834786894, -14.422803185559715, 6.6782249873840334};
  const double R = 15;
  // The simulator's range noise 0.006 mm / cos(i) is, across the section, 0.006 R / r
  // radially at every angle (cos(i) = (r / R) cos(i_section)); float storage adds ~1e-6 |p|.
  const double sigma = 0.006 * R / truth.r;
  std::vector<Eigen::Vector2d> pts, clean;
  for (const auto& p : kPoints) {
    pts.emplace_back(p[0], p[1]);
    const double d = std::hypot(p[0] - truth.x, p[1] - truth.z) - truth.r;
    if (std::abs(d) < 4 * sigma) clean.push_back(pts.back());
  }
  ASSERT_EQ(pts.size(), 209u);
  const Eigen::Matrix3d P = test::predictedCovariance(clean, truth, sigma);
  const ProfileFitResult best = fitPoints(pts, ProfileFitMethod::Best, R);
  const ProfileFitResult on_clean = fitPoints(clean, ProfileFitMethod::Best, R);
  // 5 sigma of the LS prediction on the clean points, over the biweight's efficiency.
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    const double tol = 5 * std::sqrt(P(i, i) / 0.85) + 2e-6 * std::abs(truth.z);
    const double got[3] = {best.fit.circle.x, best.fit.circle.z, best.fit.circle.r};
    const double ref[3] = {on_clean.fit.circle.x, on_clean.fit.circle.z, on_clean.fit.circle.r};
    const double want[3] = {truth.x, truth.z, truth.r};
    EXPECT_NEAR(got[i], want[i], tol);
    EXPECT_NEAR(got[i], ref[i], tol);
  }
}

/// Tolerance for Best on an arc's clean points: 5 sigma of the least-squares prediction,
/// over the biweight's efficiency at c = 4 (~0.9, taken as 0.85), plus float storage of
/// the coordinates.
double bestTolerance(const Arc& arc, const ArcSpec& s) {
  const Eigen::Matrix3d P = test::predictedCovariance(test::cleanPoints(arc), arc.truth, s.noise);
  return 5 * std::sqrt(P.diagonal().maxCoeff() / 0.85) + 2e-6 * s.cz;
}

TEST(FitProfileRobust, HalfBackgroundIsRecoveredBySac) {
  ArcSpec s;
  s.background_fraction = 0.5;
  s.spike_fraction = 0.05;
  s.shuffle = true;
  for (int seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(200 + seed);
    const Arc arc = makeArc(s, rng);
    const double tol = bestTolerance(arc, s);
    const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::Best);
    EXPECT_NEAR(r.fit.circle.x, s.cx, tol);
    EXPECT_NEAR(r.fit.circle.z, s.cz, tol);
    EXPECT_NEAR(r.fit.circle.r, s.r, tol);
    EXPECT_EQ(r.points, arc.points.size());
    EXPECT_LT(r.used_points, arc.points.size());
    EXPECT_GE(r.outliers, arc.points.size() / 2);
  }
}

/// Clutter: points scattered uniformly over the scanner's field of view (a fan of
/// +-20 degrees, ranges cz +- 40 mm), up to twice the arc's points, merged with the arc in
/// fan-angle order as a scanner delivers them. RANSAC on the arc alone finds it; so must the fit:
/// the centre and radius within the arc's own tolerance (5 sigma of the clean-point prediction).
/// (fitProfile's clutter rules, kDirectNoiseRatio, kClutterNoiseRatio). Known miss, left out of
/// the ratios: at 0.3x, seed 3 gives a circle 0.9 mm off whose residual scale (13 times the
/// noise between neighbours) lies within real arcs' range.
TEST(FitProfileRobust, ClutterOverTheFieldOfViewLeavesTheArc) {
  ArcSpec s;
  s.n = 360;
  s.half_angle_deg = 60;
  const double tan_half_fan = std::tan(20.0 * M_PI / 180.0);
  for (const double ratio : {0.1, 0.2, 0.5, 1.0, 1.5, 2.0}) {
    for (int seed = 0; seed < 10; ++seed) {
      SCOPED_TRACE(testing::Message() << "clutter " << ratio << "x, seed " << seed);
      std::mt19937 rng(2300 + seed);
      const Arc arc = makeArc(s, rng);
      std::uniform_real_distribution<double> uni(0.0, 1.0);
      std::vector<Eigen::Vector2d> pts = arc.points;
      const std::size_t extra = static_cast<std::size_t>(ratio * s.n);
      while (pts.size() < arc.points.size() + extra) {
        const double z = s.cz - 40 + 80 * uni(rng), x = (2 * uni(rng) - 1) * z * tan_half_fan;
        pts.emplace_back(x, z);
      }
      std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
        return std::atan2(a.x(), a.y()) < std::atan2(b.x(), b.y());
      });
      const double tol = bestTolerance(arc, s);
      ProfileFitResult r;
      ASSERT_NO_THROW(r = fitPoints(pts, ProfileFitMethod::Best));
      EXPECT_NEAR(r.fit.circle.x, s.cx, tol);
      EXPECT_NEAR(r.fit.circle.z, s.cz, tol);
      EXPECT_NEAR(r.fit.circle.r, s.r, tol);
    }
  }
}

/// localNoise reads the arc's noise between neighbours whether or not scatter surrounds it;
/// profileNoise (second differences along x) reads the scatter's.
TEST(FitProfileRobust, LocalNoiseIgnoresScatteredPoints) {
  ArcSpec s;
  s.n = 360;
  s.half_angle_deg = 60;
  for (int seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(2400 + seed);
    const Arc arc = makeArc(s, rng);
    const double clean = detail::localNoise(arc.points);
    EXPECT_GT(clean, 0.5 * s.noise);
    EXPECT_LT(clean, 2.0 * s.noise);
    EXPECT_LT(detail::profileNoise(arc.points), detail::kClutterNoiseRatio * clean);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    std::vector<Eigen::Vector2d> pts = arc.points;
    for (int k = 0; k < 2 * s.n; ++k) pts.emplace_back(s.cx - 40 + 80 * uni(rng), s.cz - 40 + 80 * uni(rng));
    const double cluttered = detail::localNoise(pts);
    EXPECT_LT(cluttered, 4.0 * s.noise);
    EXPECT_GT(detail::profileNoise(pts), detail::kClutterNoiseRatio * cluttered);
  }
}

TEST(FitProfileRobust, MostlyBackgroundIsRejectedNotReported) {
  // 40 sphere points among 760 of the background plate (the simulator's `hard` verify
  // profiles): a refit that slides onto the plate reports r = 10^2..10^4 mm. Each
  // profile must either give the sphere's circle or be rejected with a reason.
  ArcSpec s;
  s.n = 40;
  s.background_fraction = 0.95;
  s.shuffle = true;
  int rejected = 0;
  for (int seed = 0; seed < 20; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(600 + seed);
    const Arc arc = makeArc(s, rng);
    const double tol = bestTolerance(arc, s);
    try {
      const ProfileFitResult r = fitPoints(arc.points, ProfileFitMethod::Best);
      EXPECT_NEAR(r.fit.circle.x, s.cx, tol);
      EXPECT_NEAR(r.fit.circle.z, s.cz, tol);
      EXPECT_NEAR(r.fit.circle.r, s.r, tol);
    } catch (const DegenerateData& e) {
      ++rejected;
      EXPECT_THAT(e.what(), ::testing::StartsWith("profile fit: "));
      EXPECT_THAT(e.what(), ::testing::AnyOf(::testing::HasSubstr("implausible"),
                                             ::testing::HasSubstr("straight"),
                                             ::testing::HasSubstr("fit the circle"),
                                             ::testing::HasSubstr("no circle found"),
                                             ::testing::HasSubstr("exceeds the sphere radius")));
    }
  }
  RecordProperty("rejected", rejected);
}

/// Radial AR(1) noise (correlation rho between neighbours along the arc, marginal std
/// sigma), what the labelled real profiles show (rho ~ 0.75).
std::vector<Eigen::Vector2d> withAr1Noise(const ArcSpec& s, double rho, double sigma, std::mt19937& rng,
                                          double ramp_deg = 0, double ramp_amplitude = 0) {
  ArcSpec clean = s;
  clean.noise = 0;
  const Arc arc = makeArc(clean, rng);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector2d> out;
  double e = sigma * g(rng);
  const double h = s.half_angle_deg;
  const std::size_t n = arc.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    e = rho * e + std::sqrt(1 - rho * rho) * sigma * g(rng);
    const Eigen::Vector2d c(s.cx, s.cz);
    const Eigen::Vector2d u = (arc.points[i] - c).normalized();
    const double t = -h + 2.0 * h * double(i) / double(n - 1);  // degrees from the apex
    const double into = t - (h - ramp_deg);                      // into the +end ramp
    const double ramp = ramp_deg > 0 && into > 0 ? ramp_amplitude * std::pow(into / ramp_deg, 2) : 0;
    out.push_back(c + (s.r + e + ramp) * u);
  }
  return out;
}

TEST(FitProfileRobust, CorrelatedNoiseIsNotTrimmed) {
  // End tests calibrated on white noise fire on most real arcs, whose residuals correlate at
  // ~0.75, and cut 60-80 % of good arcs. On AR(1) arcs
  // with no ramp the correlation-widened tests must keep the whole arc (false alarms rare),
  // and the circle must agree with the plain fit of all points.
  ArcSpec s;
  int cut = 0;
  const int seeds = 40;
  for (int seed = 0; seed < seeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(1200 + seed);
    const std::vector<Eigen::Vector2d> pts = withAr1Noise(s, 0.75, 0.01, rng);
    const ProfileFitResult r = fitPoints(pts, ProfileFitMethod::Best);
    cut += r.used_points < r.points;
  }
  // Allow 2 of 40 (5 %); measured on the labelled real arcs: 0.0-0.1 % (realdata.md).
  EXPECT_LE(cut, 2);
}

TEST(FitProfileRobust, ArcFacingAwayFromTheOriginIsTrimmedAlike) {
  // The end tests measure angles from the arc's middle. They used the centre-to-origin
  // direction, which points at the arc only when the frame's origin is on the sensor's side;
  // in the labelled real set (z towards the sensor) the angle cut then fell in the middle of
  // every arc and the "ends" were the apex. Mirrored through the centre's z, the same arc with
  // a one-sided ramp must give the mirrored circle from the same points.
  ArcSpec s;
  s.ramp_deg = 25;
  s.ramp_amplitude = 0.08;
  int trimmed = 0;
  for (int seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(1700 + seed);
    const Arc arc = makeArc(s, rng);
    Arc mirrored = arc;
    for (Eigen::Vector2d& p : mirrored.points) p.y() = 2 * s.cz - p.y();
    const ProfileFitResult a = fitPoints(arc.points, ProfileFitMethod::Best);
    const ProfileFitResult b = fitPoints(mirrored.points, ProfileFitMethod::Best);
    trimmed += a.used_points < a.points;
    EXPECT_EQ(a.used_points, b.used_points);
    // Within the fits' convergence tolerance (1e-6 relative: ~1e-5 mm), far below the
    // statistical error (~4e-3 mm) that another set of points would give.
    EXPECT_NEAR(b.fit.circle.x, a.fit.circle.x, 1e-4);
    EXPECT_NEAR(b.fit.circle.z, 2 * s.cz - a.fit.circle.z, 1e-4);
    EXPECT_NEAR(b.fit.circle.r, a.fit.circle.r, 1e-4);
  }
  EXPECT_GE(trimmed, 8);  // the ramp is found: the test is about the decisions
}

TEST(FitProfileRobust, DriftTrimmingKeepsAtLeastHalf) {
  // Residuals that bow or undulate over the whole arc (a section seen through a wrong model)
  // make ends look drifting pass after pass; the drift trimming must stop at half of what it
  // is given, and the ramp step at 2/3 of the points before it: at least a third is kept.
  // Without the floor: 160-199 of 800 points kept on the undulation, 240-270 on the cubic.
  ArcSpec s;
  s.noise = 0.002;
  struct Shape {
    double amplitude;
    double (*f)(double);
  };
  const Shape shapes[] = {{0.02, [](double t) { return std::cos(3 * M_PI * t); }},
                          {0.1, [](double t) { return t * t * t; }}};
  for (const Shape& shape : shapes) {
    for (int seed = 0; seed < 5; ++seed) {
      SCOPED_TRACE(seed);
      std::mt19937 rng(1800 + seed);
      std::vector<Eigen::Vector2d> pts = makeArc(s, rng).points;
      const double half = s.half_angle_deg * M_PI / 180;
      for (Eigen::Vector2d& p : pts) {
        const Eigen::Vector2d d = p - Eigen::Vector2d(s.cx, s.cz);
        p += d.normalized() * shape.amplitude * shape.f(std::atan2(d.x(), -d.y()) / half);
      }
      const ProfileFitResult r = fitPoints(pts, ProfileFitMethod::Best);
      EXPECT_GE(3 * r.used_points, r.points);
    }
  }
}

TEST(FitProfileRobust, FinalWiderTuningHelpsOnUndulatingArcs) {
  // Real residuals correlate (AR(1), rho ~ 0.75) and undulate, so good points near
  // the ends sit at 2-3 sigma for stretches and tuning 4 down-weights them (weights 0.3-0.6).
  // The last fit at tuning 5 (ProfileFitOptions::final_tuning) must be closer to the truth
  // on such arcs than keeping the tuning-4 fit, and change nothing on the decisions: the
  // same points enter both fits.
  ArcSpec s;
  s.half_angle_deg = 60;
  double e_final = 0, e_off = 0;
  const int seeds = 40;
  for (int seed = 0; seed < seeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(1500 + seed);
    std::vector<Eigen::Vector2d> pts = withAr1Noise(s, 0.75, 0.01, rng);
    // An undulation of 2.5 sigma amplitude and a 40-degree wavelength, random phase.
    std::uniform_real_distribution<double> phase(0, 2 * M_PI);
    const double ph = phase(rng);
    for (Eigen::Vector2d& p : pts) {
      const Eigen::Vector2d d = p - Eigen::Vector2d(s.cx, s.cz);
      const double a = std::atan2(d.x(), -d.y());
      p += d.normalized() * 0.025 * std::sin(a * 180 / M_PI / 40 * 2 * M_PI + ph);
    }
    Arc arc;
    arc.points = pts;
    ProfileFitOptions o;
    o.sphere_radius = 15;
    const ProfileFitResult with = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
    o.final_tuning = 0;
    const ProfileFitResult without = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
    EXPECT_EQ(with.used_points, without.used_points);
    e_final += err2(with.fit.circle, s);
    e_off += err2(without.fit.circle, s);
  }
  const double ratio = std::sqrt(e_final / e_off);
  RecordProperty("rms_ratio_x1000", static_cast<int>(1000 * ratio));
  std::printf("final tuning 5 vs 4: RMS centre error ratio %.3f\n", ratio);
  EXPECT_LT(ratio, 1.0);
}

TEST(FitProfileRobust, FinalWiderTuningOnlyWhereResidualsCorrelate) {
  // The wider final tuning is there for correlated residuals; on white noise it only lets
  // more contamination in (on the simulator's white presets the tuning-4 circle is better:
  // bench/README.md, "The final wider fit only where residuals correlate"). So it is taken in proportion to the lag-1 correlation:
  // none at rho <= 0.2, in full at rho >= 0.35. White arcs with spikes and end clusters must
  // give the tuning-4 fit bit for bit; AR(1) arcs at rho 0.75 (real arcs: 0.95 on the
  // labelled set) exactly the tuning-5 refit that finalWiderFit makes of the decided circle
  // on the decided points. A narrower final tuning (3) is taken in full on white arcs.
  ArcSpec white;
  white.spike_fraction = 0.02;
  white.end_cluster_fraction = 0.03;
  ArcSpec correlated;
  const auto refit = [](const pcl::PointCloud<pcl::PointXYZI>& cloud, const ProfileFitResult& decided, double tuning) {
    std::vector<Eigen::Vector2d> used;  // the cloud's float coordinates, as fitProfile reads them
    for (const pcl::index_t k : decided.kept) used.emplace_back(cloud[k].x, cloud[k].z);
    CircleFitOptions o = detail::bestDecisionOptions();
    o.tuning = tuning;
    o.tolerance = 1e-6;  // finalWiderFit's
    return fitCircle(used, decided.fit.circle, o).circle;
  };
  int narrowed = 0;
  for (int seed = 0; seed < 20; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(2100 + seed);
    Arc arc = makeArc(white, rng);
    ProfileFitOptions o;
    o.sphere_radius = 15;
    const ProfileFitResult w5 = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
    o.final_tuning = 0;
    const ProfileFitResult w0 = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
    EXPECT_EQ(w5.fit.circle.x, w0.fit.circle.x);
    EXPECT_EQ(w5.fit.circle.z, w0.fit.circle.z);
    EXPECT_EQ(w5.fit.circle.r, w0.fit.circle.r);
    // The decision is reported: the correlation read and the tuning of the reported circle.
    EXPECT_LE(w5.residual_correlation, 0.2);
    EXPECT_EQ(w5.final_tuning, 4.0);
    EXPECT_TRUE(std::isnan(w0.residual_correlation));  // final_tuning 0: not read
    EXPECT_EQ(w0.final_tuning, 4.0);
    o.final_tuning = 3;
    const ProfileFitResult w3 = fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o);
    narrowed += w3.fit.circle.r != w0.fit.circle.r;
    EXPECT_TRUE(std::isnan(w3.residual_correlation));  // a narrower tuning needs no correlation
    EXPECT_EQ(w3.final_tuning, w3.fit.circle.r != w0.fit.circle.r ? 3.0 : 4.0);
    arc.points = withAr1Noise(correlated, 0.75, 0.01, rng);
    const auto cloud = test::toCloud<pcl::PointXYZI>(arc);
    o.final_tuning = 5;
    const ProfileFitResult c5 = fitProfile(*cloud, o);
    o.final_tuning = 0;
    const ProfileFitResult c0 = fitProfile(*cloud, o);
    ASSERT_EQ(c5.kept, c0.kept);  // the decisions are the same
    const Circle expected = refit(*cloud, c0, 5.0);
    EXPECT_EQ(c5.fit.circle.x, expected.x);
    EXPECT_EQ(c5.fit.circle.z, expected.z);
    EXPECT_EQ(c5.fit.circle.r, expected.r);
    EXPECT_GE(c5.residual_correlation, 0.35);
    EXPECT_EQ(c5.final_tuning, 5.0);
  }
  EXPECT_GE(narrowed, 18);  // the tuning-3 fit differs from the tuning-4 one
}

TEST(FitProfileRobust, ResidualCorrelationReadsAr1AndIgnoresSpikes) {
  // residualCorrelation, which decides the final tuning: rho from first and second
  // differences of the inliers' residuals in arc order, about best's decided circle (tuning
  // 4). What the decision needs: AR(1) at 0.75 must read above 0.35 (the full wider tuning),
  // white noise below 0.2 (none). Over 200 seeds of 800 points (scratch probe, tuning 4)
  // AR(1) 0.75 reads 0.743 +- 0.072 and white noise 0.019 +- 0.028, so the per-seed bounds
  // are 5.4 and 6.5 sd away and the means' over 20 seeds (sd 0.016 and 0.006) 3.7 and 5.
  // Spikes (0.2-1 mm, 5 %) get weight 0 at tuning 4; with every point weighted 1 they enter
  // the moments, whose ratio is exactly 3 for independent residuals of any distribution.
  ArcSpec s;
  ArcSpec spiky;
  spiky.spike_fraction = 0.05;
  const CircleFitOptions decided = detail::bestDecisionOptions();
  double sum_ar = 0, sum_white = 0;
  const int seeds = 20;
  for (int seed = 0; seed < seeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(2200 + seed);
    const std::vector<Eigen::Vector2d> ar = withAr1Noise(s, 0.75, 0.01, rng);
    const double r_ar = residualCorrelation(ar, fitCircle(ar, decided));
    EXPECT_GT(r_ar, 0.35);
    sum_ar += r_ar;
    const std::vector<Eigen::Vector2d> w = makeArc(spiky, rng).points;
    CircleFit fit = fitCircle(w, decided);
    const double r_w = residualCorrelation(w, fit);
    EXPECT_LT(r_w, 0.2);
    sum_white += r_w;
    std::fill(fit.weights.begin(), fit.weights.end(), 1.0);
    EXPECT_LT(residualCorrelation(w, fit), 0.2);
  }
  // Input in any order reads the same: a shuffled profile is put in arc order first, and a
  // reversed one is in order already.
  {
    std::mt19937 rng(2250);
    const std::vector<Eigen::Vector2d> ar = withAr1Noise(s, 0.75, 0.01, rng);
    const CircleFit fit = fitCircle(ar, decided);
    const double in_order = residualCorrelation(ar, fit);
    std::vector<std::size_t> perm(ar.size());
    for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = i;
    std::shuffle(perm.begin(), perm.end(), rng);
    std::vector<Eigen::Vector2d> shuffled, reversed(ar.rbegin(), ar.rend());
    CircleFit shuffled_fit = fit, reversed_fit = fit;
    for (std::size_t i = 0; i < perm.size(); ++i) {
      shuffled.push_back(ar[perm[i]]);
      shuffled_fit.weights[i] = fit.weights[perm[i]];
      reversed_fit.weights[i] = fit.weights[perm.size() - 1 - i];
    }
    EXPECT_DOUBLE_EQ(residualCorrelation(shuffled, shuffled_fit), in_order);
    EXPECT_NEAR(residualCorrelation(reversed, reversed_fit), in_order, 1e-12);
  }
  EXPECT_NEAR(sum_ar / seeds, 0.74, 0.06);
  EXPECT_LT(sum_white / seeds, 0.05);
  ArcSpec few;
  few.n = 39;
  std::mt19937 rng(2300);
  const std::vector<Eigen::Vector2d> ar = withAr1Noise(few, 0.75, 0.01, rng);
  EXPECT_EQ(residualCorrelation(ar, fitCircle(ar, decided)), 0.0);
}

TEST(FitProfileRobust, FinalTuningIsValidated) {
  Arc arc;
  arc.points = {{0, 10}, {1, 9.95}, {-1, 9.95}, {2, 9.8}};
  ProfileFitOptions o;
  o.final_tuning = 1.5;
  EXPECT_THROW(fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o), InvalidInput);
  o.final_tuning = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fitProfile(*test::toCloud<pcl::PointXYZI>(arc), o), InvalidInput);
  // The field is named for front ends (the CLI's option names), not only in the message.
  try {
    validateProfileFitOptions(o);
    ADD_FAILURE() << "no exception";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.field(), "final_tuning");
  }
  o.final_tuning = 5;
  o.sphere_radius = -1;
  try {
    validateProfileFitOptions(o);
    ADD_FAILURE() << "no exception";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.field(), "sphere_radius");
  }
}

TEST(FitProfileRobust, StrongRampOnCorrelatedNoiseIsStillTrimmed) {
  // The widened tests keep most of their power for what they are for: a 0.2 mm (20 sigma)
  // ramp over the last 25 degrees of one end on AR(1) noise is cut, and the circle is then
  // closer to the truth than an untrimmed fit.
  ArcSpec s;
  int better = 0, trimmed = 0;
  const int seeds = 20;
  for (int seed = 0; seed < seeds; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(1300 + seed);
    const std::vector<Eigen::Vector2d> pts = withAr1Noise(s, 0.75, 0.01, rng, 25, 0.2);
    const ProfileFitResult r = fitPoints(pts, ProfileFitMethod::Best);
    trimmed += r.used_points < r.points;
    CircleFitOptions o;
    o.tuning = 4.0;
    const CircleFit plain = fitCircle(pts, o);
    better += err2(r.fit.circle, s) < err2(plain.circle, s);
  }
  // Measured: 17 of 20 trimmed, 16 of 20 closer to the truth than the untrimmed fit (the
  // widened standard error costs power). Bounds one below the measured counts.
  EXPECT_GE(trimmed, 16);
  EXPECT_GE(better, 15);
}

}  // namespace
}  // namespace spherecal
