// libFuzzer target: services::io::ParseCsv (the numeric CSV reader of `rigloop identify`,
// `simulate`, the data sets). Any input must parse or throw std::invalid_argument; anything else
// (another exception, a sanitizer report, a hang) is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string_view>

#include "services/io/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::services::io::CsvTable table = rigloop::services::io::ParseCsv(text, "fuzz.csv");
    // The accessors the commands use next.
    for (const std::string& name : table.columns) (void)table.Column(name);
    (void)table.HasColumn("t");
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
