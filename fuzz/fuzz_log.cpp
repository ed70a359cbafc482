// libFuzzer harness: the streamed CSV log reader of sdtk identify (RFC 4180, byte-order
// mark, limits), read as a stand log (columns 1, 2, 3) and as a step log (columns 1, 2);
// column numbers work with and without a header row. harness.h.
#include "harness.h"
#include "sdtk/identify/log.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using sdtk::identify::LogKind;
  using sdtk::identify::LogSpec;
  const std::string path = sdtk::fuzz::write_input(data, size, "log.csv");
  LogSpec stand;
  stand.input = "2";
  stand.output = "3";
  sdtk::fuzz::expect_typed_errors([&] { sdtk::identify::read_log(path, stand).validate(); });
  LogSpec step;
  step.kind = LogKind::kStep;
  step.from_s = 0.0;
  sdtk::fuzz::expect_typed_errors([&] { sdtk::identify::read_log(path, step).validate(); });
  return 0;
}
