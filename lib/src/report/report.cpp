// SPDX-License-Identifier: BSD-3-Clause
// The calibration report page: summary tables and warnings as HTML, every plot as a Vega
// spec built here from the result (and the dataset when given).
#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/SVD>

#include "spherecal/error.h"
#include "spherecal/io/atomic_file.h"
#include "spherecal/io/poses.h"
#include "spherecal/report/html.h"
#include "spherecal/report/report.h"
#include "specs.h"

namespace spherecal {
namespace {

using detail::axis;
using detail::fmtNum;
using detail::jnum;
using detail::jround;
using detail::json;
using detail::linearScale;
using detail::statusScale;
using detail::topLegend;
using detail::vegaSpec;

constexpr double kRadToDeg = 57.295779513082320876798;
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
// Thresholds of the plain-words warnings.
constexpr double kNearEquator = 0.95;   // r/R above: the centre's y is poorly determined
constexpr double kNearPole = 0.20;      // r/R below: few points, short arc
constexpr double kHighCondition = 1e3;  // scaled condition number of the solve
constexpr std::size_t kFewSamples = 12;
constexpr double kMinRotationSpreadDeg = 5.0;  // RMS about an axis, for a well-posed solve
// Points per profile in the enlarged view (evenly subsampled beyond; the file stays small).
constexpr std::size_t kEnlargedPoints = 800;

std::string sampleStatus(const SampleResult& s) {
  if (!std::isfinite(s.residual)) return "no centre";
  if (s.role == Role::Verify) return "verify";
  return s.used ? "calibrate" : "rejected";
}

std::string parentFrame(const CalibrationResult& r) {
  return r.setup == Setup::EyeToHand ? "base" : "flange";
}

std::optional<double> sphereRadius(const CalibrationResult& r, const Dataset* ds) {
  if (r.sphere_radius) return r.sphere_radius;
  if (ds) return ds->sphere_radius;
  return std::nullopt;
}

// --- plot specs -------------------------------------------------------------------------

json samplesData(const CalibrationResult& r, std::optional<double> R) {
  json rows = json::array();
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    rows.push_back({{"i", i},
                    {"scan", s.scan},
                    {"status", sampleStatus(s)},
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
      rows.push_back({{"i", i}, {"scan", s.scan}, {"axis", kAxes[k]}, {"value", v}, {"status", sampleStatus(s)}});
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

/// Indices of the points drawn when at most `budget` may be: each class subsampled evenly
/// on its own, so rare classes (outliers, trimmed ends) stay visible.
std::vector<std::size_t> subsample(const ProfileView& v, std::size_t budget) {
  if (v.x.size() <= budget) {
    std::vector<std::size_t> all(v.x.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    return all;
  }
  std::map<PointClass, std::vector<std::size_t>> by_class;
  for (std::size_t i = 0; i < v.x.size(); ++i) by_class[v.cls[i]].push_back(i);
  std::vector<std::size_t> out;
  for (const auto& [cls, idx] : by_class) {
    const double share = double(idx.size()) / double(v.x.size());
    const std::size_t take = std::min(idx.size(), std::max<std::size_t>(12, std::size_t(share * double(budget))));
    for (std::size_t j = 0; j < take; ++j) out.push_back(idx[j * idx.size() / take]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

json profileSpec(const std::vector<ProfileView>& views, std::size_t thumb_points) {
  constexpr int kThumb = 112, kGap = 10, kTitle = 16, kCols = 8, kBig = 460;
  constexpr int kCircleVertices = 72;
  // One row per profile with its points as parallel arrays (flattened in the spec: a third
  // of the size of one JSON object per point). Coordinates to 1 um (profile noise is ~10 um),
  // thumbnail coordinates relative to the thumbnail's square window.
  json profiles = json::array();
  int first_fitted = -1;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const ProfileView& v = views[k];
    if (v.fitted && first_fitted < 0) first_fitted = static_cast<int>(k);
    float x_lo = v.x.front(), x_hi = x_lo, z_lo = v.z.front(), z_hi = z_lo;
    for (std::size_t i = 0; i < v.x.size(); ++i) {
      x_lo = std::min(x_lo, v.x[i]), x_hi = std::max(x_hi, v.x[i]);
      z_lo = std::min(z_lo, v.z[i]), z_hi = std::max(z_hi, v.z[i]);
    }
    const double span = std::max({double(x_hi - x_lo), double(z_hi - z_lo), 1e-3}) * 1.12;
    const double x0 = 0.5 * (x_lo + x_hi) - 0.5 * span, z0 = 0.5 * (z_lo + z_hi) - 0.5 * span;
    std::size_t n_in = 0, n_out = 0, n_trim = 0;
    for (PointClass c : v.cls) (c == PointClass::Inlier ? n_in : c == PointClass::Outlier ? n_out : n_trim)++;
    json tu = json::array(), tv = json::array(), tc = json::array();
    for (std::size_t i : subsample(v, thumb_points)) {
      tu.push_back(jround((v.x[i] - x0) / span, 1e-3));
      tv.push_back(jround((v.z[i] - z0) / span, 1e-3));
      tc.push_back(static_cast<int>(v.cls[i]));
    }
    json bx = json::array(), bz = json::array(), bc = json::array();
    for (std::size_t i : subsample(v, kEnlargedPoints)) {
      bx.push_back(jround(v.x[i], 1e-3));
      bz.push_back(jround(v.z[i], 1e-3));
      bc.push_back(static_cast<int>(v.cls[i]));
    }
    json cu = json::array(), cv = json::array(), cx = json::array(), cz = json::array();
    if (v.fitted) {
      for (int j = 0; j <= kCircleVertices; ++j) {
        const double a = 2 * M_PI * j / kCircleVertices;
        const double px = v.cx + v.r * std::cos(a), pz = v.cz + v.r * std::sin(a);
        cu.push_back(jround((px - x0) / span, 1e-3));
        cv.push_back(jround((pz - z0) / span, 1e-3));
        cx.push_back(jround(px, 1e-3));
        cz.push_back(jround(pz, 1e-3));
      }
    }
    const std::string label = v.fitted ? "rms " + fmtNum(v.rms * 1000, "%.1f") + " um" : "not fitted";
    profiles.push_back({{"k", k}, {"scan", v.scan}, {"fitted", v.fitted}, {"reason", v.reason},
                        {"t", std::to_string(k) + " \u00b7 " + label},
                        {"x0", x0}, {"x1", x0 + span}, {"z0", z0}, {"z1", z0 + span},
                        {"rms", v.fitted ? jnum(v.rms) : json(nullptr)}, {"r", v.fitted ? jnum(v.r) : json(nullptr)},
                        {"points", v.points}, {"inliers", n_in}, {"outliers", n_out}, {"trimmed", n_trim},
                        {"tu", tu}, {"tv", tv}, {"tc", tc}, {"cu", cu}, {"cv", cv},
                        {"bx", bx}, {"bz", bz}, {"bc", bc}, {"cx", cx}, {"cz", cz}});
  }
  const json class_names = {"inlier", "outlier", "trimmed"};  // PointClass order
  auto flatten = [](json fields, json as) {
    return json{{"type", "flatten"}, {"fields", std::move(fields)}, {"as", std::move(as)}};
  };
  auto formula = [](const std::string& as, const std::string& expr) {
    return json{{"type", "formula"}, {"as", as}, {"expr", expr}};
  };
  auto filter = [](const std::string& expr) { return json{{"type", "filter"}, {"expr", expr}}; };
  const std::string class_expr = "['inlier', 'outlier', 'trimmed'][datum.ci]";
  const int rows = static_cast<int>((views.size() + kCols - 1) / kCols);
  const int grid_h = rows * (kThumb + kGap + kTitle);
  json spec = vegaSpec(kCols * (kThumb + kGap), grid_h + 40 + kBig + 40);
  // A click on a thumbnail (its frame, points, circle or title all carry k) selects it.
  spec["signals"] = {{{"name", "sel"}, {"value", std::max(first_fitted, 0)},
                      {"on", {{{"events", "@thumb:click, @thumbpts:click, @thumbcircle:click, @thumbtitle:click"},
                               {"update", "datum.k"}}}}}};
  spec["data"] = {
      {{"name", "profiles"}, {"values", profiles}},
      {{"name", "tpoints"}, {"source", "profiles"},
       {"transform", {flatten({"tu", "tv", "tc"}, {"u", "v", "ci"}), formula("c", class_expr)}}},
      {{"name", "tcircles"}, {"source", "profiles"},
       {"transform", {flatten({"cu", "cv"}, {"u", "v"}), formula("c", "'circle'")}}},
      {{"name", "ttitles"}, {"source", "profiles"}, {"transform", {formula("c", "'title'")}}},
      {{"name", "cells"}, {"source", {"tpoints", "tcircles", "ttitles"}}},
      {{"name", "bigwin"}, {"source", "profiles"}, {"transform", {filter("datum.k === sel")}}},
      {{"name", "bigpts"}, {"source", "bigwin"},
       {"transform", {flatten({"bx", "bz", "bc"}, {"x", "z", "ci"}), formula("c", class_expr)}}},
      {{"name", "bigcircle"}, {"source", "bigwin"}, {"transform", {flatten({"cx", "cz"}, {"x", "z"})}}}};
  spec["scales"] = {{{"name", "cls"}, {"type", "ordinal"}, {"domain", class_names},
                     {"range", {"#1f5fa8", "#c92a2a", "#adb5bd"}}},
                    {{"name", "shape"}, {"type", "ordinal"}, {"domain", class_names},
                     {"range", {"circle", "cross", "triangle-down"}}}};
  spec["legends"] = {{{"fill", "cls"}, {"shape", "shape"}, {"title", "point"}, {"orient", "none"},
                      {"direction", "horizontal"}, {"legendX", 0}, {"legendY", grid_h + 8}}};
  json point_encode = {{"shape", {{"scale", "shape"}, {"field", "c"}}},
                       {"fill", {{"scale", "cls"}, {"field", "c"}}}};
  json thumb_pts = point_encode;
  thumb_pts["x"] = {{"scale", "u"}, {"field", "u"}};
  thumb_pts["y"] = {{"scale", "v"}, {"field", "v"}};
  thumb_pts["size"] = {{"signal", "datum.c === 'inlier' ? 3 : 9"}};
  json thumb = {
      {"type", "group"},
      {"name", "thumb"},
      {"from", {{"facet", {{"data", "cells"}, {"name", "cell"}, {"groupby", "k"}}}}},
      {"encode",
       {{"enter", {{"x", {{"signal", "(datum.k % " + std::to_string(kCols) + ") * " + std::to_string(kThumb + kGap)}}},
                   {"y", {{"signal", "floor(datum.k / " + std::to_string(kCols) + ") * " +
                                         std::to_string(kThumb + kGap + kTitle) + " + " + std::to_string(kTitle)}}},
                   {"width", {{"value", kThumb}}},
                   {"height", {{"value", kThumb}}},
                   {"cursor", {{"value", "pointer"}}},
                   {"fill", {{"value", "#ffffff"}}}}},
        {"update", {{"stroke", {{"signal", "datum.k === sel ? '#1f5fa8' : '#ced4da'"}}},
                    {"strokeWidth", {{"signal", "datum.k === sel ? 2.5 : 1"}}}}}}},
      {"data", {{{"name", "tpts"}, {"source", "cell"}, {"transform", {filter("datum.c !== 'circle' && datum.c !== 'title'")}}},
                {{"name", "tcircle"}, {"source", "cell"}, {"transform", {filter("datum.c === 'circle'")}}},
                {{"name", "ttitle"}, {"source", "cell"}, {"transform", {filter("datum.c === 'title'")}}}}},
      {"scales", {{{"name", "u"}, {"type", "linear"}, {"domain", {0, 1}}, {"range", {0, kThumb}}},
                  {{"name", "v"}, {"type", "linear"}, {"domain", {0, 1}}, {"range", {kThumb, 0}}}}},
      {"marks",
       {{{"type", "group"},  // clips the circle to the frame; the title stays outside
         {"encode", {{"enter", {{"width", {{"value", kThumb}}}, {"height", {{"value", kThumb}}}, {"clip", {{"value", true}}}}}}},
         {"marks",
          {{{"type", "line"}, {"name", "thumbcircle"}, {"from", {{"data", "tcircle"}}},
            {"encode", {{"enter", {{"x", {{"scale", "u"}, {"field", "u"}}}, {"y", {{"scale", "v"}, {"field", "v"}}},
                                   {"stroke", {{"value", "#f08c00"}}}, {"strokeWidth", {{"value", 1.5}}}}}}}},
           {{"type", "symbol"}, {"name", "thumbpts"}, {"from", {{"data", "tpts"}}}, {"encode", {{"enter", thumb_pts}}}}}}},
        {{"type", "text"}, {"name", "thumbtitle"}, {"from", {{"data", "ttitle"}}},
         {"encode", {{"enter", {{"x", {{"value", 0}}}, {"y", {{"value", -4}}}, {"text", {{"field", "t"}}},
                                {"fontSize", {{"value", 10}}}, {"fill", {{"value", "#1d2733"}}}}}}}}}}};
  json big_pts = point_encode;
  big_pts["x"] = {{"scale", "bx"}, {"field", "x"}};
  big_pts["y"] = {{"scale", "bz"}, {"field", "z"}};
  big_pts["size"] = {{"signal", "datum.c === 'inlier' ? 10 : 30"}};
  json big_group = {
      {"type", "group"},
      {"name", "enlarged"},
      {"encode", {{"enter", {{"x", {{"value", 60}}}, {"y", {{"value", grid_h + 60}}},
                             {"width", {{"value", kBig}}}, {"height", {{"value", kBig}}},
                             {"stroke", {{"value", "#ced4da"}}}}}}},
      {"scales", {{{"name", "bx"}, {"type", "linear"}, {"domain", {{"data", "bigwin"}, {"fields", {"x0", "x1"}}}},
                   {"range", {0, kBig}}, {"zero", false}, {"nice", false}},
                  {{"name", "bz"}, {"type", "linear"}, {"domain", {{"data", "bigwin"}, {"fields", {"z0", "z1"}}}},
                   {"range", {kBig, 0}}, {"zero", false}, {"nice", false}}}},
      // No grid: inside a group the grid would span the whole view, not the group.
      {"axes", {axis("bottom", "bx", "scanner x (mm)"), axis("left", "bz", "scanner z (mm)")}},
      {"marks",
       {{{"type", "group"},  // clips the marks, not the axes
         {"encode", {{"enter", {{"width", {{"value", kBig}}}, {"height", {{"value", kBig}}}, {"clip", {{"value", true}}}}}}},
         {"marks",
          {{{"type", "line"}, {"name", "bigcircle"}, {"from", {{"data", "bigcircle"}}},
            {"encode", {{"update", {{"x", {{"scale", "bx"}, {"field", "x"}}}, {"y", {{"scale", "bz"}, {"field", "z"}}},
                                    {"stroke", {{"value", "#f08c00"}}}, {"strokeWidth", {{"value", 2}}}}}}}},
           {{"type", "symbol"}, {"name", "bigpts"}, {"from", {{"data", "bigpts"}}}, {"encode", {{"update", big_pts}}}}}}}}}};
  json big_title = {
      {"type", "text"},
      {"name", "bigtitle"},
      {"from", {{"data", "bigwin"}}},
      {"encode",
       {{"update",
         {{"x", {{"value", kBig + 90}}},
          {"y", {{"value", grid_h + 70}}},
          {"fontSize", {{"value", 12}}},
          {"lineHeight", {{"value", 18}}},
          {"fill", {{"value", "#1d2733"}}},
          {"text",
           {{"signal",
             "[datum.k + ': ' + datum.scan, datum.fitted ? 'circle r = ' + format(datum.r, '.4f') + ' mm, rms ' + "
             "format(datum.rms * 1000, '.2f') + ' um' : 'not fitted: ' + datum.reason, datum.points + ' points: ' + "
             "datum.inliers + ' inliers, ' + datum.outliers + ' outliers, ' + datum.trimmed + ' trimmed', "
             "'(click a thumbnail to show it here)']"}}}}}}}};
  spec["marks"] = {thumb, big_group, big_title};
  return spec;
}

/// The positions and orientation glyphs of the pose coverage, in the robot base frame.
struct CoveragePoint {
  Eigen::Vector3d p, tip;  ///< position, end of the orientation glyph
  std::string status, scan;
  std::size_t i = 0;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

AlignedVector<CoveragePoint> coverage(const CalibrationResult& r, const Dataset* ds, double* glyph) {
  AlignedVector<CoveragePoint> pts;
  const Eigen::Isometry3d T = rigidPart(r.matrix);
  const bool with_poses = ds && ds->samples.size() == r.samples.size();
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    CoveragePoint c;
    c.i = i;
    c.scan = s.scan;
    c.status = sampleStatus(s);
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

json projectionSpec(const AlignedVector<CoveragePoint>& pts, int a, int b, bool glyphs) {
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
  spec["axes"] = {axis("bottom", "a", std::string("base ") + kName[a] + " (mm)", true),
                  axis("left", "b", std::string("base ") + kName[b] + " (mm)", true)};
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

// --- HTML parts -------------------------------------------------------------------------

std::string row(const std::string& key, const std::string& value_html) {
  return "<tr><th>" + htmlEscape(key) + "</th><td>" + value_html + "</td></tr>\n";
}

std::string vec3(const Eigen::Vector3d& v, const char* format = "%.4f") {
  return fmtNum(v.x(), format) + ", " + fmtNum(v.y(), format) + ", " + fmtNum(v.z(), format);
}

std::string statsRow(const std::string& name, const ResidualStats& s) {
  return "<tr><td>" + htmlEscape(name) + "</td><td class=\"num\">" + std::to_string(s.count) +
         "</td><td class=\"num\">" + fmtNum(s.rms) + "</td><td class=\"num\">" + fmtNum(s.mean) +
         "</td><td class=\"num\">" + fmtNum(s.max) + "</td></tr>\n";
}

/// The RMS spread (degrees) of the flange rotations about the base axes, relative to
/// their chordal mean: whether the poses cover enough orientations.
Eigen::Vector3d rotationSpreadDeg(const Dataset& ds) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const DatasetSample& s : ds.samples) sum += s.T_BE.linear();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d mean = svd.matrixU() * d * svd.matrixV().transpose();
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  for (const DatasetSample& s : ds.samples) {
    const Eigen::AngleAxisd aa(s.T_BE.linear() * mean.transpose());
    const Eigen::Vector3d v = aa.axis() * aa.angle() * kRadToDeg;
    acc += v.cwiseAbs2();
  }
  return (acc / double(std::max<std::size_t>(ds.samples.size(), 1))).cwiseSqrt();
}

struct Warning {
  bool bad = false;
  std::string text;
};

std::vector<Warning> warnings(const CalibrationResult& r, const Dataset* ds, std::optional<double> R,
                              const std::vector<ProfileView>* views) {
  std::vector<Warning> w;
  std::size_t calib = 0, used = 0, no_centre = 0, equator = 0, pole = 0;
  for (const SampleResult& s : r.samples) {
    if (s.role == Role::Calibrate) ++calib, used += s.used;
    if (!std::isfinite(s.residual)) ++no_centre;
    if (R && *R > 0 && std::isfinite(s.section_radius)) {
      equator += s.section_radius / *R > kNearEquator;
      pole += s.section_radius / *R < kNearPole;
    }
  }
  if (used < calib)
    w.push_back({used * 4 < calib * 3, std::to_string(calib - used) + " of " + std::to_string(calib) +
                                           " calibrate samples were not used (reasons in the sample table)."});
  if (no_centre > 0)
    w.push_back({false, std::to_string(no_centre) + " profile(s) gave no sphere centre (the fit failed; reasons in the sample table)."});
  if (used < kFewSamples)
    w.push_back({used < 6, "Only " + std::to_string(used) + " samples determine the transform; 20-30 well spread poses are recommended."});
  if (equator > 0)
    w.push_back({false, std::to_string(equator) + " section(s) were cut near the sphere's equator (r/R > " + fmtNum(kNearEquator, "%.2f") +
                            "): their centre's y (across the laser plane) is poorly determined; residuals dominated by scanner y point there."});
  if (pole > 0)
    w.push_back({false, std::to_string(pole) + " section(s) were cut near a pole (r/R < " + fmtNum(kNearPole, "%.2f") +
                            "): short arcs with few points give noisy centres."});
  if (r.condition_number > kHighCondition)
    w.push_back({r.condition_number > 10 * kHighCondition,
                 "The solve is weakly determined (condition number " + fmtNum(r.condition_number, "%.3g") +
                     "): add poses with more varied orientations."});
  if (r.loo_max && r.calibrate.max > 0 && *r.loo_max > 2 * r.calibrate.max)
    w.push_back({false, "The leave-one-out error (max " + fmtNum(*r.loo_max) + " mm) is more than twice the calibrate residuals (max " +
                            fmtNum(r.calibrate.max) + " mm): the result depends strongly on individual samples."});
  if (r.verify && r.verify->count > 0 && r.calibrate.rms > 0 && r.verify->rms > 2 * r.calibrate.rms)
    w.push_back({r.verify->rms > 4 * r.calibrate.rms,
                 "The verify residuals (rms " + fmtNum(r.verify->rms) + " mm) are more than twice the calibrate residuals (rms " +
                     fmtNum(r.calibrate.rms) + " mm): the calibration does not generalise to the verify poses."});
  const Eigen::Matrix3d A = r.matrix.topLeftCorner<3, 3>();
  const double ortho = (A.transpose() * A - Eigen::Matrix3d::Identity()).norm();
  if (ortho > 1e-6)
    w.push_back({false, "The transform is affine, not rigid (|A^T A - I| = " + fmtNum(ortho, "%.2g") +
                            ", method " + r.method + "): its rotation block contains scale and shear; the rigid part is shown."});
  if (ds && ds->samples.size() >= 3) {
    const Eigen::Vector3d spread = rotationSpreadDeg(*ds);
    if (spread.minCoeff() < kMinRotationSpreadDeg)
      w.push_back({false, "The flange orientations vary little about one axis (RMS spread " + vec3(spread, "%.1f") +
                              " deg about base x, y, z): the rotation about it is weakly determined."});
  }
  if (views) {
    std::size_t failed = 0;
    for (const ProfileView& v : *views) failed += !v.fitted;
    if (failed > 0) w.push_back({false, std::to_string(failed) + " profile(s) could not be fitted when redone for this report."});
  }
  bool vectors = false;
  for (const SampleResult& s : r.samples) vectors |= s.residual_vector.has_value();
  if (!vectors && !r.samples.empty())
    w.push_back({false, "This result has no per-sample residual vectors (written before spherecal 0.1 added them): "
                        "the x, y, z split is not shown. Recalibrate to get it."});
  return w;
}

std::string eulerHtml(const CalibrationResult& r, const Dataset* ds, const Eigen::Matrix3d& R) {
  std::optional<PoseConvention> conv;
  if (ds) conv = ds->convention;
  if (!conv && !r.pose_convention.empty()) {
    try {
      conv = parsePoseConvention(r.pose_convention, "pose_convention");
    } catch (const InvalidInput&) {
    }
  }
  const PoseConvention c = conv.value_or(PoseConvention::Kuka);
  if (c == PoseConvention::Matrix) return "";  // the matrix is shown already
  const std::vector<std::string> cols = rotationColumns(c);
  const std::vector<double> values = rotationToValues(c, R);
  const bool radians = c == PoseConvention::Ur;
  const bool quaternion = c == PoseConvention::Quaternion || c == PoseConvention::QuaternionXyzw;
  std::string text;
  for (std::size_t k = 0; k < cols.size() && k < values.size(); ++k)
    text += (k ? ", " : "") + cols[k] + " = " + fmtNum(values[k], quaternion || radians ? "%.6f" : "%.4f");
  if (!quaternion) text += radians ? " rad" : " deg";
  std::string name = "rotation in the robot's convention (" + toString(c) + ")";
  if (!conv) name = "Euler angles (not recorded: shown as kuka, R = Rz(a) Ry(b) Rx(c))";
  std::string out = row(name, htmlEscape(text));
  if (quaternion) {  // quaternion robots (ABB) also show Euler ZYX on their pendants
    const std::vector<double> zyx = rotationToValues(PoseConvention::Kuka, R);
    out += row("Euler ZYX (R = Rz Ry Rx), deg", fmtNum(zyx[0]) + ", " + fmtNum(zyx[1]) + ", " + fmtNum(zyx[2]));
  }
  return out;
}

std::string summaryHtml(const CalibrationResult& r, const Dataset* ds) {
  const Eigen::Isometry3d rigid = rigidPart(r.matrix);
  Eigen::Quaterniond q(rigid.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  std::string h = "<div class=\"grid\"><div><table>\n";
  h += row("setup", htmlEscape(toString(r.setup)) + (r.setup == Setup::EyeToHand ? " (scanner fixed, sphere on the flange)"
                                                                                  : " (scanner on the flange, sphere fixed)"));
  h += row("method", htmlEscape(r.method.empty() ? "unknown" : r.method));
  for (const ModelScore& m : r.models)
    if (m.chosen) h += row("chosen model", htmlEscape(m.name));
  h += row("transform", "scanner &rarr; " + parentFrame(r) + " (T_" + (r.setup == Setup::EyeToHand ? "BC" : "EC") + "), mm");
  h += row("translation (mm)", vec3(rigid.translation()));
  if (r.sigma_translation_mm) h += row("σ translation (mm)", vec3(*r.sigma_translation_mm));
  h += row("quaternion (qw, qx, qy, qz)", fmtNum(q.w(), "%.6f") + ", " + fmtNum(q.x(), "%.6f") + ", " + fmtNum(q.y(), "%.6f") +
                                               ", " + fmtNum(q.z(), "%.6f"));
  h += eulerHtml(r, ds, rigid.linear());
  if (r.sigma_rotation_deg) h += row("σ rotation (deg, about " + parentFrame(r) + " x, y, z)", vec3(*r.sigma_rotation_deg, "%.5f"));
  h += row(std::string("sphere centre ") + (r.setup == Setup::EyeToHand ? "p_E" : "p_B") + " (mm)",
           vec3(r.sphere_center) + (r.sphere_center_estimated ? " (estimated)" : " (given)"));
  if (r.sigma_sphere_center_mm && r.sphere_center_estimated)
    h += row("σ sphere centre (mm)", vec3(*r.sigma_sphere_center_mm));
  if (auto R = sphereRadius(r, ds)) h += row("sphere radius R (mm)", fmtNum(*R));
  h += row("condition number", fmtNum(r.condition_number, "%.3g"));
  if (r.acquired) h += row("acquired", htmlEscape(*r.acquired));
  h += "</table></div><div>\n<table class=\"matrix\"><caption class=\"note\">matrix (scanner &rarr; " + parentFrame(r) +
       ", mm)</caption>\n";
  for (int i = 0; i < 4; ++i) {
    h += "<tr>";
    for (int j = 0; j < 4; ++j) h += "<td>" + fmtNum(r.matrix(i, j), j == 3 ? "%.4f" : "%.7f") + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n<table><tr><th>residuals (mm)</th><th>count</th><th>rms</th><th>mean</th><th>max</th></tr>\n";
  h += statsRow("calibrate", r.calibrate);
  if (r.verify) h += statsRow("verify", *r.verify);
  if (r.loo_mean || r.loo_max)
    h += "<tr><td>leave-one-out</td><td></td><td></td><td class=\"num\">" + fmtNum(r.loo_mean.value_or(NAN)) +
         "</td><td class=\"num\">" + fmtNum(r.loo_max.value_or(NAN)) + "</td></tr>\n";
  h += "</table>\n</div></div>\n";
  return h;
}

std::string sampleTable(const CalibrationResult& r, std::optional<double> R) {
  std::string h = "<table><tr><th>#</th><th>scan</th><th>role</th><th>status</th><th>r (mm)</th><th>r/R</th>"
                  "<th>residual (mm)</th><th>threshold (mm)</th><th>weight</th><th>reason</th></tr>\n";
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const SampleResult& s = r.samples[i];
    h += "<tr><td class=\"num\">" + std::to_string(i) + "</td><td class=\"mono\">" + htmlEscape(s.scan) + "</td><td>" +
         htmlEscape(toString(s.role)) + "</td><td>" + htmlEscape(sampleStatus(s)) + "</td><td class=\"num\">" +
         fmtNum(s.section_radius, "%.3f") + "</td><td class=\"num\">" +
         (R && *R > 0 ? fmtNum(s.section_radius / *R, "%.3f") : "\u2013") + "</td><td class=\"num\">" +
         fmtNum(s.residual) + "</td><td class=\"num\">" + (s.threshold ? fmtNum(*s.threshold) : "\u2013") +
         "</td><td class=\"num\">" + fmtNum(s.weight, "%.3g") + "</td><td>" + htmlEscape(s.reason) + "</td></tr>\n";
  }
  return h + "</table>\n";
}

}  // namespace

std::string renderCalibrationReport(const CalibrationResult& r, const Dataset* ds, const ReportOptions& options) {
  const std::optional<double> R = sphereRadius(r, ds);
  std::optional<std::vector<ProfileView>> views;
  if (ds) views = profileViews(r, *ds);
  const std::string name = !r.dataset.empty() ? r.dataset : ds ? ds->manifest_path.string() : std::string("calibration");
  HtmlPage page(options.title.empty() ? "Calibration report: " + name : options.title);

  std::string& b = page.body;
  if (!options.back_link.empty()) b += "<nav><a href=\"" + htmlEscape(options.back_link) + "\">&larr; index</a></nav>\n";
  b += "<h1>" + htmlEscape(page.title) + "</h1>\n";
  b += "<p class=\"sub\">" + htmlEscape(toString(r.setup)) + ", method " + htmlEscape(r.method.empty() ? "unknown" : r.method) +
       ", " + std::to_string(r.samples.size()) + " samples, lengths in mm" +
       (r.tool_version.empty() ? "" : ", spherecal " + htmlEscape(r.tool_version)) + "</p>\n";
  b += "<nav class=\"screen-only\"><a href=\"#summary\">summary</a><a href=\"#residuals\">residuals</a>"
       "<a href=\"#radius\">section radius</a><a href=\"#profiles\">profiles</a><a href=\"#coverage\">pose coverage</a>"
       "<a href=\"#samples\">samples</a></nav>\n";

  b += "<h2 id=\"summary\">Summary</h2>\n";
  const std::vector<Warning> ws = warnings(r, ds, R, views ? &*views : nullptr);
  if (ws.empty()) b += "<p class=\"okline\">No warnings: every check below passed.</p>\n";
  for (const Warning& w : ws) b += std::string("<p class=\"warn") + (w.bad ? " bad" : "") + "\">" + htmlEscape(w.text) + "</p>\n";
  for (const std::string& n : r.notes) b += "<p class=\"note\">Solver: " + htmlEscape(n) + ".</p>\n";
  b += summaryHtml(r, ds);

  b += "<h2 id=\"residuals\">Residuals per sample</h2>\n";
  b += page.plot("plot-residuals", residualSpec(r, R).dump(),
                 "Residual e_i = |predicted - measured sphere centre| (mm) per sample, by status; black ticks: the "
                 "threshold each residual was held against (ticks clipped at the top lie above the range shown). Hover "
                 "a bar for the scan and the reason of a rejection; pale full-height bars: no centre measured.");
  bool vectors = false;
  for (const SampleResult& s : r.samples) vectors |= s.residual_vector.has_value();
  if (vectors)
    b += page.plot("plot-components", componentSpec(r).dump(),
                   "The residual vector split in scanner x (along the laser line), y (across the laser plane) and z "
                   "(depth), mm. A y-dominated error is the signature of sections near the equator (r close to R).");

  b += "<h2 id=\"radius\">Section radius</h2>\n";
  if (R)
    b += page.plot("plot-radius", radiusSpec(r, *R).dump(),
                   "Residual (mm) against the section radius r/R of each sample (crosses at 0: no centre), over the "
                   "paper's best band (yellow, lower half) and RadiusBand's default (blue, upper half); dashed: the "
                   "simulated sphere-centre error (um, right axis) versus r/R from bench/results/fit.md.");
  else
    b += "<p class=\"note\">The sphere radius is not in this result (written before spherecal recorded it): give "
         "--dataset to plot r/R.</p>\n";

  b += "<h2 id=\"profiles\">Profiles</h2>\n";
  if (views && !views->empty()) {
    b += page.plot("plot-profiles", profileSpec(*views, options.thumbnail_points).dump(),
                   "Each profile in the laser plane (scanner x right, z up; thumbnails subsampled to " +
                       std::to_string(options.thumbnail_points) +
                       " points) with the fitted circle (orange): inliers, outliers (weight 0) and points trimmed before the "
                       "fit. Click a thumbnail to enlarge it below (all points up to " +
                       std::to_string(kEnlargedPoints) + ", mm).");
  } else {
    b += "<p class=\"note\">Per-profile panels need the scans: run <code>spherecal report RESULT --dataset MANIFEST</code>.</p>\n";
  }

  b += "<h2 id=\"coverage\">Pose coverage</h2>\n";
  double glyph = 0;
  const AlignedVector<CoveragePoint> cov = coverage(r, ds, &glyph);
  const bool glyphs = ds != nullptr;
  if (!cov.empty()) {
    const std::string what = r.setup == Setup::EyeToHand ? "Sphere centres in the robot base frame" : "Scanner positions in the robot base frame";
    const std::string glyph_text =
        glyphs ? std::string("; grey strokes (") + fmtNum(glyph, "%.0f") + " mm): the " +
                     (r.setup == Setup::EyeToHand ? "flange z axis" : "scanner z axis (viewing direction)")
               : std::string(" (give --dataset to see the orientations)");
    b += "<div class=\"grid\">\n";
    b += page.plot("plot-coverage-xy", projectionSpec(cov, 0, 1, glyphs).dump(), what + ", top view (x, y)" + glyph_text + ".");
    b += page.plot("plot-coverage-xz", projectionSpec(cov, 0, 2, glyphs).dump(), what + ", front view (x, z), mm.");
    b += page.plot("plot-coverage-yz", projectionSpec(cov, 1, 2, glyphs).dump(), what + ", side view (y, z), mm.");
    b += "</div>\n";
    if (ds && ds->samples.size() >= 3)
      b += "<p class=\"note\">Flange orientation spread (RMS about base x, y, z, relative to the mean): " +
           vec3(rotationSpreadDeg(*ds), "%.1f") + " deg.</p>\n";
  } else {
    b += "<p class=\"note\">Eye-in-hand: the positions need the robot poses: give --dataset.</p>\n";
  }

  if (!r.models.empty()) {
    b += "<h2 id=\"models\">Model comparison</h2>\n";
    b += page.plot("plot-models", modelSpec(r).dump(),
                   "Leave-one-out prediction error of each candidate model (mm; bar: mean, tick: max); dark: the chosen model.");
  }

  b += "<h2 id=\"samples\">Samples</h2>\n" + sampleTable(r, R);
  b += "<p class=\"note\">Generated by spherecal " + htmlEscape(version()) + " from " + htmlEscape(name) +
       ". Plots drawn by Vega 5 (inlined); the file needs no network.</p>\n";
  return page.render(options.vega_dir.empty() ? defaultVegaDir() : options.vega_dir);
}

void writeCalibrationReport(const CalibrationResult& result, const Dataset* dataset, const std::filesystem::path& path,
                            const ReportOptions& options) {
  writeFileAtomic(path, renderCalibrationReport(result, dataset, options));
}

}  // namespace spherecal
