// SPDX-License-Identifier: BSD-3-Clause
// `spherecal simulate --preset NAME --seed N -o DIR`: a dataset with ground truth.
#include <cstdio>
#include <iostream>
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
};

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

int runSimulate(const SimulateArgs& args) {
  namespace fs = std::filesystem;
  SimConfig cfg = simPreset(args.preset);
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
    if (!args.quiet) std::cerr << "writing " << sim.profiles.size() << " profiles to " << args.output << '\n';
    writeSimulatedDataset(sim, dir, convention, encoding, args.units);
  }
  // The written dataset must load: a failure here is a bug of ours, not bad input.
  try {
    loadDataset(dir / "dataset.yaml");
  } catch (const Error& e) {
    throw std::logic_error(std::string("written dataset does not load: ") + e.what());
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

std::string presetList() {
  std::string out;
  for (const std::string& n : simPresetNames()) out += (out.empty() ? "" : ", ") + n;
  return out;
}

const CommandRegistrar kRegistrar{
    "simulate", "Simulate a dataset (robot, sphere, line scanner) with its ground truth.", 50,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<SimulateArgs>();
      app.footer(
          "Writes DIR/dataset.yaml, DIR/poses.csv, DIR/scans/NNN.pcd (formats.md) and\n"
          "DIR/truth.yaml (true transform, sphere centre and radius, true flange poses and\n"
          "per-sample sections, always in mm). Deterministic for a given preset and seed.\n"
          "Presets: " + presetList() + " (docs/simulator.md lists every parameter and its source).\n"
          "Each file is written atomically; DIR must be empty or missing unless --force.\n"
          "Example: spherecal simulate --preset paper --seed 42 -o sim/paper-42");
      app.add_option("--preset", args->preset, "simulator preset")->capture_default_str();
      app.add_option("--seed", args->seed, "random seed")->capture_default_str();
      app.add_option("-o,--output", args->output, "output directory")->required();
      app.add_option("--convention", args->convention,
                     "pose convention of poses.csv (quaternion, abb, quaternion-xyzw, kuka, fanuc, "
                     "yaskawa, staubli, ur, matrix)")
          ->capture_default_str();
      app.add_option("--encoding", args->encoding, "PCD encoding: ascii, binary, binary_compressed")
          ->capture_default_str();
      app.add_option("--units", args->units, "length units of poses and scans: mm or m")
          ->capture_default_str();
      app.add_option("--calibrate", args->n_calibrate, "number of calibrate samples (preset: 20)")
          ->check(CLI::NonNegativeNumber);
      app.add_option("--verify", args->n_verify, "number of verify samples (preset: 10)")
          ->check(CLI::NonNegativeNumber);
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
      return [args] { return runSimulate(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
