#include "sdtk/lab/demo.h"

#include <fmt/format.h>

#include <cmath>
#include <sstream>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/lqr.h"

namespace sdtk::lab {

std::vector<std::pair<double, double>> parse_waypoints(const std::string& text) {
  if (text == "square") return waypoint_square();
  std::vector<std::pair<double, double>> out;
  std::stringstream points(text);
  std::string point;
  while (std::getline(points, point, ';')) {
    double x, y;
    char comma, rest;
    std::stringstream ps(point);
    if (!(ps >> x >> comma >> y) || comma != ',' || (ps >> rest) || !std::isfinite(x) || !std::isfinite(y))
      throw InputError(fmt::format("--waypoints: '{}' (entry {}) is not 'x,y' in m", point, out.size() + 1));
    out.emplace_back(x, y);
  }
  if (out.empty()) throw InputError("--waypoints: no waypoint given");
  return out;
}

namespace {

StateSpace static_gain(const Eigen::MatrixXd& K, double Ts) {
  StateSpace s;
  s.A = Eigen::MatrixXd(0, 0);
  s.B = Eigen::MatrixXd(0, K.cols());
  s.C = Eigen::MatrixXd(K.rows(), 0);
  s.D = -K;
  s.Ts = Ts;
  return s;
}

StateSpace lqr_loop(const StateSpace& sub, double Ts) {
  const int n = sub.states();
  return static_gain(lqr(sub, output_weights(Eigen::MatrixXd::Identity(n, n), sub.inputs(), 1.0)).K, Ts);
}

}  // namespace

ControllerFile demo_controller(const qball::Parameters& p, DemoDesign design, double Ts) {
  ControllerFile f;
  std::vector<StateSpace> blocks;
  for (const StateSpace& sub : {qball::x_position(p), qball::y_position(p)}) {
    if (design == DemoDesign::kH2) {
      // The design compare recommends for the H2 loop: discrete H2 on the sampled plant, in the
      // current-estimator form (the command follows its measurement within tens of microseconds).
      blocks.push_back(
          h2_synthesis(sampled_h2_plant(qball::h2_position_plant(sub), Ts), DiscreteH2Form::kCurrent).controller);
    } else {
      blocks.push_back(lqr_loop(sub, Ts));
    }
  }
  blocks.push_back(lqr_loop(qball::altitude(p), Ts));
  blocks.push_back(lqr_loop(qball::yaw(p), Ts));
  f.controller = block_diagonal(blocks);
  const char* xy = design == DemoDesign::kH2
                       ? "h2 (5.81)-(5.83), discrete H2 on the sampled plant, current-estimator form"
                       : "lqr Q = I5, R = 1";
  f.provenance = {{"design", to_string(design)},
                  {"X", xy},
                  {"Y", xy},
                  {"Z", "lqr Q = I3, R = 1 about hover"},
                  {"psi", "lqr Q = I2, R = 1"},
                  {"structure", "block diagonal: inputs are the 15 QBall-X4 states, outputs its 4 commands"},
                  {"Ts", fmt::format("{}", Ts)},
                  {"command", "sdtk run demo"}};
  return f;
}

void require_qball_controller(const StateSpace& k, const std::string& file) {
  k.validate(file);
  if (!k.is_discrete())
    throw InputError(
        fmt::format("{}: Ts = 0, a continuous controller; discretize it for the lab rate first, e.g. "
                    "sdtk c2d --controller {} --Ts 0.002 --method tustin --out discrete.yaml",
                    file, file));
  if (k.inputs() != qball::kStates || k.outputs() != qball::kInputs)
    throw InputError(
        fmt::format("{}: the controller reads {} measurements and writes {} commands; the QBall-X4 plant "
                    "publishes its {} states and takes {} commands (a full controller, e.g. "
                    "sdtk run demo --save-controller FILE)",
                    file, k.inputs(), k.outputs(), qball::kStates, qball::kInputs));
}

runtime::BenchControllers bench_controllers(const qball::Parameters& p, double rate_hz) {
  if (!std::isfinite(rate_hz) || !(rate_hz > 0))
    throw InputError(fmt::format("bench: the rate {} Hz must be positive and finite", rate_hz));
  const double Ts = 1.0 / rate_hz;
  runtime::BenchControllers c;
  c.loop = demo_controller(p, DemoDesign::kH2, Ts);
  c.loop_trim = qball::hover(p).second;
  c.timed = discretize_controller(h2_synthesis(qball::h2_seed_plant(p)).controller, Ts, C2dMethod::kTustin);
  return c;
}

}  // namespace sdtk::lab
