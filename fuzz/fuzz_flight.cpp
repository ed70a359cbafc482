// libFuzzer harness: the flight file (sdtk run attitude/position --flight), harness.h. Its
// loops name controller files relative to it: six valid ones (the right sizes, Ts = 1 / the
// default rates) lie beside the input as pitch.yaml ... altitude.yaml, so that mutations get
// past the loops into the rates, compensation, limits and fallback sections.
#include "harness.h"
#include "sdtk/runtime/flight.h"

namespace {
void write_loop_controllers() {
  using sdtk::runtime::kFlightLoopInputs;
  using sdtk::runtime::kFlightLoops;
  for (std::size_t i = 0; i < kFlightLoops.size(); ++i) {
    sdtk::ControllerFile c;
    const int inputs = kFlightLoopInputs[i];
    c.controller.A = Eigen::MatrixXd::Constant(1, 1, 0.5);
    c.controller.B = Eigen::MatrixXd::Constant(1, inputs, 0.1);
    c.controller.C = Eigen::MatrixXd::Constant(1, 1, 0.2);
    c.controller.D = Eigen::MatrixXd::Constant(1, inputs, -0.3);
    c.controller.Ts = i < 3 ? 1.0 / 500 : 1.0 / 100;
    sdtk::save_controller((sdtk::fuzz::scratch_dir() / (std::string(kFlightLoops[i]) + ".yaml")).string(), c);
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool ready = (write_loop_controllers(), true);
  (void)ready;
  return sdtk::fuzz::read_file_input(data, size, "flight.yaml", [](const std::string& path) {
    const sdtk::runtime::FlightFile f = sdtk::runtime::load_flight(path);
    f.attitude_controller();
    f.position_controller();
  });
}
