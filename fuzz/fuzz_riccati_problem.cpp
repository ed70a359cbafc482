// libFuzzer harness: the Riccati problem file reader (sdtk riccati), harness.h.
#include "harness.h"
#include "sdtk/model/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "riccati_problem.yaml",
                                     [](const std::string& path) { sdtk::load_riccati_problem(path); });
}
