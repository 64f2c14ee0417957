#include "services/campaign/model_file.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "core/drive_check.hpp"
#include "services/io/json_reader.hpp"

namespace rigloop::services {
namespace {

using io::JsonValue;

class Fields {
 public:
  Fields(const JsonValue& root, std::string source) : root_(root), source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& why) const {
    throw std::invalid_argument(source_ + ": " + why);
  }
  bool Has(const char* key) const { return root_.Find(key) != nullptr; }

  double Number(const char* key) const {
    const JsonValue* v = root_.Find(key);
    if (v == nullptr) Fail(std::string("no \"") + key + "\"");
    if (v->type() != JsonValue::Type::kNumber || !std::isfinite(v->Number())) {
      Fail(std::string("\"") + key + "\" is not a finite number");
    }
    return v->Number();
  }

  // A vector of numbers; `fallback` when the key is absent and a fallback is given.
  Eigen::VectorXd Vector(const char* key, const Eigen::VectorXd* fallback = nullptr) const {
    const JsonValue* v = root_.Find(key);
    if (v == nullptr) {
      if (fallback != nullptr) return *fallback;
      Fail(std::string("no \"") + key + "\"");
    }
    return Numbers(*v, key);
  }

  // Rows of numbers, all of one length.
  Eigen::MatrixXd Matrix(const char* key) const {
    const JsonValue* v = root_.Find(key);
    if (v == nullptr) Fail(std::string("no \"") + key + "\"");
    if (v->type() != JsonValue::Type::kArray) Fail(std::string("\"") + key + "\" is not a matrix");
    const auto rows = static_cast<Eigen::Index>(v->items().size());
    Eigen::MatrixXd m;
    for (Eigen::Index r = 0; r < rows; ++r) {
      const Eigen::VectorXd row = Numbers(v->items()[static_cast<std::size_t>(r)], key);
      if (r == 0) m.resize(rows, row.size());
      if (row.size() != m.cols()) Fail(std::string("\"") + key + "\" has rows of different lengths");
      m.row(r) = row.transpose();
    }
    return m;
  }

 private:
  Eigen::VectorXd Numbers(const JsonValue& v, const char* key) const {
    if (v.type() != JsonValue::Type::kArray) {
      Fail(std::string("\"") + key + "\" is not an array of numbers (a model of one input is needed)");
    }
    Eigen::VectorXd out(static_cast<Eigen::Index>(v.items().size()));
    for (std::size_t i = 0; i < v.items().size(); ++i) {
      const JsonValue& item = v.items()[i];
      if (item.type() != JsonValue::Type::kNumber || !std::isfinite(item.Number())) {
        Fail(std::string("\"") + key + "\" holds something that is not a finite number (a model "
                                       "of one input is needed)");
      }
      out[static_cast<Eigen::Index>(i)] = item.Number();
    }
    return out;
  }

  const JsonValue& root_;
  std::string source_;
};

std::string Hz(double value) {
  std::ostringstream out;
  out << value << " Hz";
  return out.str();
}

}  // namespace

std::string WithSampleRate(const std::string& model_json, double sample_rate_hz) {
  const auto brace = model_json.find('{');
  if (brace == std::string::npos) return model_json;
  std::ostringstream out;
  out.precision(17);
  out << "{\"sample_rate_hz\":" << sample_rate_hz;
  const std::string rest = model_json.substr(brace + 1);
  if (rest.find_first_not_of(" \n\t}") != std::string::npos) out << ",";
  out << rest;
  return out.str();
}

io::JsonValue ParseModelObject(const std::string& json_text, const std::string& source) {
  JsonValue root;
  try {
    root = io::ParseJson(json_text);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": not a model.json: " + e.what());
  }
  if (root.type() != JsonValue::Type::kObject) {
    throw std::invalid_argument(source + ": not a model.json: expected a JSON object");
  }
  return root;
}

SavedModel ParseSavedModel(const std::string& json_text, const std::string& source,
                           double sample_rate_hz) {
  const JsonValue root = ParseModelObject(json_text, source);
  const Fields f(root, source);
  SavedModel model;
  model.spec = root.TextAt("spec");
  if (model.spec.empty() && root.TextAt("schema").rfind("rigloop.multi_channel_model/", 0) == 0) {
    f.Fail("a multi-channel campaign's model.json (" + root.TextAt("model") +
           "), not a single-channel one: it is for a road simulator's campaign");
  }
  if (model.spec.empty()) f.Fail("no \"spec\": not a campaign's model.json");
  if (model.spec == "frf") {
    f.Fail("the model.json of an frf campaign holds an H1 summary, no model to invert; take a "
           "parametric campaign's");
  }
  if (root.TextAt("status") == "failed") f.Fail("the model " + model.spec + " failed to fit");
  if (!f.Has("sample_rate_hz")) {
    f.Fail("no \"sample_rate_hz\": the rate the model was fitted at is not recorded");
  }
  const double rate = f.Number("sample_rate_hz");
  if (!(rate > 0)) f.Fail("\"sample_rate_hz\" must be > 0");
  if (sample_rate_hz > 0 && !core::SameSampleRate(rate, sample_rate_hz)) {
    f.Fail("the model " + model.spec + " was fitted at " + Hz(rate) + ", the rig runs at " +
           Hz(sample_rate_hz));
  }
  if (const JsonValue* fit = root.Find("fit")) {
    if (const JsonValue* validation = fit->Find("validation")) {
      model.fit = validation->NumberAt("simulation");
    }
  }
  ModelCoefficients& k = model.coefficients;
  k.ts = 1.0 / rate;
  try {
    if (f.Has("order")) {
      k.kind = ModelCoefficients::Kind::kStateSpace;
      k.ss_a = f.Matrix("A");
      k.ss_b = f.Matrix("B");
      k.ss_c = f.Matrix("C");
      k.ss_d = f.Matrix("D");
      k.ss_k = f.Matrix("K");
      k.x0 = f.Vector("x0");
      const Eigen::Index n = k.ss_a.rows();
      if (n == 0 || k.ss_a.cols() != n || k.ss_b.rows() != n || k.ss_b.cols() != 1 ||
          k.ss_c.rows() != 1 || k.ss_c.cols() != n || k.ss_d.rows() != 1 || k.ss_d.cols() != 1 ||
          k.ss_k.rows() != n || k.x0.size() != n) {
        f.Fail("the state-space matrices do not make a single-input single-output model of order " +
               std::to_string(n));
      }
    } else {
      k.kind = ModelCoefficients::Kind::kPolynomial;
      const double nk = f.Number("nk");
      if (nk < 0 || nk != std::floor(nk) || nk > 1e6) f.Fail("\"nk\" must be an integer >= 0");
      k.nk = static_cast<int>(nk);
      const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
      k.a = f.Vector("A", &one);
      k.b = f.Vector("B");
      k.c = f.Vector("C", &one);
      k.d = f.Vector("D", &one);
      k.f = f.Vector("F", &one);
    }
    // G on a grid up to Nyquist: it must be finite (a model that cannot be evaluated is refused
    // here, before anything is played, not when the inverse is built).
    const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(257, 0.0, std::numbers::pi);
    const Eigen::VectorXcd g = ModelFrequencyResponse(k)(omega);
    if (!g.allFinite()) f.Fail("the model's G is not finite on the unit circle");
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    if (what.rfind(source + ":", 0) == 0) throw;
    f.Fail("the model " + model.spec + " cannot be rebuilt: " + what);
  }
  model.json = json_text;
  while (!model.json.empty() && (model.json.back() == '\n' || model.json.back() == ' ')) {
    model.json.pop_back();
  }
  return model;
}

SavedModel LoadSavedModel(const std::string& path, double sample_rate_hz) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("--model " + path + ": cannot read the file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseSavedModel(text.str(), "--model " + path, sample_rate_hz);
}

}  // namespace rigloop::services
