// SPDX-License-Identifier: BSD-3-Clause
// Real 3D-camera clouds of a sphere, end to end. Reads github.com/lixiny/Handeye-Calibration-ROS
// at commit 5a111b3 from a bare git mirror (never committed; MIRROR as in bench/README.md,
// "Real data"):
//
//   build/bin/realdata_clouds MIRROR -o WORK/lixiny
//
// The converter: WORK/lixiny/cropped (src/handeye_calib_sphere/dataset: pointcloud_000..049.pcd,
// cropped RGB-D clouds) and WORK/lixiny/uncropped (backups/dataset_1129_1642: pointcloud_01..28,
// whole scenes), each a `sensor: cloud` dataset (docs/formats.md, "3D clouds"): dataset.yaml,
// poses.csv and scans/ holding the PCDs byte for byte, in metres as the repository has them
// (units: m), eye-in-hand, convention quaternion. How the setup and the pose direction are
// known: bench/results/realdata.md, "3D-camera clouds".
//
// Then, per set, the honest leave-one-out (each pose left out in turn, solved without it, the
// left-out sphere centre predicted in the base frame: e_k = |T_BE,k T c_k - p|) of
//   - calibrate() (method best, model rigid) on the clouds' centres at the certified radius
//     (fitCloud, as `spherecal calibrate` measures them: the same observations);
//   - the plain floor: PCL's own SampleConsensusModelSphere in RANSAC (band 0.1 R, radius
//     R +- 15 %, as fitCloud's segmentation), unweighted least squares at R on its inliers, and
//     unweighted SE(3) least squares with the sphere centre estimated
//     (bench/accuracy/plain_pipeline.h);
//   - the authors' stored handeye_result.xml (flange <- camera, x y z qx qy qz qw, m), solved
//     by them on all poses (so not held out: a figure in its favour); p for pose k is the mean
//     of T_BE,i T c_i over the other poses, c_i the same centres as best's;
// on the poses all of them keep; and the radius question: the same leave-one-out at
// R = 75 mm and at the median free radius, with each cloud's free-radius centre (what the
// authors' own code feeds its solve), the free radius's spread, and how much of the centre
// shift a radius change causes is not a constant in the camera frame (only that part is
// observable by an eye-in-hand solve; a constant is absorbed by the translation).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_sphere.h>

#include "../accuracy/plain_pipeline.h"
#include "loo_folds.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/io/dataset.h"
#include "spherecal/registration/observation.h"

using namespace spherecal;

namespace {

constexpr const char* kCommit = "5a111b3";
constexpr double kCertifiedRadiusMm = 75.0;  // run_calib.launch sphereModelRadius 0.075 m

struct CloudSet {
  const char* name;
  const char* dir;      // in the repository
  const char* pattern;  // printf pattern of the PCD names
  int first, count;
};
const CloudSet kSets[] = {
    {"cropped", "src/handeye_calib_sphere/dataset", "pointcloud_%03d.pcd", 0, 50},
    {"uncropped", "src/handeye_calib_sphere/backups/dataset_1129_1642", "pointcloud_%02d.pcd", 1, 28},
};

std::string gitShow(const std::string& git_dir, const std::string& path) {
  const std::string cmd = "git --git-dir='" + git_dir + "' show " + kCommit + ":'" + path + "'";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) throw std::runtime_error(cmd + ": cannot run");
  std::string out;
  char buf[1 << 16];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) out.append(buf, n);
  if (::pclose(pipe) != 0) throw std::runtime_error(cmd + ": failed");
  return out;
}

/// The numbers of an OpenCV FileStorage matrix's <data> (rows x 7: x y z qx qy qz qw, m).
std::vector<std::vector<double>> poseRows(const std::string& xml, const std::string& what) {
  const std::size_t a = xml.find("<data>"), b = xml.find("</data>");
  if (a == std::string::npos || b == std::string::npos) throw std::runtime_error(what + ": no <data>");
  std::istringstream in(xml.substr(a + 6, b - a - 6));
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  if (v.size() % 7) throw std::runtime_error(what + ": " + std::to_string(v.size()) + " numbers, not rows of 7");
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 0; i < v.size(); i += 7) rows.emplace_back(v.begin() + i, v.begin() + i + 7);
  return rows;
}

/// x y z qx qy qz qw in metres -> isometry in mm (the tf convention: the child in the parent).
Eigen::Isometry3d tfPose(const std::vector<double>& r) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(r[6], r[3], r[4], r[5]).normalized().toRotationMatrix();
  T.translation() = 1000.0 * Eigen::Vector3d(r[0], r[1], r[2]);
  return T;
}

/// Writes DIR/NAME/{dataset.yaml, poses.csv, scans/*.pcd}; returns the manifest path.
std::filesystem::path convert(const std::string& git_dir, const CloudSet& set, const std::filesystem::path& root) {
  const std::string dir = set.dir;
  const auto rows = poseRows(gitShow(git_dir, dir + "/robot_pose.xml"), dir + "/robot_pose.xml");
  if (static_cast<int>(rows.size()) != set.count)
    throw std::runtime_error(dir + "/robot_pose.xml: " + std::to_string(rows.size()) + " poses, expected " +
                             std::to_string(set.count));
  const std::filesystem::path out = root / set.name;
  std::filesystem::create_directories(out / "scans");
  Dataset ds;
  ds.setup = Setup::EyeInHand;
  ds.units = "m";
  ds.unit_scale = 1000.0;
  ds.sphere_radius = kCertifiedRadiusMm;
  ds.sensor = SensorKind::Cloud;
  ds.convention = PoseConvention::Quaternion;
  for (int k = 0; k < set.count; ++k) {
    char name[64];
    std::snprintf(name, sizeof name, set.pattern, set.first + k);
    const std::string pcd = gitShow(git_dir, dir + "/" + name);
    std::ofstream(out / "scans" / name, std::ios::binary) << pcd;
    DatasetSample s;
    s.scan = std::string("scans/") + name;
    s.T_BE = tfPose(rows[static_cast<std::size_t>(k)]);
    ds.samples.push_back(s);
  }
  const std::filesystem::path manifest = out / "dataset.yaml";
  ds.manifest_path = manifest;
  writeDatasetFiles(ds, manifest, "poses.csv");
  return manifest;
}

/// The plain floor's centre: PCL's sphere model in RANSAC, then least squares at R.
std::optional<Eigen::Vector3d> plainCentre(const pcl::PointCloud<pcl::PointXYZI>& cloud, double R) {
  pcl::PointCloud<pcl::PointXYZI>::Ptr c(new pcl::PointCloud<pcl::PointXYZI>(cloud));
  pcl::SampleConsensusModelSphere<pcl::PointXYZI>::Ptr model(new pcl::SampleConsensusModelSphere<pcl::PointXYZI>(c));
  model->setRadiusLimits(0.85 * R, 1.15 * R);
  pcl::RandomSampleConsensus<pcl::PointXYZI> ransac(model);
  ransac.setDistanceThreshold(0.1 * R);
  ransac.setMaxIterations(5000);
  if (!ransac.computeModel()) return std::nullopt;
  pcl::Indices in;
  ransac.getInliers(in);
  std::vector<Eigen::Vector3d> pts;
  for (const auto i : in) pts.emplace_back((*c)[static_cast<std::size_t>(i)].getVector3fMap().cast<double>());
  if (pts.size() < 30) return std::nullopt;
  SphereFitOptions o;
  o.fixed_radius = R;
  o.robust = false;
  try {
    return fitSphere(pts, fitSphereAlgebraic(pts), o).sphere.center;
  } catch (const Error&) {
    return std::nullopt;
  }
}

struct Cloud {
  std::string scan;
  Eigen::Isometry3d T_BE;
  std::map<double, ProfileMeasurement> at;  // by radius (mm)
  std::optional<Eigen::Vector3d> plain;
};

/// A centres-only dataset of the clouds' centres `centre(i)` (with covariance), rows `use`.
template <class F>
Dataset centresDataset(const std::vector<Cloud>& clouds, const std::vector<std::size_t>& use, F centre) {
  Dataset ds;
  ds.setup = Setup::EyeInHand;
  ds.sphere_radius = kCertifiedRadiusMm;
  ds.sensor = SensorKind::Cloud;
  ds.centres_only = true;
  for (std::size_t i : use) {
    DatasetSample s;
    s.scan = clouds[i].scan;
    s.T_BE = clouds[i].T_BE;
    const auto [c, cov] = centre(clouds[i]);
    s.centre = c;
    s.centre_covariance = cov;
    s.centre_covariance_given = true;
    ds.samples.push_back(s);
  }
  return ds;
}

/// A fixed flange <- camera transform judged by the same held-out measure: p for pose k is the
/// mean of the other poses' predicted centres.
std::vector<double> looFixed(const Eigen::Isometry3d& T_EC, const std::vector<Eigen::Isometry3d>& T_BE,
                             const std::vector<Eigen::Vector3d>& c) {
  std::vector<Eigen::Vector3d> q;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < c.size(); ++i) q.push_back(T_BE[i] * (T_EC * c[i])), sum += q.back();
  std::vector<double> e;
  const double m = static_cast<double>(c.size()) - 1;
  for (std::size_t k = 0; k < c.size(); ++k) e.push_back((q[k] - (sum - q[k]) / m).norm());
  return e;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? NAN : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// A table row; with `ref` also the paired difference to it (mean of e - ref over the folds,
/// its standard error, and on how many folds e is lower).
void row(const char* name, const std::vector<double>& e, const std::vector<double>* ref = nullptr) {
  double mean = 0, mx = 0;
  for (double x : e) mean += x / static_cast<double>(e.size()), mx = std::max(mx, x);
  std::printf("| %s | %zu | %.2f | %.2f | %.2f |", name, e.size(), mean, median(e), mx);
  if (ref && ref->size() == e.size()) {
    const double n = static_cast<double>(e.size());
    double d = 0, d2 = 0;
    int lower = 0;
    for (std::size_t k = 0; k < e.size(); ++k) d += (e[k] - (*ref)[k]) / n, lower += e[k] < (*ref)[k];
    for (std::size_t k = 0; k < e.size(); ++k) d2 += std::pow(e[k] - (*ref)[k] - d, 2) / (n - 1);
    std::printf(" %+.2f +- %.2f (%d of %zu lower) |", d, std::sqrt(d2 / n), lower, e.size());
  } else {
    std::printf(" |");
  }
  std::printf("\n");
}

void evaluate(const std::string& git_dir, const CloudSet& set, const std::filesystem::path& manifest) {
  const Dataset ds = loadDataset(manifest);
  std::printf("\n## %s: %zu clouds (%s)\n\n", set.name, ds.samples.size(), manifest.string().c_str());
  // Pass 1 at the certified radius: the free radii and why clouds are refused.
  std::vector<Cloud> clouds;
  std::vector<ScanProfile> scans;
  std::vector<double> free_r;
  for (const DatasetSample& s : ds.samples) {
    scans.push_back(loadScan(s.scan_path, ds.unit_scale, SensorKind::Cloud));
    Cloud c;
    c.scan = s.scan;
    c.T_BE = s.T_BE;
    ProfileMeasurement m = measureCloudScan(scans.back(), kCertifiedRadiusMm, s.T_BE);
    if (!m.ok) std::printf("- %s refused: %s\n", s.scan.c_str(), m.reason.c_str());
    if (m.ok) free_r.push_back(m.cloud->free.sphere.r);
    if (m.ok) std::fprintf(stderr, "%s %s\n", s.scan.c_str(), m.cloud->summary().c_str());
    c.at.emplace(kCertifiedRadiusMm, std::move(m));
    c.plain = plainCentre(*scans.back().cloud, kCertifiedRadiusMm);
    clouds.push_back(std::move(c));
  }
  std::vector<double> dev;
  const double r_med = median(free_r);
  for (double r : free_r) dev.push_back(std::abs(r - r_med));
  std::printf("\nfitCloud keeps %zu of %zu; free radius median %.2f mm, 1.4826 MAD %.2f mm, range %.2f-%.2f mm\n",
              free_r.size(), clouds.size(), r_med, 1.4826 * median(dev),
              *std::min_element(free_r.begin(), free_r.end()), *std::max_element(free_r.begin(), free_r.end()));
  // The free radius against the range (the centre's distance from the camera): least squares.
  {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
    for (const Cloud& c : clouds) {
      const ProfileMeasurement& m = c.at.at(kCertifiedRadiusMm);
      if (!m.ok) continue;
      const double x = m.cloud->fit.sphere.center.norm(), y = m.cloud->free.sphere.r;
      sx += x, sy += y, sxx += x * x, sxy += x * y, n += 1;
    }
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    std::printf("free radius against range (%.0f-mm mean range): %+.2f mm per 100 mm\n", sx / n, 100 * slope);
  }
  const double r_alt = std::round(r_med * 10) / 10;
  for (std::size_t i = 0; i < clouds.size(); ++i)
    if (clouds[i].at.at(kCertifiedRadiusMm).ok)
      clouds[i].at.emplace(r_alt, measureCloudScan(scans[i], r_alt, clouds[i].T_BE));

  std::vector<std::size_t> use;
  int plain_lost = 0;
  for (std::size_t i = 0; i < clouds.size(); ++i) {
    const bool ok = clouds[i].at.at(kCertifiedRadiusMm).ok && clouds[i].at.at(r_alt).ok;
    plain_lost += ok && !clouds[i].plain;
    if (ok && clouds[i].plain) use.push_back(i);
  }
  std::printf("poses every solve below keeps: %zu (the plain RANSAC found no sphere in %d of fitCloud's)\n",
              use.size(), plain_lost);
  auto atR = [](double R) {
    return [R](const Cloud& c) {
      const ProfileMeasurement& m = c.at.at(R);
      return std::pair<Eigen::Vector3d, Eigen::Matrix3d>{m.cloud->fit.sphere.center,
                                                         m.cloud->fit.covariance.topLeftCorner<3, 3>()};
    };
  };
  auto freeCentre = [](const Cloud& c) {
    const ProfileMeasurement& m = c.at.at(kCertifiedRadiusMm);
    return std::pair<Eigen::Vector3d, Eigen::Matrix3d>{m.cloud->free.sphere.center,
                                                       m.cloud->free.covariance.topLeftCorner<3, 3>()};
  };
  std::vector<Eigen::Isometry3d> T_BE;
  std::vector<Eigen::Vector3d> c_best, c_free;
  for (std::size_t i : use) {
    T_BE.push_back(clouds[i].T_BE);
    c_best.push_back(atR(kCertifiedRadiusMm)(clouds[i]).first);
    c_free.push_back(freeCentre(clouds[i]).first);
  }
  const auto authors = poseRows(gitShow(git_dir, std::string(set.dir) + "/handeye_result.xml"), "handeye_result.xml");
  const Eigen::Isometry3d T_EC = tfPose(authors.at(0));

  const Dataset at75 = centresDataset(clouds, use, atR(kCertifiedRadiusMm));
  CalibrationOptions full;  // calibrate's own choice and leave-one-out, as the CLI runs it
  full.check_plausibility = false;
  const CalibrationResult res = calibrate(at75, full);
  std::printf("calibrate (best, models by leave-one-out): chosen %s, LOO mean %.2f max %.2f mm;", res.model.c_str(),
              res.loo_mean.value_or(NAN), res.loo_max.value_or(NAN));
  for (const ModelScore& m : res.models) std::printf(" %s %.2f", m.name.c_str(), m.loo_mean);
  std::printf("\n\nHonest leave-one-out (mm):\n\n| solve | poses | mean | median | max | paired vs the first row |\n"
              "|---|---|---|---|---|---|\n");
  const std::vector<double> ref = bench::looCalibrateRigid(at75);
  row("calibrate best, rigid, R 75 mm", ref);
  row("plain: PCL RANSAC + LS sphere at R, SE(3) LS", bench::looPlainEyeInHand(centresDataset(clouds, use, [](const Cloud& c) {
        return std::pair<Eigen::Vector3d, Eigen::Matrix3d>{*c.plain, Eigen::Matrix3d::Zero()};
      })), &ref);
  row("authors' handeye_result.xml, best's centres (in-sample T)", looFixed(T_EC, T_BE, c_best), &ref);
  row("authors' handeye_result.xml, free-radius centres (in-sample T)", looFixed(T_EC, T_BE, c_free), &ref);
  char label[96];
  std::snprintf(label, sizeof label, "calibrate best, rigid, R %.1f mm (median free)", r_alt);
  row(label, bench::looCalibrateRigid(centresDataset(clouds, use, atR(r_alt))), &ref);
  row("calibrate best, rigid, each cloud's free-radius centre", bench::looCalibrateRigid(centresDataset(clouds, use, freeCentre)), &ref);
  // Observability of R: the shift of each centre between the two radii, in the camera frame.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> shift;
  for (std::size_t i : use) shift.push_back(atR(r_alt)(clouds[i]).first - atR(kCertifiedRadiusMm)(clouds[i]).first);
  for (const Eigen::Vector3d& s : shift) mean += s / static_cast<double>(shift.size());
  double var = 0;
  for (const Eigen::Vector3d& s : shift) var += (s - mean).squaredNorm() / static_cast<double>(shift.size());
  std::printf("\nR %.1f -> %.1f mm moves the centres by %.2f mm on average (camera frame [%.2f, %.2f, %.2f]); "
              "the part that is not one constant (rms about the mean) is %.3f mm\n",
              kCertifiedRadiusMm, r_alt, mean.norm(), mean.x(), mean.y(), mean.z(), std::sqrt(var));
  // The same from the fits' d centre / d R at 75 mm (first order).
  Eigen::Vector3d pmean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> pred;
  for (std::size_t i : use)
    pred.push_back(clouds[i].at.at(kCertifiedRadiusMm).cloud->fit.center_radius_derivative * (r_alt - kCertifiedRadiusMm));
  for (const Eigen::Vector3d& s : pred) pmean += s / static_cast<double>(pred.size());
  double pvar = 0, miss = 0;
  for (std::size_t k = 0; k < pred.size(); ++k)
    pvar += (pred[k] - pmean).squaredNorm() / static_cast<double>(pred.size()),
        miss = std::max(miss, (pred[k] - shift[k]).norm());
  std::printf("predicted by each fit's d centre / d R: [%.2f, %.2f, %.2f] on average, %.3f mm rms varying; "
              "largest miss of a refit %.3f mm\n",
              pmean.x(), pmean.y(), pmean.z(), std::sqrt(pvar), miss);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 || std::string(argv[2]) != "-o") {
    std::cerr << "usage: realdata_clouds MIRROR -o DIR\n";
    return 2;
  }
  std::string git_dir = argv[1];
  if (!std::filesystem::exists(std::filesystem::path(git_dir) / "HEAD") &&
      std::filesystem::exists(std::filesystem::path(git_dir) / "repo" / "HEAD"))
    git_dir += "/repo";
  try {
    for (const CloudSet& set : kSets) {
      const std::filesystem::path manifest = convert(git_dir, set, argv[3]);
      std::printf("wrote %s (%d clouds, eye-in-hand, units m)\n", manifest.string().c_str(), set.count);
      evaluate(git_dir, set, manifest);
    }
  } catch (const std::exception& e) {
    std::cerr << e.what() << '\n';
    return 1;
  }
  return 0;
}
