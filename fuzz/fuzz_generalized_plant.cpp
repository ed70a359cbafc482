// libFuzzer harness: the generalized plant file reader (sdtk h2 --plant), harness.h.
#include "harness.h"
#include "sdtk/model/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "generalized_plant.yaml",
                                     [](const std::string& path) { sdtk::load_generalized_plant(path); });
}
