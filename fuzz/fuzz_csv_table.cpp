// libFuzzer harness: the runtime's CSV log reader (the demo's report, read_csv_table),
// harness.h.
#include "harness.h"
#include "sdtk/runtime/csv_log.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "table.csv", [](const std::string& path) {
    const sdtk::runtime::CsvTable t = sdtk::runtime::read_csv_table(path);
    if (!t.header.empty()) t.column(t.header.back());
  });
}
