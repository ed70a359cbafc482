// libFuzzer harness: the fit.json reader of sdtk compare --uncertainty, harness.h.
#include "harness.h"
#include "sdtk/discretize/margins.h"
#include "sdtk/lab/qball_designs.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "fit.json", [](const std::string& path) {
    sdtk::uncertainty_from_fit(path, sdtk::lab::qball_parameter_names());
  });
}
