// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to the report room: small builders of Vega 5 spec fragments and number text, so
// each plot is written as data once (report.cpp, batch_report.cpp).
#include <cmath>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "spherecal/text.h"

namespace spherecal::detail {

using json = nlohmann::json;

/// A JSON number, or null for NaN/inf (JSON has no NaN; the specs test for null).
inline json jnum(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Rounded for the page's data (the plots need ~4 significant digits, the file stays small).
inline json jround(double v, double quantum) {
  return std::isfinite(v) ? json(std::round(v / quantum) * quantum) : json(nullptr);
}

/// printf-formatted number; "–" for NaN/inf.
inline std::string fmtNum(double v, const char* format = "%.4f") {
  return std::isfinite(v) ? formatNumber(v, format) : "\u2013";
}

/// A spec as JSON text for HtmlPage::plot. Bytes that are not UTF-8 (a Latin-1 file or folder
/// name, a result's raw scan name) become U+FFFD, as a browser shows them: the strict default
/// threw, and the report failed as an internal error.
inline std::string specText(const json& spec) { return spec.dump(-1, ' ', false, json::error_handler_t::replace); }

/// A spec skeleton: width, height, padding, SVG-friendly defaults.
inline json vegaSpec(int width, int height) {
  return json{{"$schema", "https://vega.github.io/schema/vega/v5.json"},
              {"width", width},
              {"height", height},
              {"padding", 6},
              {"autosize", {{"type", "pad"}}},
              {"config", {{"axis", {{"labelFont", "sans-serif"}, {"titleFont", "sans-serif"},
                                     {"titleFontWeight", "normal"}, {"labelFontSize", 11},
                                     {"titleFontSize", 12}, {"labelOverlap", true}}},
                          {"legend", {{"labelFont", "sans-serif"}, {"titleFont", "sans-serif"}}}}}};
}

inline json axis(const std::string& orient, const std::string& scale, const std::string& title,
                 bool grid = false) {
  return json{{"orient", orient}, {"scale", scale}, {"title", title}, {"grid", grid},
              {"gridColor", "#e6e9ee"}};
}

inline json linearScale(const std::string& name, json domain, const std::string& range,
                        bool zero = false, bool nice = true) {
  return json{{"name", name}, {"type", "linear"}, {"domain", std::move(domain)},
              {"range", range}, {"zero", zero}, {"nice", nice}};
}

/// The status colours shared by every plot (calibrate, verify, rejected, no centre).
inline json statusScale() {
  return json{{"name", "status"},
              {"type", "ordinal"},
              {"domain", {"calibrate", "verify", "rejected", "no centre"}},
              {"range", {"#1f5fa8", "#2f9e44", "#c92a2a", "#f0a8a8"}}};
}

inline json topLegend(const std::string& scale_key, const std::string& scale, const std::string& title) {
  return json{{scale_key, scale}, {"title", title}, {"orient", "top"}, {"direction", "horizontal"}};
}

}  // namespace spherecal::detail
