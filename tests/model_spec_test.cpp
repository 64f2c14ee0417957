// The --model SPEC grammar (services/cli/model_spec): parsing, family lookup and the checks that
// run before anything is fitted, on the inputs fuzz/model_spec_fuzz found
// (fuzz/corpus/model_spec_fuzz/finding-*).
#include "services/cli/model_spec.hpp"

#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "core/io_data.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services::cli {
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
    const ModelSpec spec = ParseModelSpec(text);
    FindModelFamily(spec).check(spec, data);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ModelSpec, ParsesFamilyAndOrders) {
  const ModelSpec spec = ParseModelSpec("bj:3,3,4,4,1");
  EXPECT_EQ(spec.family, "bj");
  EXPECT_EQ(spec.orders, (std::vector<int>{3, 3, 4, 4, 1}));
  EXPECT_FALSE(spec.has_options);
  EXPECT_TRUE(ParseModelSpec("ss:8,horizon=15").has_options);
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
}  // namespace rigloop::services::cli
