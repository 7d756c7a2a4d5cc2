// SPDX-License-Identifier: BSD-3-Clause
// The page frame of the reports: escaping, the inlined Vega runtime, CSS and the loader.
//
// Why Vega 5 (Debian's libjs-vega) and not d3 v3 (libjs-d3): a Vega spec is data, so the
// plots are built in C++ as JSON (scales, axes with titles and units, marks) and the page
// carries no drawing code of ours beyond a 20-line loader; axes, ticks, legends and
// tooltips come from a maintained library instead of hand-drawn SVG. d3 v3 (2016, no longer
// maintained) would need each chart written in JavaScript. vega-lite, which would be
// shorter still, is not packaged in Debian 12. The cost: Debian ships Vega as separate UMD
// modules, joined here by a small AMD shim (vegaScripts).
//
// Why the library is read at generation time (not at build time into the binary): it is
// Debian's file, updated by Debian's security updates, and the reports must not need a
// rebuild for that; a missing package is a clear IoError naming the file and the package.
#include "spherecal/report/html.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "spherecal/error.h"

#ifndef SPHERECAL_VEGA_DIR
#define SPHERECAL_VEGA_DIR "/usr/share/javascript/vega"
#endif

namespace spherecal {
namespace fs = std::filesystem;

namespace {

/// Module name as required by the UMD headers -> file stem in libjs-vega, in dependency
/// order (each only needs modules above it). vega-functions requires "vega-selections"
/// (plural), which Debian ships as vega-selection.min.js.
struct VegaModule {
  const char* name;
  const char* file;
};
constexpr VegaModule kVegaModules[] = {
    {"vega-util", "vega-util"},
    {"vega-canvas", "vega-canvas"},
    {"vega-time", "vega-time"},
    {"vega-format", "vega-format"},
    {"vega-loader", "vega-loader"},
    {"vega-scale", "vega-scale"},
    {"vega-dataflow", "vega-dataflow"},
    {"vega-event-selector", "vega-event-selector"},
    {"vega-expression", "vega-expression"},
    {"vega-statistics", "vega-statistics"},
    {"vega-scenegraph", "vega-scenegraph"},
    {"vega-selections", "vega-selection"},
    {"vega-functions", "vega-functions"},
    {"vega-runtime", "vega-runtime"},
    {"vega-parser", "vega-parser"},
    {"vega-view", "vega-view"},
    {"vega-transforms", "vega-transforms"},
    {"vega-view-transforms", "vega-view-transforms"},
    {"vega-encode", "vega-encode"},
};

std::string readLibraryFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw IoError(path.string() +
                  ": cannot read the plotting library (Vega 5 from Debian's libjs-vega; install "
                  "it with scripts/install-deps or apt-get install libjs-vega, or set "
                  "SPHERECAL_VEGA_DIR to a folder holding vega-*.min.js)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// No inlined module may end its <script> element early: minified code holds "</script"
/// only inside strings, where "<\/script" means the same.
std::string scriptSafe(std::string code) {
  for (std::size_t pos = 0; (pos = code.find("</script", pos)) != std::string::npos; pos += 2)
    code.replace(pos, 2, "<\\/");
  for (std::size_t pos = 0; (pos = code.find("</SCRIPT", pos)) != std::string::npos; pos += 2)
    code.replace(pos, 2, "<\\/");
  return code;
}

const char* const kStyle = R"css(
:root { --ink: #1d2733; --muted: #5b6877; --line: #d5dbe2; --ok: #2f7d32; --warn: #b26a00;
        --bad: #b3261e; --accent: #1f5fa8; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--ink);
       margin: 0 auto; max-width: 1180px; padding: 18px 24px 48px; }
h1 { font-size: 1.6em; margin: 0.2em 0; }
h2 { font-size: 1.2em; margin: 1.6em 0 0.4em; border-bottom: 1px solid var(--line); padding-bottom: 3px; }
.sub { color: var(--muted); margin: 0 0 1em; }
nav { font-size: 0.9em; margin: 0.5em 0 1em; }
nav a { margin-right: 1em; color: var(--accent); text-decoration: none; }
table { border-collapse: collapse; margin: 0.4em 0 0.8em; font-variant-numeric: tabular-nums; }
th, td { border-bottom: 1px solid var(--line); padding: 3px 10px 3px 0; text-align: left; vertical-align: top; }
th { font-weight: 600; color: var(--muted); }
td.num { text-align: right; }
.grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(330px, 1fr)); gap: 4px 28px; }
.warn { border-left: 4px solid var(--warn); background: #fff7e8; padding: 6px 10px; margin: 4px 0; }
.warn.bad { border-left-color: var(--bad); background: #fdeeee; }
.okline { border-left: 4px solid var(--ok); background: #eef7ee; padding: 6px 10px; margin: 4px 0; }
.status-ok { color: var(--ok); font-weight: 600; }
.status-failed { color: var(--bad); font-weight: 600; }
.status-skipped { color: var(--muted); font-weight: 600; }
figure.plot { margin: 0.6em 0 1.2em; }
.vega-box svg { max-width: 100%; height: auto; }  /* scales with the window and the page */
figure.plot figcaption { color: var(--muted); font-size: 0.9em; margin-top: 2px; }
.plot-error { color: var(--bad); }
code, .mono { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: 0.92em; }
.matrix td { font-family: ui-monospace, "DejaVu Sans Mono", monospace; text-align: right; padding-right: 14px; }
.note { color: var(--muted); font-size: 0.9em; }
@media print {
  body { max-width: none; padding: 0; font-size: 10.5pt; }
  nav, .screen-only { display: none; }
  h2 { break-after: avoid; }
  figure.plot, table, .warn { break-inside: avoid; }
  a { color: inherit; text-decoration: none; }
  .grid { grid-template-columns: 1fr 1fr; }
}
)css";

// Draws every figure's spec with the SVG renderer (printable, and countable in the DOM);
// records on <html> how many plots rendered and failed, so headless tests can read it.
const char* const kLoader = R"js(
(function () {
  var figures = document.querySelectorAll("figure.plot");
  var pending = figures.length, failed = 0;
  function finish() {
    document.documentElement.setAttribute("data-plots-rendered", String(figures.length - failed));
    document.documentElement.setAttribute("data-plots-failed", String(failed));
    // The plots change the layout once drawn: a link to a section (#profiles) lands again.
    var target = location.hash && document.getElementById(location.hash.slice(1));
    if (target) target.scrollIntoView();
  }
  if (!pending) finish();
  figures.forEach(function (fig) {
    var spec, box = fig.querySelector(".vega-box");
    function fail(e) {
      failed++;
      var p = document.createElement("p");
      p.className = "plot-error";
      p.textContent = "This plot could not be drawn: " + e;
      fig.insertBefore(p, box);
      console.error("spherecal report: plot " + fig.id + ": " + e);
    }
    try {
      spec = JSON.parse(fig.querySelector("script[type='application/json']").textContent);
      new vega.View(vega.parse(spec), { renderer: "svg", container: box, hover: true })
        .runAsync()
        .catch(fail)
        .then(function () { if (--pending === 0) finish(); });
    } catch (e) {
      fail(e);
      if (--pending === 0) finish();
    }
  });
})();
)js";

}  // namespace

std::string htmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string jsonForScript(std::string_view json) {
  std::string out;
  out.reserve(json.size() + 64);
  for (std::size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '<') {
      out += "\\u003c";
    } else if (c == '>') {
      out += "\\u003e";
    } else if (c == '&') {
      out += "\\u0026";
    } else if (c == '\xE2' && i + 2 < json.size() && json[i + 1] == '\x80' &&
               (json[i + 2] == '\xA8' || json[i + 2] == '\xA9')) {
      out += json[i + 2] == '\xA8' ? "\\u2028" : "\\u2029";  // UTF-8 E2 80 A8 / A9
      i += 2;
    } else {
      out += c;
    }
  }
  return out;
}

fs::path defaultVegaDir() {
  if (const char* env = std::getenv("SPHERECAL_VEGA_DIR"); env && *env) return env;
  return SPHERECAL_VEGA_DIR;
}

namespace {

/// The runtime's parts in load order, each a script's JavaScript (vegaScripts wraps each in a
/// `<script>` element, vegaLibrary joins them into one file).
std::vector<std::string> vegaParts(const fs::path& dir) {
  std::vector<std::string> parts = {"var __spherecalVega = {};"};
  for (const VegaModule& m : kVegaModules) {
    const std::string code = scriptSafe(readLibraryFile(dir / (std::string(m.file) + ".min.js")));
    // A local AMD define: the UMD header calls define(deps, factory); dependencies are the
    // modules already loaded. `exports` and `module` are shadowed so no CommonJS branch runs.
    std::string part =
        "(function(){var exports, module, define = function (deps, factory) {"
        "var e = {}; factory.apply(null, deps.map(function (d) { return d === 'exports' ? e : "
        "__spherecalVega[d]; })); __spherecalVega['";
    part += m.name;
    part += "'] = e; }; define.amd = true;\n";
    part += code;
    part += "\n})();";
    parts.push_back(std::move(part));
  }
  // As the upstream `vega` bundle (vega/index.js): one namespace, transforms registered.
  parts.push_back("var vega = {}; Object.keys(__spherecalVega).forEach(function (k) { "
                  "Object.assign(vega, __spherecalVega[k]); }); Object.assign(vega.transforms, "
                  "__spherecalVega['vega-transforms'], __spherecalVega['vega-view-transforms'], "
                  "__spherecalVega['vega-encode']);");
  return parts;
}

}  // namespace

std::string vegaScripts(const fs::path& dir) {
  std::string out;
  for (const std::string& part : vegaParts(dir)) out += "<script>" + part + "</script>\n";
  return out;
}

std::string vegaLibrary(const fs::path& dir) {
  std::string out;
  for (const std::string& part : vegaParts(dir)) out += part + "\n";
  return out;
}

std::string HtmlPage::plot(const std::string& id, const std::string& spec_json, const std::string& caption,
                           const std::string& css_class) const {
  std::string out = "<figure class=\"plot" + (css_class.empty() ? "" : " " + htmlEscape(css_class)) +
                    "\" id=\"" + htmlEscape(id) + "\"><div class=\"vega-box\"></div>";
  out += "<script type=\"application/json\">" + jsonForScript(spec_json) + "</script>";
  out += "<figcaption>" + htmlEscape(caption) + "</figcaption></figure>\n";
  return out;
}

std::string HtmlPage::render(const fs::path& vega_dir) const {
  // first: fail before building the rest
  const std::string scripts =
      vega_src.empty() ? vegaScripts(vega_dir) : "<script src=\"" + htmlEscape(vega_src) + "\"></script>\n";
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
                    "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
                    "<meta name=\"generator\" content=\"spherecal\">\n<title>" +
                    htmlEscape(title) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
  out += body;
  out += scripts;
  out += "<script>";
  out += kLoader;
  out += "</script>\n</body></html>\n";
  return out;
}

}  // namespace spherecal
