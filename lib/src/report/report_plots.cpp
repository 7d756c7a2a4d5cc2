// SPDX-License-Identifier: BSD-3-Clause
// The report's plots of residuals, section radius, pose coverage and models, as Vega specs.
#include <algorithm>
#include <cmath>

#include "report_internal.h"

namespace spherecal::detail {
namespace {

constexpr int kPlotWidth = 1000;

// Sphere-centre RMS error versus r/R, measured on the simulator (R = 15 mm, noise 0.01 mm,
// 5 % spikes, 800 r/R points on a +-75 deg arc, fitProfile Best + eq. 3, 300 arcs per row):
// bench/results/fit.md, "Sphere-centre error vs section radius r/R" (BM_CentreVsRadius).
constexpr double kCurveRr[] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98};
constexpr double kCurveUm[] = {5.66, 3.70, 3.00, 2.87, 2.54, 2.47, 2.49, 2.68, 3.37, 4.50, 6.74};
// RadiusBand's default band (filters/radius_band.h: kRadiusBandLow/High), set by that curve.
constexpr double kOurBandLow = 0.30, kOurBandHigh = 0.90;
// Liu 2021 (section 3.1): sections of 13-15 mm on its 15 mm sphere were the most accurate.
constexpr double kPaperBandLow = 13.0 / 15.0, kPaperBandHigh = 1.0;

json samplesData(const CalibrationResult& r, std::optional<double> R) {
  json rows = json::array();
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    rows.push_back({{"i", i},
                    {"scan", s.scan},
                    {"status", sampleStatus(s, isEvaluation(r))},
                    {"residual", jnum(s.residual)},
                    {"threshold", s.threshold ? jnum(*s.threshold) : json(nullptr)},
                    {"rr", R && *R > 0 ? jnum(s.section_radius / *R) : json(nullptr)},
                    {"reason", s.reason}});
  }
  return rows;
}

const char* const kSampleTooltip =
    "{title: datum.scan, 'status': datum.status, 'residual (mm)': datum.residual === null ? "
    "'none' : format(datum.residual, '.4f'), 'threshold (mm)': datum.threshold === null ? "
    "'none' : format(datum.threshold, '.4f'), 'r/R': datum.rr === null ? 'none' : "
    "format(datum.rr, '.3f'), 'reason': datum.reason}";

}  // namespace

json residualSpec(const CalibrationResult& r, std::optional<double> R) {
  double ymax = 0;
  for (const SampleResult& s : r.samples)
    if (std::isfinite(s.residual)) ymax = std::max(ymax, s.residual);
  if (!(ymax > 0)) ymax = 1;
  json spec = vegaSpec(kPlotWidth, 230);
  spec["data"] = {{{"name", "samples"}, {"values", samplesData(r, R)}},
                  {{"name", "gates"},
                   {"source", "samples"},
                   {"transform", {{{"type", "filter"}, {"expr", "datum.threshold !== null"}}}}}};
  spec["scales"] = {{{"name", "x"}, {"type", "band"}, {"domain", {{"data", "samples"}, {"field", "i"}}},
                     {"range", "width"}, {"padding", 0.18}},
                    {{"name", "y"}, {"type", "linear"}, {"domain", {0, 1.25 * ymax}}, {"range", "height"},
                     {"nice", true}, {"clamp", true}},
                    statusScale()};
  spec["axes"] = {axis("bottom", "x", "sample (row of poses.csv, from 0)"), axis("left", "y", "residual e_i (mm)", true)};
  spec["axes"][0]["labelOverlap"] = "parity";
  spec["legends"] = {topLegend("fill", "status", "sample")};
  json bar_enter = {{"x", {{"scale", "x"}, {"field", "i"}}},
                    {"width", {{"scale", "x"}, {"band", 1}}},
                    {"y", {{{"test", "datum.residual === null"}, {"value", 0}}, {{"scale", "y"}, {"field", "residual"}}}},
                    {"y2", {{"scale", "y"}, {"value", 0}}},
                    {"fill", {{"scale", "status"}, {"field", "status"}}},
                    {"tooltip", {{"signal", kSampleTooltip}}}};
  json gate_enter = {{"x", {{"scale", "x"}, {"field", "i"}, {"offset", -2}}},
                     {"x2", {{"scale", "x"}, {"field", "i"}, {"band", 1}, {"offset", 2}}},
                     {"y", {{"scale", "y"}, {"field", "threshold"}}},
                     {"stroke", {{"value", "#222"}}},
                     {"strokeWidth", {{"value", 2}}},
                     {"tooltip", {{"signal", "'rejection threshold ' + format(datum.threshold, '.4f') + ' mm'"}}}};
  spec["marks"] = {{{"type", "rect"}, {"name", "bars"}, {"from", {{"data", "samples"}}}, {"encode", {{"enter", bar_enter}}}},
                   {{"type", "rule"}, {"name", "gate"}, {"from", {{"data", "gates"}}}, {"encode", {{"enter", gate_enter}}}}};
  return spec;
}

json componentSpec(const CalibrationResult& r) {
  json rows = json::array();
  double m = 0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    if (!s.residual_vector) continue;
    static const char* const kAxes[] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      const double v = (*s.residual_vector)[k];
      if (!std::isfinite(v)) continue;
      m = std::max(m, std::abs(v));
      rows.push_back({{"i", i}, {"scan", s.scan}, {"axis", kAxes[k]}, {"value", v}, {"status", sampleStatus(s, isEvaluation(r))}});
    }
  }
  if (!(m > 0)) m = 1;
  json spec = vegaSpec(kPlotWidth, 200);
  spec["data"] = {{{"name", "samples"}, {"values", samplesData(r, std::nullopt)}},
                  {{"name", "comp"}, {"values", rows}}};
  spec["scales"] = {{{"name", "x"}, {"type", "band"}, {"domain", {{"data", "samples"}, {"field", "i"}}},
                     {"range", "width"}, {"padding", 0.18}},
                    {{"name", "xo"}, {"type", "band"}, {"domain", {"x", "y", "z"}},
                     {"range", {{"signal", "[0, bandwidth('x')]"}}}},
                    linearScale("y", json{-1.1 * m, 1.1 * m}, "height", true),
                    {{"name", "axis"}, {"type", "ordinal"}, {"domain", {"x", "y", "z"}},
                     {"range", {"#e8590c", "#1971c2", "#5f3dc4"}}}};
  spec["axes"] = {axis("bottom", "x", "sample (row of poses.csv, from 0)"),
                  axis("left", "y", "residual component (mm, scanner frame)", true)};
  spec["axes"][0]["labelOverlap"] = "parity";
  spec["axes"][0]["offset"] = 0;
  spec["legends"] = {topLegend("fill", "axis", "scanner axis")};
  json enter = {{"x", {{"scale", "x"}, {"field", "i"}, {"offset", {{"scale", "xo"}, {"field", "axis"}}}}},
                {"width", {{"scale", "xo"}, {"band", 1}}},
                {"y", {{"scale", "y"}, {"field", "value"}}},
                {"y2", {{"scale", "y"}, {"value", 0}}},
                {"fill", {{"scale", "axis"}, {"field", "axis"}}},
                {"tooltip", {{"signal", "{title: datum.scan, 'axis': datum.axis, 'component (mm)': format(datum.value, '.4f'), 'status': datum.status}"}}}};
  spec["marks"] = {{{"type", "rect"}, {"name", "components"}, {"from", {{"data", "comp"}}}, {"encode", {{"enter", enter}}}}};
  return spec;
}

json radiusSpec(const CalibrationResult& r, double R) {
  json curve = json::array();
  for (std::size_t k = 0; k < std::size(kCurveRr); ++k) curve.push_back({{"rr", kCurveRr[k]}, {"um", kCurveUm[k]}});
  const json bands = {
      {{"x0", kOurBandLow}, {"x1", kOurBandHigh}, {"label", "RadiusBand default 0.30-0.90"}, {"row", 0}},
      {{"x0", kPaperBandLow}, {"x1", kPaperBandHigh}, {"label", "Liu 2021: 13-15 of 15 mm"}, {"row", 1}}};
  json spec = vegaSpec(kPlotWidth, 260);
  spec["data"] = {{{"name", "samples"}, {"values", samplesData(r, R)}},
                  {{"name", "points"},
                   {"source", "samples"},
                   {"transform", {{{"type", "filter"}, {"expr", "datum.rr !== null"}}}}},
                  {{"name", "curvevalues"}, {"values", curve}},
                  {{"name", "bandvalues"}, {"values", bands}}};
  spec["scales"] = {linearScale("x", json{0, 1.02}, "width", true, false),
                    linearScale("y", json{{"data", "points"}, {"field", "residual"}}, "height", true),
                    linearScale("yc", json{0, 8}, "height", true, false),
                    statusScale()};
  spec["axes"] = {axis("bottom", "x", "section radius r / sphere radius R"),
                  axis("left", "y", "residual e_i (mm)", true),
                  axis("right", "yc", "simulated centre error (um)")};
  spec["legends"] = {topLegend("fill", "status", "sample")};
  json band_enter = {{"x", {{"scale", "x"}, {"field", "x0"}}},
                     {"x2", {{"scale", "x"}, {"field", "x1"}}},
                     {"y", {{"signal", "datum.row * height / 2"}}},
                     {"y2", {{"signal", "(datum.row + 1) * height / 2"}}},
                     {"fill", {{"signal", "datum.row ? '#fff3bf' : '#e7f5ff'"}}},
                     {"fillOpacity", {{"value", 0.8}}}};
  json band_label = {{"x", {{"scale", "x"}, {"field", "x0"}, {"offset", 4}}},
                     {"y", {{"signal", "datum.row * height / 2 + 14"}}},
                     {"text", {{"field", "label"}}},
                     {"fill", {{"value", "#5b6877"}}},
                     {"fontSize", {{"value", 11}}}};
  json line_enter = {{"x", {{"scale", "x"}, {"field", "rr"}}},
                     {"y", {{"scale", "yc"}, {"field", "um"}}},
                     {"stroke", {{"value", "#868e96"}}},
                     {"strokeDash", {{"value", {5, 3}}}},
                     {"strokeWidth", {{"value", 2}}}};
  json point_enter = {{"x", {{"scale", "x"}, {"field", "rr"}}},
                      {"y", {{{"test", "datum.residual === null"}, {"scale", "y"}, {"value", 0}},
                             {{"scale", "y"}, {"field", "residual"}}}},
                      {"shape", {{"signal", "datum.residual === null ? 'cross' : 'circle'"}}},
                      {"size", {{"value", 60}}},
                      {"fill", {{"scale", "status"}, {"field", "status"}}},
                      {"stroke", {{"value", "white"}}},
                      {"tooltip", {{"signal", kSampleTooltip}}}};
  spec["marks"] = {
      {{"type", "rect"}, {"name", "bands"}, {"from", {{"data", "bandvalues"}}}, {"encode", {{"enter", band_enter}}}},
      {{"type", "text"}, {"from", {{"data", "bandvalues"}}}, {"encode", {{"enter", band_label}}}},
      {{"type", "line"}, {"name", "curve"}, {"from", {{"data", "curvevalues"}}}, {"encode", {{"enter", line_enter}}}},
      {{"type", "symbol"}, {"name", "rr"}, {"from", {{"data", "points"}}}, {"encode", {{"enter", point_enter}}}}};
  return spec;
}

AlignedVector<CoveragePoint> coverage(const CalibrationResult& r, const Dataset* ds, double* glyph) {
  AlignedVector<CoveragePoint> pts;
  const Eigen::Isometry3d T = r.transform.rigidPart();
  const bool with_poses = ds && ds->samples.size() == r.samples.size();
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    CoveragePoint c;
    c.i = i;
    c.scan = s.scan;
    c.status = sampleStatus(s, isEvaluation(r));
    Eigen::Vector3d axis_dir = Eigen::Vector3d::Zero();
    if (r.setup == Setup::EyeToHand) {
      // The sphere centre in the base frame: where the robot put it (T_BE p_E), else where
      // the scanner saw it (T_BC c_i).
      if (with_poses) {
        c.p = ds->samples[i].T_BE * r.sphere_center;
        axis_dir = ds->samples[i].T_BE.linear().col(2);  // flange z (tool axis)
      } else if (s.center_scanner.allFinite()) {
        c.p = T * s.center_scanner;
      } else {
        continue;
      }
    } else {
      if (!with_poses) continue;  // eye-in-hand: positions need the poses
      const Eigen::Isometry3d T_BC = ds->samples[i].T_BE * T;
      c.p = T_BC.translation();
      axis_dir = T_BC.linear().col(2);  // scanner z (viewing direction)
    }
    c.tip = axis_dir;
    pts.push_back(c);
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const CoveragePoint& c : pts) lo = lo.cwiseMin(c.p), hi = hi.cwiseMax(c.p);
  *glyph = pts.empty() ? 1.0 : std::max(0.12 * (hi - lo).maxCoeff(), 1.0);
  for (CoveragePoint& c : pts) c.tip = c.p + *glyph * c.tip;
  return pts;
}

json projectionSpec(const AlignedVector<CoveragePoint>& pts, int a, int b, bool glyphs, const std::string& frame) {
  static const char* const kName[] = {"x", "y", "z"};
  double lo_a = 1e300, hi_a = -1e300, lo_b = 1e300, hi_b = -1e300;
  json rows = json::array();
  for (const CoveragePoint& c : pts) {
    for (const Eigen::Vector3d* q : {&c.p, &c.tip}) {
      if (!glyphs && q == &c.tip) continue;
      lo_a = std::min(lo_a, (*q)[a]), hi_a = std::max(hi_a, (*q)[a]);
      lo_b = std::min(lo_b, (*q)[b]), hi_b = std::max(hi_b, (*q)[b]);
    }
    rows.push_back({{"i", c.i}, {"scan", c.scan}, {"status", c.status}, {"a", jround(c.p[a], 1e-3)},
                    {"b", jround(c.p[b], 1e-3)}, {"a2", jround(c.tip[a], 1e-3)}, {"b2", jround(c.tip[b], 1e-3)}});
  }
  // Equal scales on both axes: a square window around the points.
  const double h = 0.55 * std::max({hi_a - lo_a, hi_b - lo_b, 1.0});
  const double ca = 0.5 * (lo_a + hi_a), cb = 0.5 * (lo_b + hi_b);
  const std::string tag = std::string(kName[a]) + kName[b];
  json spec = vegaSpec(290, 290);
  spec["data"] = {{{"name", "poses"}, {"values", rows}}};
  spec["scales"] = {linearScale("a", json{ca - h, ca + h}, "width", false, false),
                    linearScale("b", json{cb - h, cb + h}, "height", false, false), statusScale()};
  spec["axes"] = {axis("bottom", "a", frame + " " + kName[a] + " (mm)", true),
                  axis("left", "b", frame + " " + kName[b] + " (mm)", true)};
  for (json& ax : spec["axes"]) ax["tickCount"] = 5;
  json marks = json::array();
  if (glyphs)
    marks.push_back({{"type", "rule"}, {"name", "axes-" + tag}, {"from", {{"data", "poses"}}},
                     {"encode", {{"enter", {{"x", {{"scale", "a"}, {"field", "a"}}}, {"y", {{"scale", "b"}, {"field", "b"}}},
                                            {"x2", {{"scale", "a"}, {"field", "a2"}}}, {"y2", {{"scale", "b"}, {"field", "b2"}}},
                                            {"stroke", {{"value", "#868e96"}}}, {"strokeWidth", {{"value", 1.5}}}}}}}});
  marks.push_back({{"type", "symbol"}, {"name", "poses-" + tag}, {"from", {{"data", "poses"}}},
                   {"encode", {{"enter", {{"x", {{"scale", "a"}, {"field", "a"}}}, {"y", {{"scale", "b"}, {"field", "b"}}},
                                          {"size", {{"value", 55}}}, {"fill", {{"scale", "status"}, {"field", "status"}}},
                                          {"stroke", {{"value", "white"}}},
                                          {"tooltip", {{"signal", "{title: datum.scan, 'sample': datum.i, 'status': datum.status}"}}}}}}}});
  spec["marks"] = marks;
  return spec;
}

json modelSpec(const CalibrationResult& r) {
  json rows = json::array();
  double m = 0;
  for (const ModelScore& s : r.models) {
    rows.push_back({{"name", s.name}, {"mean", jnum(s.loo_mean)}, {"max", jnum(s.loo_max)}, {"chosen", s.chosen}});
    if (std::isfinite(s.loo_max)) m = std::max(m, s.loo_max);
  }
  json spec = vegaSpec(520, 40 + 34 * static_cast<int>(r.models.size()));
  spec["height"] = 30 * static_cast<int>(r.models.size());
  spec["data"] = {{{"name", "models"}, {"values", rows}}};
  spec["scales"] = {{{"name", "y"}, {"type", "band"}, {"domain", {{"data", "models"}, {"field", "name"}}},
                     {"range", "height"}, {"padding", 0.25}},
                    linearScale("x", json{0, m > 0 ? 1.1 * m : 1.0}, "width", true)};
  spec["axes"] = {axis("bottom", "x", "leave-one-out error (mm): bar mean, tick max", true), axis("left", "y", "model")};
  spec["marks"] = {
      {{"type", "rect"}, {"name", "model-bars"}, {"from", {{"data", "models"}}},
       {"encode", {{"enter", {{"y", {{"scale", "y"}, {"field", "name"}}}, {"height", {{"scale", "y"}, {"band", 1}}},
                              {"x", {{"scale", "x"}, {"value", 0}}}, {"x2", {{"scale", "x"}, {"field", "mean"}}},
                              {"fill", {{"signal", "datum.chosen ? '#1f5fa8' : '#a5b4c4'"}}},
                              {"tooltip", {{"signal", "{title: datum.name, 'LOO mean (mm)': format(datum.mean, '.4f'), 'LOO max (mm)': format(datum.max, '.4f'), 'chosen': datum.chosen}"}}}}}}}},
      {{"type", "rule"}, {"from", {{"data", "models"}}},
       {"encode", {{"enter", {{"x", {{"scale", "x"}, {"field", "max"}}}, {"y", {{"scale", "y"}, {"field", "name"}}},
                              {"y2", {{"scale", "y"}, {"field", "name"}, {"band", 1}}}, {"stroke", {{"value", "#222"}}},
                              {"strokeWidth", {{"value", 2}}}}}}}}};
  return spec;
}

}  // namespace spherecal::detail
