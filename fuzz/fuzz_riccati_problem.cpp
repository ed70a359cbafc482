// libFuzzer harness: the Riccati problem file reader (sdtk care/dare --problem), harness.h.
#include "harness.h"
#include "sdtk/synthesis/riccati_problem.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "riccati_problem.yaml",
                                     [](const std::string& path) { sdtk::load_riccati_problem(path); });
}
