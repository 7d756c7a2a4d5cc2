// SPDX-License-Identifier: BSD-3-Clause
// YamlWriter: the layout every YAML file of spherecal is written in, and what yaml-cpp reads back.
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "spherecal/io/yaml_writer.h"

namespace spherecal {
namespace {

TEST(IoYamlWriter, BlocksFlowsAndComments) {
  YamlWriter y(20);
  y.comment("a file");
  y.integer("version", 1);
  y.begin("transform", "into base");
  y.text("parent", "base");
  y.value("matrix", yamlFlowSequence({yamlNumbers({1, 0}), yamlNumbers({0.5, -2.821})}));
  y.end();
  y.begin("samples");
  y.item(YamlFlowMap().text("scan", "a b: c").flag("used", true).number("r", 0.1).str());
  y.beginItem();
  y.text("scan", "yes");
  y.value("side", yamlQuoted("+y"));
  y.end();
  y.end();
  y.value("center", yamlNumbers(Eigen::Vector3d(1, 2, 3)), "p_E");
  EXPECT_EQ(y.str(),
            "# a file\n"
            "version: 1\n"
            "transform:          # into base\n"
            "  parent: base\n"
            "  matrix: [[1, 0], [0.5, -2.821]]\n"
            "samples:\n"
            "  - {scan: \"a b: c\", used: true, r: 0.1}\n"
            "  - scan: \"yes\"\n"
            "    side: \"+y\"\n"
            "center: [1, 2, 3]   # p_E\n");  // the comment column
}

TEST(IoYamlWriter, ReadsBackBitForBit) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  std::vector<double> values = {0.1, -2.821, 1e-300, 5e-324, -0.0, 1e17, 123456.0,
                                std::numeric_limits<double>::max()};
  for (int i = 0; i < 200; ++i) values.push_back(u(rng) * std::pow(10.0, i % 9 - 4));
  const std::vector<std::string> names = {"plain", "", "a: b", "# c", "[x]", "yes", "12", "-y", "tab\there", "q\"\\"};
  YamlWriter y;
  y.value("numbers", yamlNumbers(values));
  y.begin("names");
  for (const std::string& n : names) y.item(yamlScalar(n));
  y.end();
  const YAML::Node root = YAML::Load(y.str());
  ASSERT_EQ(root["numbers"].size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    SCOPED_TRACE(values[i]);
    const double back = root["numbers"][i].as<double>();
    EXPECT_EQ(std::memcmp(&back, &values[i], sizeof back), 0);
  }
  ASSERT_EQ(root["names"].size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) EXPECT_EQ(root["names"][i].as<std::string>(), names[i]);
}

}  // namespace
}  // namespace spherecal
