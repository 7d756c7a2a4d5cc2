// SPDX-License-Identifier: BSD-3-Clause
// The text toolkit (spherecal/text.h, spherecal/io/text.h): the exact text every writer relies on.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "spherecal/io/text.h"

namespace spherecal {
namespace {

TEST(IoText, MessageNumbersArePrintfs) {
  EXPECT_EQ(formatNumber(3.14159, "%.4g"), "3.142");
  EXPECT_EQ(formatNumber(2.5, "%.1f"), "2.5");
  EXPECT_EQ(formatFixed(-0.00049, 3), "-0.000");
  EXPECT_EQ(formatFixed(1e300, 2).size(), 304u);  // longer than any fixed buffer
  EXPECT_EQ(formatSignificant(123456789.0, 4), "1.235e+08");
  EXPECT_EQ(formatSignificant(std::numeric_limits<double>::infinity(), 6), "inf");
}

// "section radius 1 R outside the section band [0.8667, 1] R" and "1.2 R > 1.2 R" read false
// (reviews): a value held against a bound gets the digits that tell them apart.
TEST(IoText, AValueAgainstItsBoundPrintsDifferentFromIt) {
  EXPECT_EQ(formatAgainst(1.0001594, 1.0, 4), "1.0002");
  EXPECT_EQ(formatAgainst(1.20022, 1.2, 4), "1.2002");
  EXPECT_EQ(formatAgainst(0.75, 0.8667, 4), "0.75");  // already apart: as formatSignificant
  EXPECT_EQ(formatAgainst(1.2, 1.2, 4), "1.2");        // equal: nothing to tell
  EXPECT_EQ(formatAgainst(1.0, std::nextafter(1.0, 2.0), 4), "1");  // 17 digits tell them apart
}

TEST(IoText, ShortestReadsBackWithFewestDigits) {
  EXPECT_EQ(formatShortest(0.1), "0.1");
  EXPECT_EQ(formatShortest(-2.821), "-2.821");
  EXPECT_EQ(formatShortest(1.0 / 3.0), "0.3333333333333333");
  EXPECT_EQ(formatShortest(100000.0), "100000");  // plain where %.17g is plain
  EXPECT_EQ(formatShortest(0.0001), "0.0001");
  EXPECT_EQ(formatShortest(1.5e-5), "1.5e-05");
  EXPECT_EQ(formatShortest(1e17), "1e+17");
  EXPECT_EQ(formatShortest(0.0), "0");
  EXPECT_EQ(formatShortest(-0.0), "-0");
  EXPECT_EQ(formatShortest(std::numeric_limits<double>::lowest()), "-1.7976931348623157e+308");
  EXPECT_EQ(formatShortest(std::numeric_limits<double>::denorm_min()), "5e-324");
  EXPECT_EQ(formatShortest(-std::numeric_limits<double>::infinity()), "-inf");
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e4, 1e4);
  for (int i = 0; i < 1000; ++i) {
    const double v = u(rng);
    SCOPED_TRACE(i);
    const std::string text = formatShortest(v);
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), v);
    EXPECT_EQ(yamlNumber(v), text);
    // Fewest digits: correctly rounded to one digit fewer, it reads back to another double.
    const int digits = static_cast<int>(std::count_if(text.begin(), text.end(), ::isdigit));
    if (std::abs(v) >= 1 && digits > 1) {
      EXPECT_NE(std::strtod(formatSignificant(v, digits - 1).c_str(), nullptr), v) << text;
    }
  }
}

TEST(IoText, CsvLinesSplitOnTheDelimiter) {
  std::vector<std::string> f;
  ASSERT_TRUE(splitCsvLine(" a , \"b,c\" ,\"say \"\"hi\"\"\",", f));
  EXPECT_EQ(f, (std::vector<std::string>{"a", "b,c", "say \"hi\"", ""}));
  ASSERT_TRUE(splitCsvLine("1;\"2;3\";x\r", f, ';'));
  EXPECT_EQ(f, (std::vector<std::string>{"1", "2;3", "x"}));
  ASSERT_TRUE(splitCsvLine("\"ab\"c d", f));
  EXPECT_EQ(f, (std::vector<std::string>{"abcd"}));
  EXPECT_FALSE(splitCsvLine("a,\"open", f));
}

TEST(IoText, YamlNumbersAndScalars) {
  EXPECT_EQ(yamlNumber(std::nan("")), ".nan");
  EXPECT_EQ(yamlNumber(-std::numeric_limits<double>::infinity()), "-.inf");
  EXPECT_EQ(yamlScalar("scans/000.pcd"), "scans/000.pcd");
  EXPECT_EQ(yamlScalar(""), "\"\"");
  EXPECT_EQ(yamlScalar("yes"), "\"yes\"");
  EXPECT_EQ(yamlScalar("12"), "\"12\"");
  EXPECT_EQ(yamlScalar("a b: \"c\"\n\x01"), "\"a b: \\\"c\\\"\\n\\x01\"");
  // Files are UTF-8: well-formed sequences are kept, any other byte (a Latin-1 path; an
  // overlong form; a surrogate; a truncated sequence) becomes \xNN, so the file stays valid.
  EXPECT_EQ(yamlScalar("caf\xc3\xa9/\xf0\x9f\x99\x82"), "\"caf\xc3\xa9/\xf0\x9f\x99\x82\"");
  EXPECT_EQ(yamlScalar("lat\xe9/d"), "\"lat\\xe9/d\"");
  EXPECT_EQ(yamlScalar("\xc0\x80"), "\"\\xc0\\x80\"");
  EXPECT_EQ(yamlScalar("\xed\xa0\x80"), "\"\\xed\\xa0\\x80\"");
  EXPECT_EQ(yamlScalar("a\xe2\x82"), "\"a\\xe2\\x82\"");
  EXPECT_EQ(yamlFlowSequence({"1", "2", "3"}), "[1, 2, 3]");
  EXPECT_EQ(yamlFlowSequence(std::vector<std::string>{}), "[]");
  EXPECT_EQ(yamlFlowSequence(Eigen::Vector3d(0.5, -1, 2), yamlNumber), "[0.5, -1, 2]");
}

TEST(IoText, CsvFieldsFollowRfc4180) {
  EXPECT_EQ(csvField("plain"), "plain");
  EXPECT_EQ(csvField("a,b"), "\"a,b\"");
  EXPECT_EQ(csvField("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csvField("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(csvField("cr\r"), "\"cr\r\"");
  std::string row;
  appendCsvRow(row, {"a", "b,c", ""});
  EXPECT_EQ(row, "a,\"b,c\",\n");
}

}  // namespace
}  // namespace spherecal
