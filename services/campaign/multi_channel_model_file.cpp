#include "services/campaign/multi_channel_model_file.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "core/drive_check.hpp"
#include "correction/spectral.hpp"
#include "services/campaign/model_file.hpp"
#include "services/io/json_reader.hpp"
#include "services/io/json_writer.hpp"

namespace rigloop::services {
namespace {

using io::JsonValue;

std::string Hz(double value) {
  std::ostringstream out;
  out << value << " Hz";
  return out.str();
}

std::string List(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return "[" + out + "]";
}

// The members of one object of model.json, read with messages that name the path of the value.
class Reader {
 public:
  Reader(const JsonValue& value, std::string source, std::string path)
      : value_(value), source_(std::move(source)), path_(std::move(path)) {}

  [[noreturn]] void Fail(const std::string& why) const {
    throw std::invalid_argument(source_ + ": " + why);
  }
  std::string Name(const char* key) const { return "\"" + path_ + key + "\""; }

  const JsonValue& Member(const char* key) const {
    const JsonValue* v = value_.Find(key);
    if (v == nullptr) Fail("no " + Name(key));
    return *v;
  }
  bool Has(const char* key) const {
    const JsonValue* v = value_.Find(key);
    return v != nullptr && !v->is_null();
  }
  Reader Object(const char* key) const {
    const JsonValue& v = Member(key);
    if (v.type() != JsonValue::Type::kObject) Fail(Name(key) + " is not an object");
    return Reader(v, source_, path_ + key + ".");
  }
  std::string Text(const char* key) const {
    const JsonValue& v = Member(key);
    if (v.type() != JsonValue::Type::kString) Fail(Name(key) + " is not a string");
    return v.Text();
  }
  bool Flag(const char* key) const {
    const JsonValue& v = Member(key);
    if (v.type() != JsonValue::Type::kBool) Fail(Name(key) + " is not true or false");
    return v.Bool();
  }
  double Number(const char* key) const { return Finite(Member(key), Name(key)); }
  // A number that may be null (written so when it was not finite).
  double NumberOrNull(const char* key) const {
    const JsonValue& v = Member(key);
    return v.is_null() ? std::nan("") : Finite(v, Name(key));
  }
  long long Integer(const char* key, long long low, long long high) const {
    const double x = Number(key);
    if (x != std::floor(x) || x < static_cast<double>(low) || x > static_cast<double>(high)) {
      Fail(Name(key) + " must be an integer in [" + std::to_string(low) + ", " +
           std::to_string(high) + "]");
    }
    return static_cast<long long>(x);
  }
  std::vector<std::string> Texts(const char* key) const {
    const JsonValue& v = Member(key);
    if (v.type() != JsonValue::Type::kArray) Fail(Name(key) + " is not an array of strings");
    std::vector<std::string> out;
    for (const JsonValue& item : v.items()) {
      if (item.type() != JsonValue::Type::kString) Fail(Name(key) + " holds a non-string");
      out.push_back(item.Text());
    }
    return out;
  }
  Eigen::VectorXd Vector(const char* key) const { return Numbers(Member(key), Name(key)); }
  // An array of rows of numbers, all of one length (0 x 0 for []).
  Eigen::MatrixXd Matrix(const char* key) const { return Rows(Member(key), Name(key)); }
  // An array of `outer` arrays of `inner` arrays of numbers.
  std::vector<std::vector<Eigen::VectorXd>> Cube(const char* key, std::size_t outer,
                                                 std::size_t inner) const {
    const JsonValue& v = Member(key);
    const std::string name = Name(key);
    if (v.type() != JsonValue::Type::kArray || v.items().size() != outer) {
      Fail(name + " must hold " + std::to_string(outer) + " arrays (one per controlled channel)");
    }
    std::vector<std::vector<Eigen::VectorXd>> out(outer);
    for (std::size_t r = 0; r < outer; ++r) {
      const JsonValue& row = v.items()[r];
      if (row.type() != JsonValue::Type::kArray || row.items().size() != inner) {
        Fail(name + "[" + std::to_string(r) + "] must hold " + std::to_string(inner) +
             " arrays (one per drive)");
      }
      for (const JsonValue& bins : row.items()) out[r].push_back(Numbers(bins, name));
    }
    return out;
  }

 private:
  double Finite(const JsonValue& v, const std::string& name) const {
    if (v.type() != JsonValue::Type::kNumber || !std::isfinite(v.Number())) {
      Fail(name + " is not a finite number");
    }
    return v.Number();
  }
  Eigen::VectorXd Numbers(const JsonValue& v, const std::string& name) const {
    if (v.type() != JsonValue::Type::kArray) Fail(name + " is not an array of numbers");
    Eigen::VectorXd out(static_cast<Eigen::Index>(v.items().size()));
    for (std::size_t i = 0; i < v.items().size(); ++i) {
      out[static_cast<Eigen::Index>(i)] = Finite(v.items()[i], name + " holds a value that");
    }
    return out;
  }
  Eigen::MatrixXd Rows(const JsonValue& v, const std::string& name) const {
    if (v.type() != JsonValue::Type::kArray) Fail(name + " is not a matrix (an array of rows)");
    const auto rows = static_cast<Eigen::Index>(v.items().size());
    Eigen::MatrixXd m;
    for (Eigen::Index r = 0; r < rows; ++r) {
      const Eigen::VectorXd row = Numbers(v.items()[static_cast<std::size_t>(r)], name);
      if (r == 0) m.resize(rows, row.size());
      if (row.size() != m.cols()) Fail(name + " has rows of different lengths");
      m.row(r) = row.transpose();
    }
    return m;
  }

  const JsonValue& value_;
  std::string source_;
  std::string path_;
};

void WriteStateSpace(io::JsonWriter& json, const core::StateSpaceModel& m) {
  json.BeginObject();
  json.Field("order", static_cast<std::int64_t>(m.order()));
  json.Key("A").Matrix(m.a());
  json.Key("B").Matrix(m.b());
  json.Key("C").Matrix(m.c());
  json.Key("D").Matrix(m.d());
  json.EndObject();
}

// G of a state-space model of n_r x n_d, with its sample period `ts`.
core::StateSpaceModel ReadStateSpace(const Reader& r, Eigen::Index nr, Eigen::Index nd,
                                     double ts) {
  const long long n = r.Integer("order", 1, 100000);
  Eigen::MatrixXd a = r.Matrix("A"), b = r.Matrix("B"), c = r.Matrix("C"), d = r.Matrix("D");
  if (a.rows() != n || a.cols() != n || b.rows() != n || b.cols() != nd || c.rows() != nr ||
      c.cols() != n || d.rows() != nr || d.cols() != nd) {
    std::ostringstream why;
    why << r.Name("") << ": A " << a.rows() << " x " << a.cols() << ", B " << b.rows() << " x "
        << b.cols() << ", C " << c.rows() << " x " << c.cols() << ", D " << d.rows() << " x "
        << d.cols() << " do not make a model of order " << n << " from " << nd
        << " drives to " << nr << " controlled channels";
    r.Fail(why.str());
  }
  return core::StateSpaceModel(std::move(a), std::move(b), std::move(c), std::move(d), {}, {}, ts);
}

}  // namespace

correction::MatrixResponseFn MultiChannelModel::Response() const {
  if (method == MultiChannelMethod::kFrf) return correction::TabulatedMatrixResponse(h1);
  correction::MatrixResponseFn full = correction::StateSpaceMatrixResponse(state_space);
  if (!(low_band_hz > 0)) return full;
  // The low band's model runs at fs / d: its omega is d times the full rate's (clamped at its
  // Nyquist frequency, where the blend's weight is 0 anyway).
  const core::StateSpaceModel low = low_band;
  const int d = low_band_decimation;
  const correction::MatrixResponseFn low_g = [low, d](const Eigen::VectorXd& omega) {
    return low.FrequencyResponse((omega * static_cast<double>(d)).cwiseMin(std::numbers::pi));
  };
  const double split = low_band_hz;
  const double fs = sample_rate_hz;
  const correction::WeightFn low_weight = [split, fs](const Eigen::VectorXd& omega) {
    const Eigen::VectorXd f = omega * (fs / (2.0 * std::numbers::pi));
    return correction::CosineBandMask(f, 0.0, 0.5 * split, 0.5 * split);
  };
  return correction::BlendedMatrixResponse(low_g, low_weight, full);
}

correction::WeightFn MultiChannelModel::Weight(double threshold) const {
  if (method != MultiChannelMethod::kFrf) return {};
  return correction::MultipleCoherenceWeight(h1, threshold);
}

std::string MultiChannelModelJson(const MultiChannelModel& m) {
  std::ostringstream out;
  io::JsonWriter json(out, 2);
  json.BeginObject();
  json.Field("schema", kMultiChannelModelSchema);
  json.Field("method", ToString(m.method));
  json.Field("model", m.name);
  json.Field("sample_rate_hz", m.sample_rate_hz);
  json.Field("drives", m.drives);
  json.Field("drive_units", m.drive_units);
  json.Field("controlled", m.controlled);
  json.Field("controlled_units", m.controlled_units);
  json.Key("state_space");
  if (m.method == MultiChannelMethod::kFrf) {
    json.Null();
  } else {
    WriteStateSpace(json, m.state_space);
  }
  json.Key("low_band");
  if (m.method == MultiChannelMethod::kFrf || !(m.low_band_hz > 0)) {
    json.Null();
  } else {
    json.BeginObject();
    json.Field("low_band_hz", m.low_band_hz);
    json.Field("decimation", m.low_band_decimation);
    json.Key("model");
    WriteStateSpace(json, m.low_band);
    json.EndObject();
  }
  const correction::FrfMatrixEstimate& h = m.h1;
  json.Key("h1").BeginObject();
  json.Field("segments", static_cast<std::int64_t>(h.segments));
  json.Field("frequency_hz", h.frequency_hz);
  json.Field("excited", h.excited);
  // Per controlled channel: its multiple coherence; then per controlled channel and drive the
  // real and the imaginary part of H1 over the bins.
  json.Key("multiple_coherence").BeginArray();
  for (Eigen::Index r = 0; r < h.multiple_coherence.cols(); ++r) {
    json.Value(Eigen::VectorXd(h.multiple_coherence.col(r)));
  }
  json.EndArray();
  for (const bool imaginary : {false, true}) {
    json.Key(imaginary ? "imag" : "real").BeginArray();
    for (Eigen::Index r = 0; r < h.responses(); ++r) {
      json.BeginArray();
      for (Eigen::Index d = 0; d < h.drives(); ++d) {
        Eigen::VectorXd bins(static_cast<Eigen::Index>(h.response.size()));
        for (std::size_t k = 0; k < h.response.size(); ++k) {
          const std::complex<double> g = h.response[k](r, d);
          bins[static_cast<Eigen::Index>(k)] = imaginary ? g.imag() : g.real();
        }
        json.Value(bins);
      }
      json.EndArray();
    }
    json.EndArray();
  }
  json.EndObject();
  json.Key("convergence_check").BeginObject();
  json.Field("ok", m.check.ok)
      .Field("max_factor", m.check.max_factor)
      .Field("worst_frequency_hz", m.check.worst_frequency_hz)
      .Field("checked_bins", static_cast<std::int64_t>(m.check.checked_bins))
      .Field("drive_space", m.check.drive_space)
      .Field("message", m.check.message);
  json.EndObject();
  json.Field("candidates", m.candidates);
  json.EndObject();
  return out.str();
}

MultiChannelModel ParseMultiChannelModel(const std::string& json_text, const std::string& source) {
  const JsonValue root = ParseModelObject(json_text, source);
  const Reader f(root, source, "");
  if (!f.Has("schema") && f.Has("spec")) {
    f.Fail("a single-channel campaign's model.json (" + root.TextAt("spec") +
           "), not a multi-channel one (" + kMultiChannelModelSchema + ")");
  }
  const std::string schema = f.Text("schema");
  if (schema != kMultiChannelModelSchema) {
    f.Fail("schema '" + schema + "': this rigloop reads " + kMultiChannelModelSchema);
  }
  MultiChannelModel m;
  try {
    m.method = MultiChannelMethodFromString(f.Text("method"));
  } catch (const std::invalid_argument& e) {
    f.Fail(std::string("\"method\": ") + e.what());
  }
  m.name = f.Text("model");
  m.sample_rate_hz = f.Number("sample_rate_hz");
  if (!(m.sample_rate_hz > 0)) f.Fail("\"sample_rate_hz\" must be > 0");
  m.drives = f.Texts("drives");
  m.drive_units = f.Texts("drive_units");
  m.controlled = f.Texts("controlled");
  m.controlled_units = f.Texts("controlled_units");
  for (const auto& [names, units, what] :
       {std::tuple{&m.drives, &m.drive_units, "drive"},
        std::tuple{&m.controlled, &m.controlled_units, "controlled"}}) {
    if (names->empty()) f.Fail(std::string("no ") + what + " channel named");
    if (units->size() != names->size()) {
      f.Fail(std::string("\"") + what + "_units\" must give one unit per channel");
    }
    std::set<std::string> seen;
    for (const std::string& n : *names) {
      if (n.empty()) f.Fail(std::string("an empty ") + what + " channel name");
      if (!seen.insert(n).second) f.Fail(std::string(what) + " channel '" + n + "' named twice");
    }
  }
  const auto nd = static_cast<Eigen::Index>(m.drives.size());
  const auto nr = static_cast<Eigen::Index>(m.controlled.size());
  const double ts = 1.0 / m.sample_rate_hz;
  try {
    if (m.method != MultiChannelMethod::kFrf) {
      m.state_space = ReadStateSpace(f.Object("state_space"), nr, nd, ts);
      if (f.Has("low_band")) {
        const Reader low = f.Object("low_band");
        m.low_band_hz = low.Number("low_band_hz");
        m.low_band_decimation = static_cast<int>(low.Integer("decimation", 2, 1 << 20));
        if (!(m.low_band_hz > 0 &&
              m.low_band_hz < m.sample_rate_hz / (2.0 * m.low_band_decimation))) {
          low.Fail(low.Name("low_band_hz") + " must lie in (0, " +
                   Hz(m.sample_rate_hz / (2.0 * m.low_band_decimation)) +
                   ") (the decimated rate's Nyquist frequency)");
        }
        m.low_band = ReadStateSpace(low.Object("model"), nr, nd, ts * m.low_band_decimation);
      }
    }
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    if (what.rfind(source + ":", 0) == 0) throw;
    f.Fail("the state-space model cannot be rebuilt: " + what);
  }

  const Reader h = f.Object("h1");
  correction::FrfMatrixEstimate& h1 = m.h1;
  h1.sample_rate_hz = m.sample_rate_hz;
  h1.segments = static_cast<Eigen::Index>(h.Integer("segments", 1, 1LL << 40));
  h1.frequency_hz = h.Vector("frequency_hz");
  const Eigen::Index bins = h1.frequency_hz.size();
  if (bins < 2) h.Fail(h.Name("frequency_hz") + " must hold at least 2 bins");
  const double df = h1.frequency_hz[1];
  for (Eigen::Index k = 0; k < bins; ++k) {
    const double expected = df * static_cast<double>(k);
    if (!(df > 0) || std::abs(h1.frequency_hz[k] - expected) > 1e-9 * std::max(expected, df)) {
      h.Fail(h.Name("frequency_hz") + " is not evenly spaced from 0 Hz (bin " +
             std::to_string(k) + ")");
    }
  }
  if (h1.frequency_hz[bins - 1] > 0.5 * m.sample_rate_hz * (1.0 + 1e-12)) {
    h.Fail(h.Name("frequency_hz") + " goes beyond the Nyquist frequency " +
           Hz(0.5 * m.sample_rate_hz));
  }
  h1.excited = h.Vector("excited");
  if (h1.excited.size() != bins) h.Fail(h.Name("excited") + " must hold one value per bin");
  for (Eigen::Index k = 0; k < bins; ++k) {
    if (h1.excited[k] != 0.0 && h1.excited[k] != 1.0) h.Fail(h.Name("excited") + " must be 0 or 1");
  }
  const Eigen::MatrixXd coherence = h.Matrix("multiple_coherence");  // n_r x bins
  if (coherence.rows() != nr || coherence.cols() != bins) {
    h.Fail(h.Name("multiple_coherence") + " must hold one array of " + std::to_string(bins) +
           " bins per controlled channel");
  }
  if ((coherence.array() < 0.0).any() || (coherence.array() > 1.0).any()) {
    h.Fail(h.Name("multiple_coherence") + " must lie in [0, 1]");
  }
  h1.multiple_coherence = coherence.transpose();
  const auto re = h.Cube("real", static_cast<std::size_t>(nr), static_cast<std::size_t>(nd));
  const auto im = h.Cube("imag", static_cast<std::size_t>(nr), static_cast<std::size_t>(nd));
  h1.response.assign(static_cast<std::size_t>(bins), Eigen::MatrixXcd(nr, nd));
  for (Eigen::Index r = 0; r < nr; ++r) {
    for (Eigen::Index d = 0; d < nd; ++d) {
      const Eigen::VectorXd& a = re[static_cast<std::size_t>(r)][static_cast<std::size_t>(d)];
      const Eigen::VectorXd& b = im[static_cast<std::size_t>(r)][static_cast<std::size_t>(d)];
      if (a.size() != bins || b.size() != bins) {
        h.Fail(h.Name("real") + " and " + h.Name("imag") + " must hold " + std::to_string(bins) +
               " bins per entry");
      }
      for (Eigen::Index k = 0; k < bins; ++k) {
        h1.response[static_cast<std::size_t>(k)](r, d) = {a[k], b[k]};
      }
    }
  }

  const Reader check = f.Object("convergence_check");
  m.check.ok = check.Flag("ok");
  m.check.max_factor = check.NumberOrNull("max_factor");
  m.check.worst_frequency_hz = check.NumberOrNull("worst_frequency_hz");
  m.check.checked_bins = static_cast<Eigen::Index>(check.Integer("checked_bins", 0, 1LL << 40));
  m.check.drive_space = check.Flag("drive_space");
  m.check.message = check.Text("message");
  m.candidates = f.Texts("candidates");

  // G on a grid up to Nyquist must be finite: a model that cannot be evaluated is refused here,
  // before anything is played, not when the inverse is built.
  const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(257, 0.0, std::numbers::pi);
  for (const Eigen::MatrixXcd& g : m.Response()(omega)) {
    if (g.rows() != nr || g.cols() != nd || !g.allFinite()) {
      f.Fail("the model's G is not finite on the unit circle");
    }
  }
  return m;
}

MultiChannelModel LoadMultiChannelModel(const std::string& path, const std::string& option) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(option + " " + path + ": cannot read the file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseMultiChannelModel(text.str(), option + " " + path);
}

void RequireModelFits(const MultiChannelModel& model, const std::string& source,
                      double sample_rate_hz, const std::vector<std::string>& drives,
                      const std::vector<std::string>& controlled,
                      const std::vector<std::string>& controlled_units,
                      MultiChannelMethod method) {
  const auto fail = [&source](const std::string& why) {
    throw std::invalid_argument(source + ": " + why);
  };
  if (!core::SameSampleRate(model.sample_rate_hz, sample_rate_hz)) {
    fail("the model " + model.name + " was identified at " + Hz(model.sample_rate_hz) +
         ", the rig runs at " + Hz(sample_rate_hz));
  }
  if (model.drives != drives) {
    fail("the model's drive channels are " + List(model.drives) + ", the campaign drives " +
         List(drives));
  }
  if (model.controlled != controlled) {
    fail("the model's controlled channels are " + List(model.controlled) +
         ", the settings control " + List(controlled));
  }
  for (std::size_t i = 0; i < model.drive_units.size(); ++i) {
    if (model.drive_units[i] != "m") {
      fail("drive channel '" + model.drives[i] + "' is in " + model.drive_units[i] +
           " in the model; drives are in m");
    }
  }
  for (std::size_t i = 0; i < controlled.size() && i < controlled_units.size(); ++i) {
    if (model.controlled_units[i] != controlled_units[i]) {
      fail("controlled channel '" + controlled[i] + "' is in " + model.controlled_units[i] +
           " in the model, the rig measures it in " + controlled_units[i]);
    }
  }
  if (model.method != method) {
    fail("the model is a " + ToString(model.method) + " model, the settings' method is " +
         ToString(method) + " (give --method " + ToString(model.method) +
         " or settings of that method)");
  }
}

}  // namespace rigloop::services
