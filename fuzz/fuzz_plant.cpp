// libFuzzer harness: the plant file reader (sdtk c2d/lqr/h2 --plant), harness.h.
#include "harness.h"
#include "sdtk/model/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "plant.yaml", [](const std::string& path) {
    if (sdtk::is_generalized_plant_file(path)) return;
    sdtk::load_state_space(path);
  });
}
