// SPDX-License-Identifier: BSD-3-Clause
// `spherecal import -o DIR --poses FILE --radius R --setup S PROFILE...`: profiles and robot
// positions as a cell stores them -> a dataset of formats.md (dataset.yaml, poses.csv, scans/).
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "command.h"
#include "spherecal/error.h"
#include "spherecal/cell_io/import.h"

namespace spherecal::cli {
namespace {

namespace fs = std::filesystem;

struct ImportArgs {
  std::vector<std::string> profiles;
  std::string poses, poses_format = "auto", convention = "quaternion", pairing = "index";
  std::string setup, side = "auto", units = "mm", profile_units, output;
  std::string profile_format = "auto", columns, fields, key, delimiter = "auto", encoding = "binary";
  std::string center;  // "X,Y,Z": one token, so that a positional after it is not taken for a 4th value
  std::string config;
  std::vector<std::string> tool, user_frame;
  std::optional<double> radius;  ///< not given: a usage error with --poses (a given 0 is a bad value)
  std::optional<long> keep_label;
  bool quiet = false, profiles_only = false, keep_frames = false, list_poses = false;
};

/// What the poses written are, for the user: "TCP of UTOOL 4 in the base".
std::string relativeTo(const cell_io::ImportReport& r) {
  return (r.tool.empty() ? std::string("flange") : "TCP of " + r.tool) + " in " +
         (r.frame.empty() ? std::string("the base") : r.frame);
}

void printFrames(const cell_io::ImportReport& r) {
  for (const std::string& f : r.removed) std::cout << "removed " << printable(f) << '\n';
  std::cout << "poses are the " << printable(relativeTo(r)) << '\n';
}

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(item);
  return out;
}

/// "x,y,z,w,p,r" -> numbers; the count is checked against the program's convention later.
std::vector<double> numberList(const std::string& text, const std::string& option,
                               const char* expected = "x,y,z and the rotation, comma-separated") {
  std::vector<double> out;
  if (text.empty()) return out;
  for (const std::string& item : splitList(text)) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v))
      throw InvalidInput(option + ": " + quoteInput(item) + " is not a number (expected " + expected + ")");
    out.push_back(v);
  }
  return out;
}

int runImport(const ImportArgs& a) {
  cell_io::ImportOptions o;
  for (const std::string& p : a.profiles) o.profiles.emplace_back(p);
  // --tool X,Y,Z,... (every position's tool) or --tool NAME=X,Y,Z,... (the tool the program
  // calls NAME; repeated for several), the same for --user-frame.
  auto frames = [](const std::vector<std::string>& given, const std::string& option, std::vector<double>& all,
                   std::map<std::string, std::vector<double>>& named) {
    for (const std::string& g : given) {
      const std::size_t eq = g.find('=');
      if (eq == std::string::npos) {
        if (!all.empty()) throw InvalidInput(option + ": given twice without a name (NAME=x,y,z,... for each of several)");
        all = numberList(g, option);
        if (all.empty()) throw InvalidInput(option + ": empty, expected x,y,z and the rotation");
      } else if (!named.emplace(g.substr(0, eq), numberList(g.substr(eq + 1), option + " " + g.substr(0, eq))).second) {
        throw InvalidInput(option + ": " + quoteInput(g.substr(0, eq)) + " given twice");
      }
    }
  };
  frames(a.tool, "--tool", o.tool, o.named_tools);
  frames(a.user_frame, "--user-frame", o.user_frame, o.named_frames);
  o.config = a.config;
  o.keep_frames = a.keep_frames;
  if (a.list_poses) {
    if (a.poses.empty()) throw UsageError("--list-poses: needs --poses");
    o.poses = a.poses;
    if (a.poses_format != "auto") o.poses_format = cell_io::parseRobotProgramFormat(a.poses_format, "--poses-format");
    o.csv_convention = parsePoseConvention(a.convention, "--convention");
    const cell_io::ImportReport r = cell_io::inspectPoses(o);
    for (const std::string& n : r.notes) std::cerr << "import: " << printable(n) << '\n';
    std::cout << r.samples << " positions in " << a.poses << " (convention " << toString(r.convention) << ")\n";
    for (const std::string& f : r.frames_found) std::cout << "frames " << printable(f) << '\n';
    if (!r.refusal.empty()) throw InvalidInput(r.refusal);
    printFrames(r);
    return 0;
  }
  if (a.profiles.empty()) throw UsageError("profiles: required (files or folders)");
  if (a.output.empty()) throw UsageError("--output: required");
  if (a.profiles_only != a.poses.empty())
    throw UsageError(a.profiles_only ? "--profiles-only and --poses exclude each other"
                                       : "--poses: required (or --profiles-only for scans/*.pcd without a dataset)");
  if (!a.profiles_only && a.setup.empty()) throw UsageError("--setup: required (eye-to-hand or eye-in-hand)");
  if (!a.profiles_only && !a.radius) throw UsageError("--radius: required (the certified sphere radius, --units)");
  o.poses = a.poses;
  if (a.poses_format != "auto") o.poses_format = cell_io::parseRobotProgramFormat(a.poses_format, "--poses-format");
  o.csv_convention = parsePoseConvention(a.convention, "--convention");
  o.pairing = cell_io::parsePairing(a.pairing, "--pair");
  if (!a.setup.empty()) o.setup = parseSetup(a.setup, "--setup");
  o.side = parseSide(a.side, "--side", true);
  o.units = a.units;
  o.profile_units = a.profile_units;
  o.sphere_radius = a.radius.value_or(0);
  if (!a.center.empty()) {
    const std::vector<double> xyz = numberList(a.center, "--center", "X,Y,Z");
    if (xyz.size() != 3) throw InvalidInput("--center: expected 3 numbers X,Y,Z, got " + quoteInput(a.center));
    o.sphere_center = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
  }
  o.output = a.output;
  o.keep_label = a.keep_label;
  o.names = {"--units", "--profile-units", "--radius", "--center", "--keep-label"};
  o.profile.opencv.key_name = "--key";
  o.profile.opencv.fields_name = "--fields";
  o.profile.columns.columns_name = "--columns";
  o.profile.format = cell_io::parseProfileTextFormat(a.profile_format, "--profile-format");
  if (!a.columns.empty()) o.profile.columns.columns = splitList(a.columns);
  if (!a.fields.empty()) o.profile.opencv.fields = splitList(a.fields);
  o.profile.opencv.key = a.key;
  if (a.delimiter != "auto") {
    cell_io::Delimiter d;
    if (!cell_io::parseDelimiterName(a.delimiter, d))
      throw InvalidInput("--delimiter: unknown " + quoteInput(a.delimiter) + ", expected auto, comma, semicolon, tab or space");
    o.profile.columns.delimiter = d;
  }
  if (a.encoding == "ascii") o.encoding = PcdEncoding::Ascii;
  else if (a.encoding == "binary") o.encoding = PcdEncoding::Binary;
  else if (a.encoding == "binary_compressed") o.encoding = PcdEncoding::BinaryCompressed;
  else throw InvalidInput("--encoding: unknown " + quoteInput(a.encoding) + ", expected ascii, binary or binary_compressed");

  StepReporter reporter(a.quiet);
  o.progress = [&reporter](std::size_t i, std::size_t n, const std::string& file) {
    reporter.step(i + 1, n, "read " + file);
  };
  const cell_io::ImportReport r = cell_io::importDataset(o);
  reporter.done();
  // Not progress: what import decided that was not asked for (e.g. the natural order).
  for (const std::string& n : r.notes) std::cerr << "import: " << printable(n) << '\n';
  std::cout << "imported " << r.samples << " samples (" << r.points << " points, " << r.invalid_points
            << " invalid";
  if (o.keep_label) std::cout << ", " << r.dropped_by_label << " of other labels left out";
  if (a.profiles_only)
    std::cout << ") into " << (fs::path(a.output) / "scans").string() << " (profiles only, no dataset)\n";
  else
    std::cout << ") into " << r.manifest.string() << " (poses.csv convention " << toString(r.convention) << ")\n";
  if (!a.profiles_only) {
    for (const std::string& f : r.frames_found) std::cout << "frames " << printable(f) << '\n';
    printFrames(r);
  }
  if (!r.unused_poses.empty()) {
    std::cout << r.unused_poses.size()
              << (r.unused_poses.size() == 1 ? " position without a profile was" : " positions without a profile were")
              << " left out:";
    for (const std::string& n : r.unused_poses) std::cout << ' ' << n;
    std::cout << '\n';
  }
  return 0;
}

const CommandRegistrar kImportCommand{
    "import", "Turn vendor profiles and robot programs into a dataset (manifest, poses CSV, PCDs).", 15,
    [](CLI::App& app) -> RunFn {
      auto args = std::make_shared<ImportArgs>();
      app.footer(
          "Profiles: OpenCV FileStorage YAML/JSON (.yml .yaml .json; key 'profile', [x, y, z, ...]\n"
          "or [[x, y, z], ...] or an opencv-matrix) and delimited columns (.csv .txt .xyz .asc; any\n"
          "delimiter, header row or '# x, z, label' comment or --columns). Folders are expanded to\n"
          "their profile files, and the whole list (files given one by one too) is taken in natural\n"
          "order (p2 before p10), so that a shell glob cannot mis-pair --pair index.\n"
          "Poses: Fanuc TP listing (.ls: P[i] X,Y,Z mm, W,P,R deg, UF / UT), ABB RAPID (.mod\n"
          ".prg .sys: robtarget [[x,y,z],[q1..q4],...]), KUKA KRL (.dat .src: E6POS/POS/FRAME\n"
          "{X,Y,Z,A,B,C}), or CSV (header name,x,y,z + the --convention's rotation columns;\n"
          "without a header: x,y,z + those columns in formats.md's order, e.g. x y z w p r for fanuc).\n"
          "Positions are the TCP of a tool in a user frame: constant frames are kept (the manifest\n"
          "records them, the result is relative to them); --tool / --user-frame, ABB tooldata /\n"
          "wobjdata of the module and KUKA --config $config.dat remove them (flange in base).\n"
          "Writes DIR/dataset.yaml, DIR/poses.csv and DIR/scans/<stem>.pcd, all or nothing: DIR must\n"
          "not exist (or be empty). Lengths: --units for poses, radius, centre and the dataset;\n"
          "profiles in --profile-units are scaled to it. docs/import.md has worked examples.\n"
          "Exit 0 ok, 2 invalid input (message names file and line; nothing written).\n"
          "Example: spherecal import -o sph --poses calib_sph.ls --pair name --setup eye-in-hand\n"
          "           --radius 40 --side -y data/Experiments/Sphere\n"
          "         spherecal import --profiles-only -o lab --columns x,z,label test_set/label_out_T1\n"
          "         spherecal import --list-poses --poses calib_c0.ls\n"
          "         spherecal import -o c0 --poses calib_c0.ls --tool=-1.5,0,182,0,0,90 --setup eye-in-hand\n"
          "           --radius 40 camera0");
      app.add_option("profiles", args->profiles, "profile files or folders (required unless --list-poses)");
      app.add_option("-o,--output", args->output, "dataset folder to create (required unless --list-poses)")->check(nonEmptyPath());
      app.add_option("--poses", args->poses, "robot positions file (.ls, .mod, .dat, .csv)");
      app.add_flag("--profiles-only", args->profiles_only,
                   "no poses: write DIR/scans/<stem>.pcd only (e.g. for spherecal fit)");
      app.add_option("--poses-format", args->poses_format, "auto, fanuc-ls, abb-rapid, kuka-krl or csv")
          ->capture_default_str();
      app.add_option("--convention", args->convention, "rotation columns of a CSV poses file (formats.md names)")
          ->capture_default_str();
      app.add_option("--pair", args->pairing,
                     "index (i-th profile, natural order, with i-th position) or name (file stem = position "
                     "name, else same number: p12 <-> P[12])")
          ->capture_default_str();
      app.add_option("--setup", args->setup, "eye-to-hand or eye-in-hand (required with --poses)");
      app.add_option("-r,--radius", args->radius, "certified sphere radius (> 0, --units; required with --poses)");
      app.add_option("--center", args->center, "sphere centre X,Y,Z when known (p_E or p_B, --units)");
      app.add_option("--side", args->side, "side of the laser plane holding the centre: +y, -y or auto")
          ->capture_default_str();
      app.add_option("--units", args->units, "mm or m: poses, radius, centre and the dataset written")
          ->capture_default_str();
      app.add_option("--profile-units", args->profile_units, "mm or m of the profiles (default: --units)");
      app.add_option("--profile-format", args->profile_format, "auto, opencv or csv")->capture_default_str();
      app.add_option("--columns", args->columns, "CSV columns, e.g. x,z,label or x,-,z (x y z label intensity -)");
      app.add_option("--delimiter", args->delimiter, "CSV delimiter: auto, comma, semicolon, tab or space")
          ->capture_default_str();
      app.add_option("--key", args->key, "OpenCV node holding the points (default: profile)");
      app.add_option("--fields", args->fields, "OpenCV values per point, e.g. x,z (default x,y,z)");
      app.add_option("--keep-label", args->keep_label, "keep only points with this label (CSV label column)");
      app.add_option("--encoding", args->encoding, "PCD encoding: ascii, binary or binary_compressed")
          ->capture_default_str();
      app.add_option("--tool", args->tool,
                     "[NAME=]X,Y,Z,R1,R2,R3[,R4]: TCP of the positions' tool (or of the tool the program calls NAME, "
                     "e.g. 'UTOOL 2' or 2, tWeld; repeatable) in the flange, the program's rotation (Fanuc w,p,r, "
                     "KUKA a,b,c deg, ABB q1..q4): removed, poses become the flange's")
          ->allow_extra_args(false);
      app.add_option("--user-frame", args->user_frame,
                     "[NAME=]X,Y,Z,...: the positions' user frame / work object / base in the robot base, same "
                     "layout (repeatable with names): removed")
          ->allow_extra_args(false);
      app.add_option("--config", args->config, "KUKA $config.dat defining the TOOL_DATA[n] / BASE_DATA[n] of the FDATs");
      app.add_flag("--keep-frames", args->keep_frames,
                   "keep frames the program defines (result relative to the TCP / user frame)");
      app.add_flag("--list-poses", args->list_poses,
                   "read --poses only: print the count and the frames found, write nothing");
      app.add_flag("-q,--quiet", args->quiet, "no progress lines on stderr");
      return [args] { return runImport(*args); };
    }};

}  // namespace
}  // namespace spherecal::cli
