// libFuzzer harness: the log column mapping file (sdtk identify --config), harness.h; the
// mapping read is then applied to a small stand log with a header row, as identify does
// (column names and numbers resolved against it, scales, offsets and the time window).
#include "harness.h"
#include "sdtk/identify/log.h"

namespace {
const std::string& stand_log() {
  static const std::string path = [] {
    std::string text = "t,u,y\n";
    for (int k = 0; k < 20; ++k)
      text += std::to_string(0.01 * k) + "," + std::to_string(k % 3) + "," + std::to_string(0.5 * k) + "\n";
    return sdtk::fuzz::write_input(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), "stand.csv");
  }();
  return path;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sdtk::fuzz::read_file_input(data, size, "log_spec.yaml", [](const std::string& path) {
    const sdtk::identify::LogSpec spec = sdtk::identify::load_log_spec(path);
    sdtk::identify::read_log(stand_log(), spec);
  });
}
