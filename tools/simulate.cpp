// SPDX-License-Identifier: BSD-3-Clause
// `spherecal simulate --preset NAME --seed N -o DIR`: a dataset with ground truth.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>
#include <memory>
#include <vector>

#include "command.h"
#include "spherecal/calibration/calibrate.h"
#include "spherecal/error.h"
#include "spherecal/io/dataset.h"
#include "spherecal/sim/simulator.h"

namespace spherecal::cli {
namespace {

struct SimulateArgs {
  std::string preset = "paper", output, convention = "quaternion", encoding = "binary", units = "mm";
  std::uint64_t seed = 1;
  int n_calibrate = -1, n_verify = -1;
  bool force = false, given_center = false, quiet = false, centres = false;
  std::vector<double> receiver;  ///< --receiver Y,Z (frame S, mm); empty: the preset's
  std::string sensor;            ///< --sensor profile|cloud; empty: the preset's
  std::vector<int> resolution;   ///< --resolution W,H (depth camera); empty: the preset's
  std::vector<double> fov, range_noise;  ///< --fov X,Y (deg), --range-noise A,B (mm, mm/m^2)
};

/// With --force: the scans an earlier run wrote into DIR/scans (simulate's names, NNN.pcd)
/// that this run's manifest does not list (it wrote fewer samples, or measured centres), so
/// that DIR holds one dataset, not this one and the rest of another. Other files are left.
std::size_t removeStaleScans(const std::filesystem::path& dir, const Dataset& written, bool centres) {
  std::set<std::string> listed;
  if (!centres)
    for (const DatasetSample& s : written.samples) listed.insert(std::filesystem::path(s.scan).lexically_normal().string());
  std::error_code ec;
  const std::filesystem::path scans = dir / "scans";
  if (!std::filesystem::is_directory(scans, ec)) return 0;
  std::vector<std::filesystem::path> stale;
  for (const std::filesystem::directory_entry& e : std::filesystem::directory_iterator(scans, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() < 7 || name.compare(name.size() - 4, 4, ".pcd") != 0) continue;
    bool digits = true;
    for (std::size_t k = 0; k + 4 < name.size(); ++k) digits &= std::isdigit(static_cast<unsigned char>(name[k])) != 0;
    if (!digits || !e.is_regular_file(ec)) continue;
    if (!listed.count((std::filesystem::path("scans") / name).string())) stale.push_back(e.path());
  }
  if (ec) throw IoError(scans.string() + ": cannot list: " + ec.message());
  for (const std::filesystem::path& p : stale)
    if (!std::filesystem::remove(p, ec) && ec) throw IoError(p.string() + ": cannot remove a scan of an earlier run: " + ec.message());
  return stale.size();
}

/// The preset for --preset / --sensor: --sensor cloud alone is the depth-camera preset; a
/// sensor that is not the preset's is refused (a line-laser cell has no camera, and back).
SimConfig presetFor(const SimulateArgs& args, bool preset_given) {
  if (!args.sensor.empty()) parseSensorKind(args.sensor, "--sensor");
  const bool cloud_wanted = args.sensor == "cloud";
  SimConfig cfg = simPreset(cloud_wanted && !preset_given ? std::string("depth-camera") : args.preset);
  if (!args.sensor.empty() && (cfg.sensor == SensorKind::Cloud) != cloud_wanted)
    throw InvalidInput("--sensor " + args.sensor + ": preset " + cfg.preset + " is a " +
                       (cfg.sensor == SensorKind::Cloud ? "depth-camera" : "line-laser") + " cell");
  const bool cloud = cfg.sensor == SensorKind::Cloud;
  const char* camera_option = !args.resolution.empty() ? "--resolution"
                              : !args.fov.empty()      ? "--fov"
                              : !args.range_noise.empty() ? "--range-noise" : nullptr;
  if (!cloud && camera_option)
    throw InvalidInput(std::string(camera_option) + ": a depth-camera option, preset " + cfg.preset +
                       " is a line-laser cell (use --sensor cloud)");
  if (cloud && !args.receiver.empty())
    throw InvalidInput("--receiver: a line-laser option, preset " + cfg.preset + " is a depth-camera cell");
  if (!args.resolution.empty()) cfg.camera.width = args.resolution.at(0), cfg.camera.height = args.resolution.at(1);
  if (!args.fov.empty()) cfg.camera.fov_x_deg = args.fov.at(0), cfg.camera.fov_y_deg = args.fov.at(1);
  if (!args.range_noise.empty()) cfg.camera.noise_a = args.range_noise.at(0), cfg.camera.noise_b = args.range_noise.at(1);
  return cfg;
}

PcdEncoding parseEncoding(const std::string& text) {
  if (text == "ascii") return PcdEncoding::Ascii;
  if (text == "binary") return PcdEncoding::Binary;
  if (text == "binary_compressed") return PcdEncoding::BinaryCompressed;
  throw InvalidInput("--encoding: unknown encoding '" + text +
                     "', expected ascii, binary or binary_compressed");
}

std::string row(const Eigen::Matrix4d& m, int r) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "[%10.6f, %10.6f, %10.6f, %12.4f]", m(r, 0), m(r, 1), m(r, 2), m(r, 3));
  return buf;
}

int runSimulate(const SimulateArgs& args, bool preset_given) {
  namespace fs = std::filesystem;
  SimConfig cfg = presetFor(args, preset_given);
  const PoseConvention convention = parsePoseConvention(args.convention, "--convention");
  const PcdEncoding encoding = parseEncoding(args.encoding);
  if (args.units != "mm" && args.units != "m")
    throw InvalidInput("--units: unknown unit '" + args.units + "', expected mm or m");
  if (args.n_calibrate >= 0) cfg.n_calibrate = args.n_calibrate;
  if (args.n_verify >= 0) cfg.n_verify = args.n_verify;
  cfg.robot.gross_errors = std::min(cfg.robot.gross_errors, cfg.n_calibrate);
  cfg.write_sphere_center = args.given_center;
  if (!args.receiver.empty()) {
    cfg.scanner.receiver_y = args.receiver.at(0);
    cfg.scanner.receiver_z = args.receiver.at(1);
  }

  const fs::path dir = args.output;
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InvalidInput(args.output + ": exists and is not a directory");
    if (!fs::is_empty(dir, ec) && !args.force)
      throw InvalidInput(args.output + ": directory is not empty (use --force to write into it)");
  }

  SimulatedDataset sim = simulate(cfg, args.seed);
  if (args.centres && cfg.sensor == SensorKind::Cloud)
    throw InvalidInput("--centres: preset " + cfg.preset + " writes clouds; --centres measures line-laser profiles");
  if (args.centres) {
    // Centres-only (docs/simulator.md): the simulated profiles measured as calibrate measures
    // them (method best), each centre with its fit covariance; a sensor that reports the centre
    // knows its side, so rows get their true side.
    for (std::size_t i = 0; i < sim.dataset.samples.size(); ++i) sim.dataset.samples[i].side = sim.truth.samples[i].side;
    const MeasuredCentres m =
        measureCentres(sim.dataset, [&sim](std::size_t i) { return sim.profiles[i]; }, CalibrationOptions{});
    for (const std::string& r : m.rejected) std::cerr << "left out " << r << '\n';
    Dataset ds = m.dataset;
    ds.units = args.units;
    ds.convention = convention;
    fs::create_directories(dir);
    writeTruth(sim.truth, dir / "truth.yaml");
    writeDatasetFiles(ds, dir / "dataset.yaml", "poses.csv");
    if (!args.quiet) std::cerr << "wrote " << ds.samples.size() << " measured centres to " << args.output << '\n';
  } else {
    if (!args.quiet)
      std::cerr << "writing " << sim.profiles.size() << (cfg.sensor == SensorKind::Cloud ? " clouds" : " profiles")
                << " to " << args.output << '\n';
    writeSimulatedDataset(sim, dir, convention, encoding, args.units);
  }
  // The written dataset must load: a failure here is a bug of ours, not bad input.
  try {
    loadDataset(dir / "dataset.yaml");
  } catch (const Error& e) {
    throw std::logic_error(std::string("written dataset does not load: ") + e.what());
  }
  if (args.force) {
    const std::size_t removed = removeStaleScans(dir, sim.dataset, args.centres);
    if (removed && !args.quiet) std::cerr << "removed " << removed << " scans of an earlier run from " << (dir / "scans").string() << '\n';
  }

  const bool e2h = cfg.setup == Setup::EyeToHand;
  std::cout << "dataset: " << (dir / "dataset.yaml").string() << '\n'
            << "truth: " << (dir / "truth.yaml").string() << '\n'
            << "preset: " << cfg.preset << "  seed: " << args.seed << "  setup: " << toString(cfg.setup)
            << "  samples: " << cfg.n_calibrate << " calibrate + " << cfg.n_verify << " verify\n"
            << "true " << (e2h ? "T_BC" : "T_EC") << " (mm):\n";
  for (int r = 0; r < 3; ++r) std::cout << "  " << row(sim.truth.T_true.matrix(), r) << '\n';
  const Eigen::Vector3d& c = sim.truth.sphere_center;
  std::cout << "true sphere centre " << (e2h ? "p_E" : "p_B") << " (mm): [" << c.x() << ", " << c.y()
            << ", " << c.z() << "]" << (args.given_center ? " (written to the manifest)" : " (omitted: estimated)")
            << '\n';
  return 0;
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}
std::string presetList() { return joined(simPresetNames()) + ", " + joined(simCloudPresetNames()); }
std::string cloudPresetList() { return joined(simCloudPresetNames()); }

const CommandRegistrar kSimulateCommand{
    "simulate", "Simulate a dataset (robot, sphere, line scanner or depth camera) with its ground truth.", 50,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<SimulateArgs>();
      app.footer(
          "Writes DIR/dataset.yaml, DIR/poses.csv, DIR/scans/NNN.pcd (formats.md) and\n"
          "DIR/truth.yaml (true transform, sphere centre and radius, true flange poses and\n"
          "per-sample sections, always in mm). Deterministic for a given preset and seed.\n"
          "Presets: " + presetList() + " (docs/simulator.md lists every parameter and its source).\n"
          "Depth camera (--sensor cloud, presets " + cloudPresetList() + "): DIR/scans/NNN.pcd are\n"
          "organised x y z clouds (NaN where no depth) and the manifest says sensor: cloud.\n"
          "Each file is written atomically; DIR must be empty or missing unless --force, which\n"
          "also removes the scans/NNN.pcd of an earlier run that this dataset does not list.\n"
          "Example: spherecal simulate --preset paper --seed 42 -o sim/paper-42");
      CLI::Option* preset = app.add_option("--preset", args->preset, "simulator preset")->capture_default_str();
      app.add_option("--sensor", args->sensor,
                     "profile (line laser) or cloud (depth camera; alone: --preset depth-camera); default: the "
                     "preset's");
      app.add_option("--resolution", args->resolution, "depth camera: image width,height in pixels (preset: 320,240)")
          ->expected(2)
          ->delimiter(',');
      app.add_option("--fov", args->fov, "depth camera: field of view across x,y in degrees (preset: 58,45)")
          ->expected(2)
          ->delimiter(',');
      app.add_option("--range-noise", args->range_noise,
                     "depth camera: range noise sd = A + B (z / 1 m)^2 mm, as A,B (preset: 1,1.6)")
          ->expected(2)
          ->delimiter(',');
      app.add_option("--seed", args->seed, "random seed")->capture_default_str()->transform(seedValue());
      app.add_option("-o,--output", args->output, "output directory")->required()->check(nonEmptyPath());
      app.add_option("--convention", args->convention,
                     "pose convention of poses.csv (quaternion, abb, quaternion-xyzw, kuka, fanuc, "
                     "yaskawa, staubli, ur, matrix)")
          ->capture_default_str();
      app.add_option("--encoding", args->encoding, "PCD encoding: ascii, binary, binary_compressed")
          ->capture_default_str();
      app.add_option("--units", args->units, "length units of poses and scans: mm or m")
          ->capture_default_str();
      app.add_option("--calibrate", args->n_calibrate, "number of calibrate samples (preset: 20)")
          ->check(numberAbove(0, true));
      app.add_option("--verify", args->n_verify, "number of verify samples (preset: 10)")
          ->check(numberAbove(0, true));
      app.add_flag("--given-center", args->given_center,
                   "write the true sphere centre to the manifest (default: omitted, estimated)");
      app.add_option("--receiver", args->receiver,
                     "receiver (camera) at (0, Y, Z) in the physical scanner frame, mm, as Y,Z (preset: "
                     "30,0); a point is seen only where the sphere faces it (e.g. -70,0: the triangulation "
                     "shadow)")
          ->expected(2)
          ->delimiter(',');
      app.add_flag("--centres", args->centres,
                   "write a centres-only dataset instead of scans: each simulated profile measured "
                   "(method best), its centre and fit covariance in poses.csv (docs/simulator.md)");
      app.add_flag("--force", args->force, "write into a non-empty directory");
      app.add_flag("-q,--quiet", args->quiet, "no progress on stderr");
      return [args, preset] { return runSimulate(*args, preset->count() > 0); };
    }};

}  // namespace
}  // namespace spherecal::cli
