// SPDX-License-Identifier: BSD-3-Clause
// The report's profile panels: every profile with its fitted circle, as one Vega spec.
#include <algorithm>
#include <cmath>
#include <map>

#include "report_internal.h"

namespace spherecal::detail {
namespace {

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

}  // namespace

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
    // A scan without a finite point (a rejected sample) draws an empty panel.
    float x_lo = v.x.empty() ? 0.0f : v.x.front(), x_hi = x_lo, z_lo = v.z.empty() ? 0.0f : v.z.front(), z_hi = z_lo;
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

}  // namespace spherecal::detail
