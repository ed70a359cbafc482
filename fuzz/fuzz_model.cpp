// libFuzzer harness: the QBall-X4 model file reader (--model of every command), harness.h.
#include "harness.h"
#include "sdtk/model/qball_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "model.yaml", [](const std::string& path) {
    const sdtk::QballModel m = sdtk::load_qball_model(path);
    sdtk::to_json(m).dump();  // what compare and identify print about the model
  });
}
