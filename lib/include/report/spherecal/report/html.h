// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The building blocks of spherecal's self-contained HTML pages: escaping for HTML
/// text and for JSON inside `<script>`, the inlined plotting library (Vega 5 from Debian's
/// libjs-vega) and the page frame (style sheets for screen and print, the plot loader).
///
/// \code
///   spherecal::HtmlPage page("Calibration report");
///   page.body += "<h1>" + spherecal::htmlEscape(name) + "</h1>";
///   page.addPlot("residuals", spec_json_text, "Residual per sample.");  // a Vega spec
///   std::string html = page.render(spherecal::defaultVegaDir());
/// \endcode
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace spherecal {

/// Text for HTML element content and quoted attribute values: & < > " ' escaped.
std::string htmlEscape(std::string_view text);

/// JSON text made safe inside `<script type="application/json">`: `<`, `>` and `&` become
/// \u003c, \u003e, \u0026 (so no `</script>` or `<!--` can end or change the element) and
/// U+2028 / U+2029 become \u2028 / \u2029 (line terminators in older JavaScript). Only
/// characters inside JSON strings are affected there, so JSON.parse gives the same value.
std::string jsonForScript(std::string_view json_text);

/// The folder of Debian's libjs-vega (the `vega-*.min.js` modules): the one CMake found
/// at build time (SPHERECAL_VEGA_DIR), else /usr/share/javascript/vega. The environment
/// variable SPHERECAL_VEGA_DIR overrides both.
std::filesystem::path defaultVegaDir();

/// The Vega 5 runtime as inline `<script>` elements: Debian splits Vega into its modules
/// (vega-util, vega-scale, ..., each a UMD bundle); they are inlined in dependency order,
/// each given a tiny AMD `define` that wires its dependencies, and joined into one `vega`
/// object as the upstream bundle does (transforms registered). About 450 kB.
/// \throws IoError naming the missing file and the package (apt-get install libjs-vega).
std::string vegaScripts(const std::filesystem::path& vega_dir);
/// The same runtime as one JavaScript file, for pages that share it (HtmlPage::vega_src): a
/// batch report's pages load one copy beside the index instead of 450 kB each.
/// \throws IoError as vegaScripts.
std::string vegaLibrary(const std::filesystem::path& vega_dir);

/// One self-contained page: `body` is trusted HTML (escape what goes into it); each plot is
/// a Vega spec (JSON text) embedded as `<script type="application/json">` and drawn with
/// the SVG renderer into a `<figure class="plot">` with its caption.
struct HtmlPage {
  explicit HtmlPage(std::string page_title) : title(std::move(page_title)) {}
  /// The HTML of a figure for `spec_json` (escaped here), to be placed into `body`.
  /// `id` must be unique in the page and made of [a-z0-9-].
  std::string plot(const std::string& id, const std::string& spec_json, const std::string& caption,
                   const std::string& css_class = "") const;
  /// Complete document. \throws IoError when the plotting library is missing.
  std::string render(const std::filesystem::path& vega_dir) const;

  std::string title;
  std::string body;
  /// Non-empty: the plotting library is loaded from this relative URL (a file vegaLibrary
  /// wrote) instead of inlined; the page then needs that file beside it.
  std::string vega_src;
};

}  // namespace spherecal
