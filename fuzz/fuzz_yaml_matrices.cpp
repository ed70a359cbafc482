// libFuzzer harness: the shared YAML layer under every matrix file, including the weights
// (--weights: Q, R, N) and noise (--noise: G, Qn, Rn, Nn) files that the CLI reads with it:
// load_yaml_file (limits, duplicate keys), check_keys, and each key as a matrix. harness.h.
#include "harness.h"
#include "sdtk/model/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "matrices.yaml", [](const std::string& path) {
    const YAML::Node root = sdtk::load_yaml_file(path);
    sdtk::check_keys(root, {"Q", "R", "N", "G", "Qn", "Rn", "Nn"}, path);
    for (const char* key : {"Q", "R", "N", "G", "Qn", "Rn", "Nn"}) sdtk::optional_matrix_from_yaml(root, key, path);
  });
}
