// SPDX-License-Identifier: BSD-3-Clause
// Labelled real profiles: the Standard Sphere Seg Dataset V1 of
// github.com/tangyipeng100/hand_eye_cali_circle_segmentation, 2,255 profiles of a sphere of
// R = 19.05 mm as CSV x,z,label (label 1 = sphere). Per profile, the in-plane centre error of
// each method on the WHOLE profile (background included, as a user gives it) against a plain
// geometric circle fit of the sphere-labelled points alone; the scatter of repeat captures
// (N_1..N_5 of one position) about their mean; the share of sphere points the fit kept; and
// whether the real residuals are white (neighbour correlation) and how often Best's end tests
// (ramp matched filter, region-mean drift) fire on real arcs against white-noise twins.
//
//   realdata_labelled DATASET_ROOT [--radius 19.05] [--list PROFILES.csv] [--arc-trim DEG] [--end-margin DEG]
//
// --arc-trim: method best with ProfileFitOptions::arc_trim (max angle from the apex, DEG; the
// apex +z, towards this set's sensor). --end-margin: best's circle refitted without the last
// DEG of its arc at each end (a diagnostic, end_margin.h).
//
// DATASET_ROOT is the extracted data/Standard_sphere_seg_dataset_v1 folder (labelled.sh).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "end_margin.h"
#include "plain_fit.h"
#include "residual_stats.h"
#include "spherecal/profile/profile_fit.h"
#include "spherecal/error.h"
#include "spherecal/cell_io/import.h"
#include "spherecal/cell_io/profile_text.h"

namespace {

using namespace spherecal;
namespace fs = std::filesystem;
constexpr double kBad = 0.1;  // mm: the "off by more than 0.1 mm"
const char* kMethods[] = {"best", "paper", "plain"};
constexpr int kNumMethods = 3;

struct Measured {
  std::string path, group;  // group: folder + position (the N of N_k); empty: no repeats
  std::string split;        // train | val | test (the dataset's own lists)
  bool test = false;
  Eigen::Vector2d ref = Eigen::Vector2d::Zero();
  std::size_t sphere_points = 0, points = 0;
  bool ok[kNumMethods] = {false, false, false};
  Eigen::Vector2d center[kNumMethods];
  double error[kNumMethods] = {0, 0, 0};
  std::size_t used[kNumMethods] = {0, 0, 0};
  // Residuals of Best's own circle fit on the sphere-labelled points ([0]), and of the same
  // fit on white noise at the same angles and sigma ([1]): neighbour correlation, end tests.
  double lag1[2] = {NAN, NAN}, lag5[2] = {NAN, NAN}, ramp_z[2] = {0, 0};
  bool drift[2] = {false, false};
  // fitProfile (Best) on the sphere-labelled points alone ([0]) and on the white twin ([1]):
  // did it cut anything (a false alarm: there is no background and nothing to trim), and
  // the centre error of that fit against the reference.
  bool trimmed[2] = {false, false};
  double alone_error[2] = {NAN, NAN};
  // fitProfile (Best) on the sphere-labelled points alone: Best's estimator on the reference's
  // points, so |best(whole) - this| is what segmentation costs and |this - ref| what Best's
  // robust weighting costs against the least-squares reference.
  bool alone_ok = false;
  Eigen::Vector2d alone_center = Eigen::Vector2d::Zero();
};

/// Best's circle-fit settings (profile_fit.cpp: Hyper, biweight, tuning 4, geometric, 1e-9).
CircleFitOptions bestCircleOptions() {
  CircleFitOptions o;
  o.start = AlgebraicFit::Hyper;
  o.weight = TukeyWeight::Biweight;
  o.tuning = 4.0;
  o.tolerance = 1e-9;
  return o;
}

void residualStats(const std::vector<Eigen::Vector2d>& pts, Measured& p, int k) {
  const CircleFit f = fitCircle(pts, bestCircleOptions());
  const std::vector<bench::ArcResidual> r = bench::arcResiduals(pts, f);
  p.lag1[k] = bench::lagCorrelation(r, 1);
  p.lag5[k] = bench::lagCorrelation(r, 5);
  p.ramp_z[k] = bench::rampMaxAbsZ(r, f.sigma);
  p.drift[k] = bench::driftFires(r, f.sigma);
  pcl::PointCloud<pcl::PointXYZI> cloud;
  for (const Eigen::Vector2d& q : pts) {
    pcl::PointXYZI c;
    c.x = static_cast<float>(q.x());
    c.y = 0;
    c.z = static_cast<float>(q.y());
    c.intensity = 0;
    cloud.push_back(c);
  }
  ProfileFitOptions o;
  o.sphere_radius = 19.05;
  try {
    const ProfileFitResult b = fitProfile(cloud, o);
    p.trimmed[k] = b.used_points < b.points;
    p.alone_error[k] = (Eigen::Vector2d(b.fit.circle.x, b.fit.circle.z) - Eigen::Vector2d(f.circle.x, f.circle.z)).norm();
    if (k == 0) {
      p.alone_ok = true;
      p.alone_center = {b.fit.circle.x, b.fit.circle.z};
    }
  } catch (const DegenerateData&) {
    p.trimmed[k] = true;
  }
}

/// The same points' directions about the fitted circle, at radius r + N(0, sigma).
std::vector<Eigen::Vector2d> whiteNoiseTwin(const std::vector<Eigen::Vector2d>& pts, unsigned seed) {
  const CircleFit f = fitCircle(pts, bestCircleOptions());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, f.sigma);
  const Eigen::Vector2d c(f.circle.x, f.circle.z);
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& q : pts) {
    const Eigen::Vector2d u = (q - c).normalized();
    out.push_back(c + (f.circle.r + noise(rng)) * u);
  }
  return out;
}

void residualRow(const char* split, const std::vector<const Measured*>& ps) {
  for (int k = 0; k < 2; ++k) {
    std::vector<double> l1, l5;
    std::size_t ramp4 = 0, ramp3 = 0, drift = 0, trimmed = 0;
    std::vector<double> alone;
    for (const Measured* p : ps) {
      trimmed += p->trimmed[k];
      if (std::isfinite(p->alone_error[k])) alone.push_back(p->alone_error[k]);
      if (std::isfinite(p->lag1[k])) l1.push_back(p->lag1[k]);
      if (std::isfinite(p->lag5[k])) l5.push_back(p->lag5[k]);
      ramp4 += p->ramp_z[k] > 4;
      ramp3 += p->ramp_z[k] > 3;
      drift += p->drift[k];
    }
    const double n = static_cast<double>(ps.size());
    std::printf("| %s | %s | %zu | %.3f | %.3f / %.3f | %.3f | %.1f %% | %.1f %% | %.1f %% | %.1f %% | %.4f / %.4f |\n", split,
                k == 0 ? "real (sphere-labelled)" : "white-noise twin", ps.size(), bench::percentile(l1, 0.5),
                bench::percentile(l1, 0.1), bench::percentile(l1, 0.9), bench::percentile(l5, 0.5),
                100.0 * double(ramp3) / n, 100.0 * double(ramp4) / n, 100.0 * double(drift) / n,
                100.0 * double(trimmed) / n, bench::percentile(alone, 0.5), bench::percentile(alone, 0.99));
  }
}

void statsRow(const char* split, const char* method, const std::vector<const Measured*>& ps, int m) {
  std::vector<double> e;
  std::size_t failed = 0, bad = 0;
  for (const Measured* p : ps) {
    if (!p->ok[m]) {
      ++failed;
      continue;
    }
    e.push_back(p->error[m]);
    bad += p->error[m] > kBad;
  }
  std::printf("| %s | %s | %zu | %zu | %.4f | %.4f | %.4f | %.4f | %zu |\n", split, method, ps.size(), failed,
              bench::percentile(e, 0.5), bench::percentile(e, 0.9), bench::percentile(e, 0.99),
              e.empty() ? NAN : *std::max_element(e.begin(), e.end()), bad + failed);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !fs::is_directory(argv[1])) {
    std::cerr << "usage: realdata_labelled DATASET_ROOT [--radius R] [--list PROFILES.csv] [--arc-trim DEG] [--end-margin DEG]\n";
    return 2;
  }
  double radius = 19.05;
  double end_margin = 0;  // --end-margin DEG: best refitted without DEG at each arc end (end_margin.h)
  std::optional<ArcTrimOptions> arc_trim;  // --arc-trim DEG: best with ProfileFitOptions::arc_trim
  std::string list_path;  // per-profile figures, for looking at the worst ones
  for (int a = 2; a + 1 < argc; ++a) {
    if (std::strcmp(argv[a], "--radius") == 0) radius = std::atof(argv[a + 1]);
    if (std::strcmp(argv[a], "--arc-trim") == 0) {
      arc_trim = ArcTrimOptions{};
      arc_trim->max_angle_from_apex_deg = std::atof(argv[a + 1]);
      // This set's z grows towards the sensor (the arcs face +z, away from the origin): the
      // sensor far along +z, so the apex is +z from every centre.
      arc_trim->sensor_origin = Eigen::Vector2d(0.0, 1e4);
    }
    if (std::strcmp(argv[a], "--list") == 0) list_path = argv[a + 1];
    if (std::strcmp(argv[a], "--end-margin") == 0) end_margin = std::atof(argv[a + 1]);
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(argv[1]))
    if (e.is_regular_file() && e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return cell_io::naturalLess(a.string(), b.string()); });

  // The dataset's validation list (lines "/label_out_1/6_2.csv"); test_set/ is the test split.
  std::set<std::string> val;
  {
    std::ifstream in(fs::path(argv[1]) / "val_file.txt");
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (!line.empty()) val.insert(line);
    }
  }
  cell_io::ProfileTextOptions read;
  read.format = cell_io::ProfileTextFormat::Columns;
  read.columns.columns = {"x", "z", "label"};
  std::vector<Measured> profiles;
  std::size_t unreadable = 0, few_sphere = 0;
  for (const fs::path& f : files) {
    cell_io::ProfileText t;
    try {
      t = cell_io::readProfileText(f, read);
    } catch (const Error& e) {
      std::cerr << "skipped: " << e.what() << '\n';
      ++unreadable;
      continue;
    }
    Measured p;
    p.path = fs::relative(f, argv[1]).string();
    p.test = p.path.find("test_set") != std::string::npos;
    const std::string stem = f.stem().string();
    // Repeat captures are named N_k or m_N_k (k = 1..5): the group is the folder + "N" or "m_N";
    // test_N and m_N are distinct positions, not captures of one.
    const std::size_t us = stem.rfind('_');
    const std::string base = us == std::string::npos ? "" : stem.substr(0, us);
    if (!base.empty() && std::isdigit(static_cast<unsigned char>(base.back())) && base.rfind("test", 0) != 0 &&
        stem.find_first_not_of("0123456789", us + 1) == std::string::npos)
      p.group = f.parent_path().filename().string() + "/" + base;
    p.split = p.test ? "test" : val.count("/" + fs::relative(f, argv[1]).string()) ? "val" : "train";
    std::vector<Eigen::Vector2d> sphere;
    pcl::PointCloud<pcl::PointXYZI> cloud;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (!std::isfinite(t.x[i]) || !std::isfinite(t.z[i])) continue;
      pcl::PointXYZI q;
      q.x = static_cast<float>(t.x[i]);
      q.y = 0;
      q.z = static_cast<float>(t.z[i]);
      q.intensity = 0;
      cloud.push_back(q);
      if (t.label[i] == 1) sphere.emplace_back(t.x[i], t.z[i]);
    }
    p.points = cloud.size();
    p.sphere_points = sphere.size();
    if (sphere.size() < 10) {
      ++few_sphere;
      continue;
    }
    CircleFitOptions geometric;
    geometric.robust = false;  // the reference: least-squares geometric fit of the labelled arc
    try {
      const CircleFit ref = fitCircle(sphere, geometric);
      p.ref = {ref.circle.x, ref.circle.z};
    } catch (const Error&) {
      ++few_sphere;
      continue;
    }
    residualStats(sphere, p, 0);
    residualStats(whiteNoiseTwin(sphere, static_cast<unsigned>(profiles.size() + 1)), p, 1);
    for (int m = 0; m < kNumMethods; ++m) {
      try {
        if (m == 2) {
          const bench::PlainFit f2 = bench::plainFit(cloud, radius);
          p.center[m] = {f2.fit.circle.x, f2.fit.circle.z};
          p.used[m] = f2.inliers;
        } else {
          ProfileFitOptions o;
          o.method = m == 0 ? ProfileFitMethod::Best : ProfileFitMethod::PaperTukey;
          o.sphere_radius = radius;
          if (m == 0) o.arc_trim = arc_trim;
          const ProfileFitResult r = fitProfile(cloud, o);
          p.center[m] = {r.fit.circle.x, r.fit.circle.z};
          if (m == 0 && end_margin > 0) {
            const CircleFit e = bench::withEndMargin(cloud, r, end_margin);
            p.center[m] = {e.circle.x, e.circle.z};
          }
          p.used[m] = r.used_points;
        }
        p.ok[m] = true;
        p.error[m] = (p.center[m] - p.ref).norm();
      } catch (const DegenerateData&) {
      }
    }
    profiles.push_back(p);
  }

  if (!list_path.empty()) {
    std::ofstream out(list_path);
    out << "path,split,points,sphere_points,best_error,best_used,paper_error,plain_error,plain_used,best_segmentation_error\n";
    for (const Measured& p : profiles)
      out << p.path << ',' << p.split << ',' << p.points << ',' << p.sphere_points << ','
          << (p.ok[0] ? p.error[0] : NAN) << ',' << p.used[0] << ',' << (p.ok[1] ? p.error[1] : NAN) << ','
          << (p.ok[2] ? p.error[2] : NAN) << ',' << p.used[2] << ','
          << (p.ok[0] && p.alone_ok ? (p.center[0] - p.alone_center).norm() : NAN) << '\n';
  }
  std::vector<const Measured*> all, test, val_test, train;
  for (const Measured& p : profiles) {
    all.push_back(&p);
    if (p.split == "train") train.push_back(&p);
    if (p.test) test.push_back(&p);
    if (p.split != "train") val_test.push_back(&p);
  }
  std::printf("%zu CSV files, %zu unreadable, %zu with fewer than 10 sphere points; %zu profiles measured (%zu val, %zu test)\n\n",
              files.size(), unreadable, few_sphere, profiles.size(), val_test.size() - test.size(), test.size());
  std::printf("Centre error (mm) against the geometric fit of the sphere-labelled points (failed fits count as bad)\n\n");
  std::printf("| split | method | profiles | failed | median | p90 | p99 | max | > 0.1 mm |\n|---|---|---|---|---|---|---|---|---|\n");
  for (int m = 0; m < kNumMethods; ++m) statsRow("train", kMethods[m], train, m);
  for (int m = 0; m < kNumMethods; ++m) statsRow("test", kMethods[m], test, m);
  for (int m = 0; m < kNumMethods; ++m) statsRow("val+test", kMethods[m], val_test, m);
  for (int m = 0; m < kNumMethods; ++m) statsRow("all", kMethods[m], all, m);

  // Repeat captures: distance of each capture's centre from its group's mean centre.
  std::printf("\nRepeat-capture scatter (mm): distance of each capture's centre from the mean of its position's captures\n\n");
  std::printf("| method | positions | captures | median | p90 | max |\n|---|---|---|---|---|---|\n");
  std::map<std::string, std::vector<const Measured*>> groups;
  for (const Measured& p : profiles)
    if (!p.group.empty()) groups[p.group].push_back(&p);
  for (int m = -1; m < kNumMethods; ++m) {
    std::vector<double> d;
    std::size_t npos = 0;
    for (const auto& [g, members] : groups) {
      std::vector<Eigen::Vector2d> c;
      for (const Measured* p : members)
        if (m < 0 || p->ok[m]) c.push_back(m < 0 ? p->ref : p->center[m]);
      if (c.size() < 2) continue;
      ++npos;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& v : c) mean += v;
      mean /= static_cast<double>(c.size());
      for (const auto& v : c) d.push_back((v - mean).norm());
    }
    std::printf("| %s | %zu | %zu | %.4f | %.4f | %.4f |\n", m < 0 ? "labelled (reference)" : kMethods[m], npos, d.size(),
                bench::percentile(d, 0.5), bench::percentile(d, 0.9), d.empty() ? NAN : *std::max_element(d.begin(), d.end()));
  }

  // Share of the sphere points entering the final fit (used points / sphere-labelled points).
  std::printf("\nPoints kept: used points of the final fit / sphere-labelled points\n\n");
  std::printf("| split | method | median kept | profiles kept < 2/3 | bad (> 0.1 mm) | bad with kept < 2/3 |\n|---|---|---|---|---|---|\n");
  for (const auto& [split, ps] : {std::make_pair("test", &test), std::make_pair("val+test", &val_test),
                                  std::make_pair("all", &all)}) {
    for (int m = 0; m < kNumMethods; ++m) {
      std::vector<double> kept;
      std::size_t low = 0, bad = 0, bad_low = 0;
      for (const Measured* p : *ps) {
        if (!p->ok[m]) continue;
        const double k = static_cast<double>(p->used[m]) / static_cast<double>(p->sphere_points);
        kept.push_back(k);
        low += k < 2.0 / 3.0;
        if (p->error[m] > kBad) {
          ++bad;
          bad_low += k < 2.0 / 3.0;
        }
      }
      std::printf("| %s | %s | %.3f | %zu | %zu | %zu |\n", split, kMethods[m], bench::percentile(kept, 0.5), low, bad, bad_low);
    }
  }

  // Best's error split in two: which points (segmentation) and how they are weighted (estimator).
  std::printf("\nBest's centre error split (mm): segmentation = |best on the whole profile - best on the\n"
              "sphere-labelled points alone|; estimator = |best on the labelled points - the least-squares reference|\n\n");
  std::printf("| split | part | profiles | median | p90 | p99 | max | > 0.05 mm |\n|---|---|---|---|---|---|---|---|\n");
  for (const auto& [split, ps] : {std::make_pair("train", &train), std::make_pair("test", &test), std::make_pair("all", &all)}) {
    std::vector<double> seg, est;
    for (const Measured* p : *ps) {
      if (!p->alone_ok) continue;
      if (p->ok[0]) seg.push_back((p->center[0] - p->alone_center).norm());
      est.push_back((p->alone_center - p->ref).norm());
    }
    for (const auto& [part, v] : {std::make_pair("segmentation", &seg), std::make_pair("estimator", &est)})
      std::printf("| %s | %s | %zu | %.4f | %.4f | %.4f | %.4f | %zu |\n", split, part, v->size(), bench::percentile(*v, 0.5),
                  bench::percentile(*v, 0.9), bench::percentile(*v, 0.99), v->empty() ? NAN : *std::max_element(v->begin(), v->end()),
                  static_cast<std::size_t>(std::count_if(v->begin(), v->end(), [](double e) { return e > 0.05; })));
  }

  // Are real residuals white, and how often do the end tests (calibrated on white noise) fire?
  std::printf("\nResiduals of Best's circle fit on the sphere-labelled points (inliers, ordered by angle), and of a\n"
              "white-noise twin (same angles, circle and robust sigma, Gaussian radial noise): lag-1 / lag-5\n"
              "correlation of neighbouring residuals; share of profiles whose end-ramp matched filter has\n"
              "max |z| > 3 and > 4 (kRampZ = 4 in profile_fit.cpp) and whose region-mean drift test fires (white-noise\n"
              "statistics, as before issue 10); share of profiles that fitProfile (best) cuts when given the\n"
              "sphere-labelled points alone (no background: every cut is a false alarm), and that fit's centre\n"
              "error against Best's circle fit of the same points (median / p99, mm)\n\n");
  std::printf("| split | residuals | profiles | lag-1 corr. median | lag-1 p10 / p90 | lag-5 median | ramp max|z| > 3 | ramp max|z| > 4 | drift test fires | fitProfile cuts | its error median / p99 |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n");
  residualRow("train", train);
  residualRow("test", test);
  residualRow("all", all);
  return 0;
}
