// SPDX-License-Identifier: BSD-3-Clause
// The calibrate path made of public pieces: an embedder who composes them by hand
// gets calibrate()'s centres and transform; the section band (RadiusBand) on that path.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "spherecal/calibration/calibrate.h"
#include "spherecal/calibration/measure.h"
#include "spherecal/error.h"
#include "spherecal/filters/radius_band.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/profile.h"
#include "spherecal/io/result.h"
#include "spherecal/registration/hand_eye_models.h"
#include "spherecal/registration/observation.h"
#include "support/temp_dir.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

const fs::path kSample = fs::path(SPHERECAL_SOURCE_DIR) / "samples/paper-eye-to-hand/dataset.yaml";

/// The sample's manifest with one more line, in a scratch copy next to the sample's files.
fs::path manifestWith(const test::TempDir& dir, const std::string& extra) {
  std::ifstream in(kSample);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const fs::path sample_dir = kSample.parent_path();
  // Relative paths of the sample resolve against the copy's folder: point them back.
  const fs::path out = dir / "dataset.yaml";
  fs::create_directories(dir.path());
  fs::copy(sample_dir / "poses.csv", dir / "poses.csv");
  fs::create_directory_symlink(sample_dir / "scans", dir / "scans");
  std::ofstream(out) << text << extra << "\n";
  return out;
}

/// By hand, as an embedder would: every profile through loadProfile, fitProfile (best),
/// sectionToSphereCenter and makeObservation, then the model solve: the same centres and
/// transform as calibrate(), bit for bit.
TEST(EmbedderPipeline, HandComposedCalibrationEqualsCalibrate) {
  const Dataset ds = loadDataset(kSample);
  const CalibrationResult lib = calibrate(ds, {});
  AlignedVector<HandEyeObservation> obs;
  std::vector<std::size_t> row;
  for (std::size_t i = 0; i < ds.samples.size(); ++i) {
    const DatasetSample& s = ds.samples[i];
    if (s.role != Role::Calibrate) continue;
    const Profile p = loadProfile(s.scan_path, ds.unit_scale);
    ProfileFitOptions fo;
    fo.sphere_radius = ds.sphere_radius;
    ProfileFitResult fit;
    SectionCenter section;
    try {
      fit = fitProfile(*p.cloud, fo);
      section = sectionToSphereCenter(fit.fit, ds.sphere_radius, Side::Plus);
    } catch (const DegenerateData&) {
      continue;  // a rejected profile: calibrate() reports it, the solver never sees it
    }
    const HandEyeObservation o = makeObservation(fit.fit, section, ds.sphere_radius, s.T_BE, s.side);
    ASSERT_TRUE(observationDefect(o).empty());
    obs.push_back(o);
    row.push_back(i);
  }
  ASSERT_GE(obs.size(), 10u);
  HandEyeOptions ho;
  ho.setup = ds.setup;
  ho.sphere_center = ds.sphere_center;
  const HandEyeModelSolution sol = solveHandEyeModels(obs, ho);
  EXPECT_EQ(sol.solution.transform.matrix(), lib.transform.matrix());
  EXPECT_EQ(sol.solution.transform.kind(), lib.transform.kind());
  EXPECT_EQ(sol.solution.sphere_center, lib.sphere_center);
  for (std::size_t k = 0; k < row.size(); ++k) {
    const SampleResult& s = lib.samples[row[k]];
    EXPECT_EQ(centerWithSide(obs[k], sol.solution.sides[k]), s.center_scanner) << s.scan;
    EXPECT_EQ(sol.solution.residuals[k], s.residual) << s.scan;
  }
}

/// The dataset's facts reach the fit and the solver from the Dataset: handEyeOptionsFor and
/// profileFitOptionsFor take setup, sphere centre, radius and the head's bow from it and the
/// settings from the options, and the embedder's pipeline above is what calibrate() runs.
TEST(OptionsAndFacts, TheDatasetOwnsTheFactsAndTheOptionsTheSettings) {
  Dataset ds = loadDataset(kSample);
  ds.setup = Setup::EyeInHand;
  ds.sphere_center = Eigen::Vector3d(1, 2, 3);
  ds.scanner = Dataset::ScannerSpec{};
  ds.scanner->bow_mm = 0.02;
  ds.scanner->fov_x_mm = 100;
  CalibrationOptions o;
  o.method = HandEyeMethod::Paper;
  o.leave_one_out = false;
  o.hand_eye.robot_sigma = 0.25;
  o.hand_eye.bow_curvature_sd = 1e-7;
  o.profile_fit.final_tuning = 6;
  const HandEyeOptions h = handEyeOptionsFor(ds, o);
  EXPECT_EQ(h.setup, Setup::EyeInHand);
  EXPECT_EQ(*h.sphere_center, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(h.method, HandEyeMethod::Paper);
  EXPECT_FALSE(h.leave_one_out);
  EXPECT_EQ(h.robot_sigma, 0.25);
  EXPECT_EQ(h.bow_curvature_sd, 0.02 / (50.0 * 50.0));  // the manifest's, larger than the setting
  const ProfileFitOptions f = profileFitOptionsFor(ds, o);
  EXPECT_EQ(f.method, ProfileFitMethod::PaperTukey);
  EXPECT_EQ(f.sphere_radius, ds.sphere_radius);
  EXPECT_EQ(f.final_tuning, 6);
  EXPECT_EQ(profileFitOptionsFor(ds, o, HandEyeMethod::Best).method, ProfileFitMethod::Best);
}

/// A setting that the chosen method's fit refuses is refused once, up front, by the options'
/// validator (before: it passed there and failed at the first profile).
TEST(OptionsAndFacts, ASettingTheMethodsFitRefusesIsRefusedBeforeAnyProfile) {
  CalibrationOptions o;
  o.profile_fit.arc_trim = ArcTrimOptions{};
  EXPECT_NO_THROW(validateCalibrationOptions(o));
  o.method = HandEyeMethod::Paper;
  try {
    validateCalibrationOptions(o);
    FAIL() << "arc_trim with method paper was accepted";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.field(), "arc_trim");
  }
}

TEST(SectionBand, EveryRowCarriesRoverRAndInBandAndTheResultTheBand) {
  const Dataset ds = loadDataset(kSample);
  EXPECT_FALSE(ds.section_band_given);
  const CalibrationResult r = calibrate(ds, {});
  ASSERT_TRUE(r.section_band);
  EXPECT_DOUBLE_EQ((*r.section_band)(0), kPaperSectionBandLow);
  EXPECT_DOUBLE_EQ((*r.section_band)(1), kPaperSectionBandHigh);
  RadiusBand<pcl::PointXYZI> band;
  band.setSphereRadius(ds.sphere_radius);
  band.setBand(kPaperSectionBandLow, kPaperSectionBandHigh, true);
  int outside = 0;
  for (const SampleResult& s : r.samples) {
    if (!std::isfinite(s.section_radius)) continue;
    ASSERT_TRUE(s.r_over_R && s.in_band) << s.scan;
    EXPECT_DOUBLE_EQ(*s.r_over_R, s.section_radius / ds.sphere_radius);
    EXPECT_EQ(*s.in_band, band.contains(s.section_radius));
    outside += s.role == Role::Calibrate && !*s.in_band;
  }
  ASSERT_GT(outside, 0) << "the sample must have calibrate sections outside the paper's band";
  // best keeps them (covariance weight) and says so.
  bool noted = false;
  for (const std::string& n : r.notes) noted |= n.find("kept with their covariance weight") != std::string::npos;
  EXPECT_TRUE(noted);
  // The band round-trips through the result file.
  test::TempDir dir;
  writeResult(r, dir / "r.yaml");
  const CalibrationResult back = readResult(dir / "r.yaml");
  ASSERT_TRUE(back.section_band);
  EXPECT_EQ(*back.section_band, *r.section_band);
  EXPECT_EQ(back.samples[0].in_band, r.samples[0].in_band);
}

TEST(SectionBand, PaperUsesOnlyCalibrateSamplesInsideTheBand) {
  const Dataset ds = loadDataset(kSample);
  CalibrationOptions o;
  o.method = HandEyeMethod::Paper;
  const CalibrationResult r = calibrate(ds, o);
  int dropped = 0, used = 0;
  for (const SampleResult& s : r.samples) {
    if (s.role != Role::Calibrate || !s.in_band) continue;
    if (!*s.in_band) {
      EXPECT_FALSE(s.used) << s.scan;
      EXPECT_NE(s.reason.find("outside the section band"), std::string::npos) << s.reason;
      EXPECT_TRUE(std::isfinite(s.residual)) << "a dropped sample is still evaluated";
      ++dropped;
    } else {
      used += s.used;
    }
  }
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(r.calibrate.count, static_cast<std::size_t>(used));
}

TEST(SectionBand, PaperRefusesTooFewInBandSamplesForItsAffineAndNamesTheFix) {
  // The sample has 10 calibrate sections in [0.8667, 1] R, exactly what the affine
  // with the sphere centre estimated (15 unknowns) needs; a narrower band leaves fewer, and
  // paper then refuses (it returned 0.3-31 mm true error with exit 0) where best calibrates.
  test::TempDir dir;
  const Dataset ds = loadDataset(manifestWith(dir, "section_band: [0.97, 1]"));
  CalibrationOptions o;
  o.method = HandEyeMethod::Paper;
  try {
    calibrate(ds, o);
    ADD_FAILURE() << "paper calibrated with too few in-band samples";
  } catch (const DegenerateData& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("needs at least 10"), std::string::npos) << what;
    EXPECT_NE(what.find("section_band"), std::string::npos) << what;
    EXPECT_NE(what.find("spherecal plan"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(calibrate(ds, {}));  // best uses every sample
  // The default band: enough samples, calibrated.
  EXPECT_NO_THROW(calibrate(loadDataset(kSample), o));
}

TEST(SectionBand, ManifestKeySetsTheBandAndBadValuesAreRefusedByKey) {
  test::TempDir dir;
  const Dataset wide = loadDataset(manifestWith(dir, "section_band: [0.0, 1.2]"));
  EXPECT_TRUE(wide.section_band_given);
  CalibrationOptions o;
  o.method = HandEyeMethod::Paper;
  const CalibrationResult r = calibrate(wide, o);
  for (const SampleResult& s : r.samples)
    if (s.in_band) {
      EXPECT_TRUE(*s.in_band) << s.scan;
    }
  for (const std::string bad : {"section_band: [0.9, 0.5]", "section_band: [a, 1]", "section_band: 0.5",
                                "section_band: [0.1, 0.5, 0.9]", "section_band: [-0.1, 1]"}) {
    test::TempDir d;
    try {
      loadDataset(manifestWith(d, bad));
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("section_band"), std::string::npos) << e.what();
    }
  }
}

// A scan with no finite point, or too few for a circle, is a rejected sample with
// its reason, as a failed fit is; the calibration goes on with the rest.
TEST(UnusableScan, EmptyOrTinyProfileIsMeasuredAsRejectedWithItsReason) {
  ProfileFitOptions fo;
  fo.sphere_radius = 15;
  pcl::PointCloud<pcl::PointXYZI> cloud;
  const ProfileMeasurement none = measureProfile(cloud, fo);
  EXPECT_FALSE(none.ok);
  EXPECT_EQ(none.reason, "no finite point");
  for (int n = 1; n <= 2; ++n) {
    SCOPED_TRACE(n);
    pcl::PointXYZI p;
    p.x = static_cast<float>(n);
    p.y = 0;
    p.z = 80;
    cloud.push_back(p);
    const ProfileMeasurement few = measureProfile(cloud, fo);
    EXPECT_FALSE(few.ok);
    EXPECT_NE(few.reason.find("too few points for a circle: " + std::to_string(n) + " finite point"),
              std::string::npos)
        << few.reason;
    EXPECT_FALSE(std::isfinite(few.section_radius));
  }
}

TEST(UnusableScan, AllNanScanIsARejectedSampleAndTooManyStillRefuse) {
  const Dataset ds = loadDataset(kSample);
  // From files: one calibrate scan replaced by an all-NaN PCD (a profiler's missed trigger).
  test::TempDir dir;
  const fs::path manifest = manifestWith(dir, "");
  fs::remove(dir / "scans");
  fs::create_directory_symlink(kSample.parent_path() / "scans", dir / "orig");
  fs::create_directory(dir / "scans");
  std::size_t blank = ds.samples.size();
  for (std::size_t i = 0; i < ds.samples.size(); ++i) {
    const fs::path name = fs::path(ds.samples[i].scan).filename();
    if (blank == ds.samples.size() && ds.samples[i].role == Role::Calibrate) {
      blank = i;
      pcl::PointCloud<pcl::PointXYZ> nans;
      const float nan = std::numeric_limits<float>::quiet_NaN();
      for (int k = 0; k < 800; ++k) nans.push_back(pcl::PointXYZ(nan, nan, nan));
      nans.is_dense = false;
      writeProfile(nans, dir / "scans" / name, PcdEncoding::Binary);
    } else {
      fs::create_symlink(dir / "orig" / name, dir / "scans" / name);
    }
  }
  ASSERT_LT(blank, ds.samples.size());
  CalibrationOptions o;
  o.leave_one_out = false;
  const Dataset with_blank = loadDataset(manifest);
  const CalibrationResult r = calibrate(with_blank, o);
  const SampleResult& s = r.samples.at(blank);
  EXPECT_FALSE(s.used);
  EXPECT_EQ(s.weight, 0);
  EXPECT_EQ(s.reason, "no finite point (800 points in the file, all NaN or inf)");
  EXPECT_FALSE(std::isfinite(s.section_radius));
  const CalibrationResult full = calibrate(ds, o);
  EXPECT_EQ(r.calibrate.count + 1, full.calibrate.count);
  // verify reports it the same way.
  const CalibrationResult v = verifyCalibration(full, with_blank, o);
  EXPECT_FALSE(v.samples.at(blank).used);
  EXPECT_EQ(v.samples.at(blank).reason, s.reason);
  EXPECT_EQ(v.verify->count + 1, verifyCalibration(full, ds, o).verify->count);

  // From memory: every calibrate profile but three empty: too few samples remain.
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> clouds;
  int kept = 0;
  for (const DatasetSample& d : ds.samples) {
    const bool keep = d.role == Role::Calibrate && kept < 3;
    kept += keep;
    clouds.push_back(keep ? loadProfile(d.scan_path, ds.unit_scale).cloud
                          : pcl::make_shared<pcl::PointCloud<pcl::PointXYZI>>());
  }
  EXPECT_THROW(calibrate(ds, [&](std::size_t i) { return clouds[i]; }, o), DegenerateData);
}

// README ("Embedding"): calls on different data are safe from several threads. Four threads
// measure every sample scan (each thread all of them, in its own order) and three calibrate
// the bundled sample at once; each gives the serial bits.
// CalibrationOptions::jobs measures the scans on several threads: the same result as one after
// another, the progress called once per scan by one thread at a time, and an unreadable scan
// reported as the first such (a depth camera's 30 clouds: 34.2 s -> 18.5 s on 2 cores).
TEST(CalibrationPipeline, MeasuringOnThreadsGivesTheSerialResult) {
  const Dataset ds = loadDataset(kSample);
  CalibrationOptions one;
  const std::string serial = resultToYaml(calibrate(ds, one));
  CalibrationOptions many;
  many.jobs = 3;
  std::vector<std::size_t> started;
  int inside = 0, overlap = 0;
  many.progress = [&](std::size_t i, std::size_t n, const std::string&) {
    overlap += ++inside > 1;
    started.push_back(i);
    EXPECT_EQ(n, ds.samples.size());
    --inside;
  };
  EXPECT_EQ(resultToYaml(calibrate(ds, many)), serial);
  EXPECT_EQ(overlap, 0);
  std::sort(started.begin(), started.end());
  ASSERT_EQ(started.size(), ds.samples.size());
  for (std::size_t i = 0; i < started.size(); ++i) EXPECT_EQ(started[i], i);
  test::TempDir tmp;
  fs::copy(fs::path(kSample).parent_path(), tmp / "ds", fs::copy_options::recursive);
  fs::remove(tmp / "ds" / "scans" / "011.pcd");
  fs::remove(tmp / "ds" / "scans" / "025.pcd");
  const Dataset broken = loadDataset(tmp / "ds" / "dataset.yaml");
  for (unsigned jobs : {1u, 3u}) {
    CalibrationOptions o;
    o.jobs = jobs;
    try {
      calibrate(broken, o);
      ADD_FAILURE() << "no throw";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("011.pcd"), std::string::npos) << jobs << ": " << e.what();
    }
  }
}

TEST(CalibrationPipeline, ConcurrentCallsGiveTheSerialResults) {
  const Dataset ds = loadDataset(kSample);
  const ProfileFitOptions fit = profileFitOptionsFor(ds, CalibrationOptions{});
  const auto circle = [&fit](const pcl::PointCloud<pcl::PointXYZI>& c) {
    const Circle k = measureProfile(c, fit).fit.fit.circle;
    return Eigen::Vector3d(k.x, k.z, k.r);
  };
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> clouds;
  for (const DatasetSample& s : ds.samples) clouds.push_back(loadProfile(s.scan_path).cloud);
  std::vector<Eigen::Vector3d> serial;
  for (const auto& c : clouds) serial.push_back(circle(*c));
  const std::string serial_yaml = resultToYaml(calibrate(ds, {}));
  std::vector<std::vector<Eigen::Vector3d>> got(4, std::vector<Eigen::Vector3d>(clouds.size()));
  std::vector<std::string> yaml(3);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < got.size(); ++t)
    threads.emplace_back([&, t] {
      for (std::size_t k = 0; k < clouds.size(); ++k) {
        const std::size_t i = (k + 7 * t) % clouds.size();  // each thread starts elsewhere
        got[t][i] = circle(*clouds[i]);
      }
    });
  for (std::size_t t = 0; t < yaml.size(); ++t) threads.emplace_back([&, t] { yaml[t] = resultToYaml(calibrate(ds, {})); });
  for (std::thread& th : threads) th.join();
  for (const auto& g : got)
    for (std::size_t i = 0; i < clouds.size(); ++i) EXPECT_EQ(g[i], serial[i]) << ds.samples[i].scan;
  for (const std::string& y : yaml) EXPECT_EQ(y, serial_yaml);
}

}  // namespace
}  // namespace spherecal
