// Tests of services/report/svg_plot (decimation keeps the extremes, escaping) and
// services/io/json_reader (what summary.json needs: objects, arrays, numbers, null, escapes).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "services/io/json_reader.hpp"
#include "services/report/svg_plot.hpp"

namespace rigloop::services {
namespace {

TEST(SvgPlot, DecimationKeepsEveryBucketsExtremesInOrder) {
  std::mt19937 rng(2);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd y(100000);
  for (Eigen::Index i = 0; i < y.size(); ++i) y[i] = normal(rng);
  y[73210] = 50.0;
  y[123] = -50.0;
  const auto keep = report::DecimationIndices(y, 1000);
  EXPECT_LE(keep.size(), 1000u);
  EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
  EXPECT_NE(std::find(keep.begin(), keep.end(), 73210), keep.end());
  EXPECT_NE(std::find(keep.begin(), keep.end(), 123), keep.end());
  EXPECT_EQ(report::DecimationIndices(y.head(10), 1000).size(), 10u);
}

TEST(SvgPlot, EscapesTextAndDrawsEachSeries) {
  EXPECT_EQ(report::XmlEscape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
  report::PlotOptions o;
  o.x_label = "time (s)";
  o.y_label = "x <mm>";
  o.log_y = true;
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(50, 0, 1);
  const Eigen::VectorXd y = (x.array() * 3).exp();
  const std::string svg = report::RenderSvgPlot(o, {{"one", x, y}, {"two", x, 2 * y, "#000", true}});
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find("x &lt;mm&gt;"), std::string::npos);
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_NE(svg.find("<circle"), std::string::npos);
  EXPECT_NE(svg.find(">one<"), std::string::npos);
  EXPECT_NE(svg.find(">two<"), std::string::npos);
}

TEST(JsonReader, ReadsASummaryLikeDocument) {
  const io::JsonValue v = io::ParseJson(
      "{\"schema\": \"rigloop.campaign/2\", \"n\": -1.5e-3, \"ok\": true, \"x\": null,\n"
      " \"list\": [1, 2, {\"k\": \"a\\\"b\\u00e9\"}], \"empty\": {}}");
  EXPECT_EQ(v.TextAt("schema"), "rigloop.campaign/2");
  EXPECT_DOUBLE_EQ(v.NumberAt("n"), -1.5e-3);
  EXPECT_TRUE(v.Find("ok")->Bool());
  EXPECT_TRUE(std::isnan(v.NumberAt("x")));
  ASSERT_EQ(v.Find("list")->items().size(), 3u);
  EXPECT_EQ(v.Find("list")->items()[2].TextAt("k"), "a\"b\xc3\xa9");
  EXPECT_EQ(v.Find("missing"), nullptr);
  EXPECT_DOUBLE_EQ(v.NumberAt("missing", 7.0), 7.0);
}

TEST(JsonReader, RefusesMalformedText) {
  for (const char* bad : {"{", "{\"a\" 1}", "[1,]", "{\"a\": 1} x", "\"abc", "tru", "{\"a\": [1 2]}"}) {
    EXPECT_THROW(io::ParseJson(bad), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace rigloop::services
