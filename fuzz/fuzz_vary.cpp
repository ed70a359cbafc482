// libFuzzer harness: the --vary list parser of sdtk compare ("delta=10%,Kf=5%"), harness.h.
#include "harness.h"
#include "sdtk/discretize/margins.h"
#include "sdtk/lab/qball_designs.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string spec(reinterpret_cast<const char*>(data), size);
  return sdtk::fuzz::expect_typed_errors(
      [&] { sdtk::uncertainty_from_vary(spec, sdtk::lab::qball_parameter_names()); });
}
