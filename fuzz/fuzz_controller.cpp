// libFuzzer harness: the controller file reader (c2d --controller, run controller, flight
// loops), harness.h.
#include "harness.h"
#include "sdtk/model/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "controller.yaml",
                                     [](const std::string& path) { sdtk::load_controller(path); });
}
