// libFuzzer harness: the runtime configuration file (sdtk run --config), harness.h. The
// security section's folder is only named here; its files are read when a node starts.
#include "harness.h"
#include "sdtk/runtime/nodes.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "runtime.yaml",
                                     [](const std::string& path) { sdtk::runtime::load_node_config(path); });
}
