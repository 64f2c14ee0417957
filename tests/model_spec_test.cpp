// The model spec grammar (core/model_spec) and the registry's checks (core/model_family) that
// run before anything is fitted, on the inputs fuzz/model_spec_fuzz found
// (fuzz/corpus/model_spec_fuzz/finding-*).
#include "core/model_spec.hpp"

#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "core/io_data.hpp"
#include "core/model_family.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::core {
namespace {

std::string CorpusFile(const std::string& name) {
  std::ifstream in(testing::SourcePath("fuzz/corpus/model_spec_fuzz/" + name), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

core::IoData Data(Eigen::Index n) {
  return core::IoData::Siso(Eigen::VectorXd::LinSpaced(n, -1.0, 1.0).array().sin(),
                            Eigen::VectorXd::LinSpaced(n, 0.0, 2.0).array().cos(), 1e-3);
}

std::string CheckError(const std::string& text, const core::IoData& data) {
  try {
    (void)CheckModelSpec(text, DataShape::Of(data));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ModelSpec, ParsesFamilyAndOrders) {
  const ModelSpec spec = ParseModelSpec("bj:3,3,4,4,1");
  EXPECT_EQ(spec.family, "bj");
  EXPECT_EQ(spec.orders, (std::vector<int>{3, 3, 4, 4, 1}));
  EXPECT_TRUE(spec.options.empty());
  const ModelSpec ss = ParseModelSpec("ss:8,horizon=15,weighting=cva");
  EXPECT_EQ(ss.orders, (std::vector<int>{8}));
  ASSERT_EQ(ss.options.size(), 2u);
  EXPECT_EQ(ss.options[0], (std::pair<std::string, std::string>{"horizon", "15"}));
  EXPECT_EQ(ss.options[1], (std::pair<std::string, std::string>{"weighting", "cva"}));
}

// The campaign's old parser read "arx:4294967300,1,1" as arx:4,1,1 (strtol into an int); the one
// grammar refuses it.
TEST(ModelSpec, OrdersBeyondIntAreRefusedNotWrapped) {
  EXPECT_NE(CheckError("arx:4294967300,1,1", Data(400)).find("is not a non-negative integer"),
            std::string::npos);
}

TEST(ModelSpec, OrdersComeBeforeOptions) {
  EXPECT_NE(CheckError("ss:horizon=15,4", Data(400)).find("after an option"), std::string::npos);
  EXPECT_NE(CheckError("ss:4,=15", Data(400)).find("has no key"), std::string::npos);
}

// Every family is known to the one registry, with the usage the help text lists.
TEST(ModelSpec, RegistryListsEveryFamily) {
  std::vector<std::string> names;
  for (const ModelFamily& f : ModelFamilies()) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"arx", "iv4", "armax", "ararx", "oe", "bj", "pem",
                                             "ss", "ssest", "hw"}));
  EXPECT_NE(ModelFamilyUsages(" | ").find("hw:nb,nf,nk"), std::string::npos);
}

// A spec is checked without data (a campaign's settings) and again against the data's shape.
TEST(ModelSpec, ChecksTheSpecAloneAndAgainstTheData) {
  EXPECT_NO_THROW(CheckModelSpec("arx:40,40,1", DataShape{}));
  EXPECT_THROW(CheckModelSpec("arx:40,40,1", DataShape{100, 1, 1}), std::invalid_argument);
  EXPECT_THROW(CheckModelSpec("ss:0", DataShape{}), std::invalid_argument);
  EXPECT_THROW(CheckModelSpec("hw:2,2,1,in=wobble", DataShape{}), std::invalid_argument);
  EXPECT_THROW(CheckModelSpec("oe:0,1,1", DataShape{}), std::invalid_argument);
  EXPECT_THROW(CheckModelSpec("arx:2,2,1", DataShape{400, 1, 2}), std::invalid_argument);
  EXPECT_NO_THROW(CheckModelSpec("ss:2", DataShape{400, 1, 2}));
}

// hw:1,1,01111111115: the samples-needed sum 2 (nb + nf + nk + ...) overflowed int (UBSan), and
// in a Release build wrapped negative, so the check passed and a fit with nk = 1.1e9 began.
TEST(ModelSpec, HammersteinWienerWithHugeDelayIsRefusedBeforeFitting) {
  const std::string text = CorpusFile("finding-hw-order-overflow");
  ASSERT_EQ(text, "hw:1,1,01111111115");
  EXPECT_EQ(CheckError(text, Data(400)),
            "model 'hw:1,1,01111111115': 400 samples are too few (need more than 2222222254)");
}

// oe:1111151111,0,1111151116: nk + nb - 1 in PolynomialOrders::MaxLag overflowed int (UBSan, found
// by the CI fuzz run). Refused as too large for the data, before anything is fitted.
TEST(ModelSpec, OeWithHugeOrdersIsRefusedBeforeFitting) {
  const std::string text = CorpusFile("finding-oe-order-overflow");
  ASSERT_EQ(text, "oe:1111151111,0,1111151116");
  EXPECT_NE(CheckError(text, Data(400)).find("too large for the data"), std::string::npos)
      << CheckError(text, Data(400));
}

TEST(ModelSpec, MalformedSpecsNameTheProblem) {
  EXPECT_NE(CheckError("arx", Data(400)).find("no 'family:' prefix"), std::string::npos);
  EXPECT_NE(CheckError("arx:1,x,1", Data(400)).find("'x' is not a non-negative integer"),
            std::string::npos);
  EXPECT_NE(CheckError("arx:1,99999999999,1", Data(400)).find("is not a non-negative integer"),
            std::string::npos);
  EXPECT_NE(CheckError("nope:1", Data(400)).find("unknown model family 'nope'"), std::string::npos);
}

}  // namespace
}  // namespace rigloop::core
