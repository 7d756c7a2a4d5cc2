// SPDX-License-Identifier: BSD-3-Clause
#include "yaml_input.h"

#include <set>

#include "spherecal/error.h"
#include "spherecal/io/input_file.h"
#include "spherecal/io/text.h"

namespace spherecal::detail {
namespace {

/// Aliases share nodes, so a tree of a few hundred bytes can expand exponentially when
/// walked ("billion laughs"); our files have a few hundred nodes (a result of 10,000
/// samples ~ 150,000).
constexpr std::size_t kMaxNodes = 1'000'000;
constexpr int kMaxDepth = 64;

std::string lineOf(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.is_null() ? "" : ":" + std::to_string(mark.line + 1);
}

struct TreeCheck {
  const std::string& shown;
  std::size_t nodes = 0;

  void walk(const YAML::Node& node, const std::string& path, int depth) {
    if (++nodes > kMaxNodes)
      throw InvalidInput(shown + ": more than " + std::to_string(kMaxNodes) +
                         " YAML nodes (aliases expanded): not a spherecal file");
    if (depth > kMaxDepth)
      throw InvalidInput(shown + lineOf(node) + ": " + (path.empty() ? "document" : path) +
                         ": nested deeper than " + std::to_string(kMaxDepth) + " levels");
    const std::string where = path.empty() ? "" : path + ": ";
    switch (node.Type()) {
      case YAML::NodeType::Scalar:
        if (node.Scalar().find('\0') != std::string::npos)
          throw InvalidInput(shown + lineOf(node) + ": " + where + "NUL character in value " +
                             quoteInput(node.Scalar()));
        break;
      case YAML::NodeType::Sequence: {
        std::size_t i = 0;
        for (const YAML::Node& child : node) walk(child, path + "[" + std::to_string(i++) + "]", depth + 1);
        break;
      }
      case YAML::NodeType::Map: {
        std::set<std::string> seen;
        for (const auto& kv : node) {
          if (!kv.first.IsScalar()) {
            walk(kv.first, path + "<key>", depth + 1);
            walk(kv.second, path + "<value>", depth + 1);
            continue;
          }
          const std::string& key = kv.first.Scalar();
          const std::string key_path = path.empty() ? key : path + "." + key;
          if (key.find('\0') != std::string::npos)
            throw InvalidInput(shown + lineOf(kv.first) + ": NUL character in key " + quoteInput(key));
          if (!seen.insert(key).second)
            throw InvalidInput(shown + lineOf(kv.first) + ": duplicate key " + quoteInput(key_path) +
                               " (a key may appear once)");
          walk(kv.second, key_path, depth + 1);
        }
        break;
      }
      default: break;
    }
  }
};

}  // namespace

YAML::Node parseYamlInput(const std::string& text, const std::string& shown) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const std::string line = e.mark.is_null() ? "" : ":" + std::to_string(e.mark.line + 1);
    throw InvalidInput(shown + line + ": YAML syntax error: " + escapeInput(e.msg));
  }
  // yaml-cpp reads the first document only: keys in a second one (after `---` or `...`) would be
  // dropped without a word, and a typo must not silently change a calibration.
  const std::size_t documents = yamlDocumentCount(text);
  if (documents > 1)
    throw InvalidInput(shown + ": " + std::to_string(documents) + " YAML documents (separated by --- or ... lines), expected one");
  TreeCheck{shown}.walk(root, "", 0);
  return root;
}

YAML::Node loadYamlInput(const std::filesystem::path& path, const std::string& what,
                         std::uintmax_t max_bytes) {
  return parseYamlInput(readInputFile(path, what, max_bytes, InputText::Yes), path.string());
}

}  // namespace spherecal::detail
