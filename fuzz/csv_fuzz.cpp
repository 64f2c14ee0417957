// libFuzzer target: services::io::ParseCsv (the numeric CSV reader of `rigloop identify`,
// `simulate`, the data sets). Any input must parse or throw std::invalid_argument; anything else
// (another exception, a sanitizer report, a hang) is a finding. ParseCsv reads in one pass; its
// outcome must be ParseCsvByLines's (the line-by-line definition): the same message, or the
// same columns and bit-identical values, else abort.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>

#include "services/io/csv.hpp"

namespace {

using rigloop::services::io::CsvTable;

bool Same(const CsvTable& a, const CsvTable& b) {
  return a.columns == b.columns && a.values.rows() == b.values.rows() &&
         a.values.cols() == b.values.cols() &&
         std::memcmp(a.values.data(), b.values.data(),
                     static_cast<std::size_t>(a.values.size()) * sizeof(double)) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::string error, reference_error;
  CsvTable table, reference;
  try {
    table = rigloop::services::io::ParseCsv(text, "fuzz.csv");
    // The accessors the commands use next.
    for (const std::string& name : table.columns) (void)table.Column(name);
    (void)table.HasColumn("t");
  } catch (const std::invalid_argument& e) {
    error = e.what();
  }
  try {
    reference = rigloop::services::io::ParseCsvByLines(text, "fuzz.csv");
  } catch (const std::invalid_argument& e) {
    reference_error = e.what();
  }
  if (error != reference_error || (error.empty() && !Same(table, reference))) std::abort();
  return 0;
}
