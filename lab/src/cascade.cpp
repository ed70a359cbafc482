#include "sdtk/lab/cascade.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/error.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/lqr.h"

namespace sdtk::lab {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

StateSpace static_gain(const MatrixXd& D, double Ts) {
  return {MatrixXd::Zero(0, 0), MatrixXd::Zero(0, D.cols()), MatrixXd::Zero(D.rows(), 0), D, Ts};
}

QuadraticCost cost_of(const GeneralizedPlant& g) {
  return {g.C1.transpose() * g.C1, g.D12.transpose() * g.D12, g.C1.transpose() * g.D12};
}

// A state-feedback generalized plant (C2 = I, no noise model) with z = [W x; r u]: compare's LQR
// plant (lqr_plant) with C = W and rho = r^2.
GeneralizedPlant state_feedback_plant(const StateSpace& sys, const VectorXd& state_weights, double control_weight) {
  const StateSpace weighted{sys.A, sys.B, state_weights.asDiagonal(), MatrixXd::Zero(sys.states(), sys.inputs()), 0.0};
  return lqr_plant(weighted, control_weight * control_weight);
}

// The attitude H2 problem in the structure of (5.80)-(5.83): state [angle, rate, v, x_w], the torque
// disturbance W1 C_w1 x_w on the rate row through the filter A_w1, B_w1; every state measured with
// noise W2; z = [q angle; U2 u]. White process noise on the chain's states keeps the estimator as fast
// as the measurements allow: the controller sees e = y - [angle_ref, 0, 0], and a set-point step is a
// jump of the measured angle that a slow estimator would follow at its own pace.
GeneralizedPlant attitude_h2_plant(const StateSpace& chain, const CascadeOptions& o) {
  const qball::H2Weights w;
  const double torque_weight = o.attitude_disturbance_weight;
  GeneralizedPlant g;
  g.A = MatrixXd::Zero(4, 4);
  g.A.topLeftCorner(3, 3) = chain.A;
  g.A(1, 3) = torque_weight * w.wind_C;
  g.A(3, 3) = w.wind_A;
  // w = [w1 (filter); process noise on angle, rate, v; measurement noise (3)].
  g.B1 = MatrixXd::Zero(4, 7);
  g.B1(3, 0) = w.wind_B;
  g.B1.block(0, 1, 3, 3) = o.attitude_state_noise * MatrixXd::Identity(3, 3);
  g.B2 = MatrixXd::Zero(4, 1);
  g.B2.topRows(3) = chain.B;
  g.C1 = MatrixXd::Zero(2, 4);
  g.C1(0, 0) = o.attitude_weight;
  g.D11 = MatrixXd::Zero(2, 7);
  g.D12 = MatrixXd::Zero(2, 1);
  g.D12(1, 0) = o.attitude_control_weight;
  g.C2 = MatrixXd::Zero(3, 4);
  g.C2.leftCols(3) = MatrixXd::Identity(3, 3);
  g.D21 = MatrixXd::Zero(3, 7);
  g.D21.rightCols(3) = w.W2 * MatrixXd::Identity(3, 3);
  g.D22 = MatrixXd::Zero(3, 1);
  return g;
}

// The X (or Y) chain with the continuous inner controller k closed on e = [angle - angle_ref, rate, v]:
// states [p, p', angle, rate, v, xk], input angle_ref, C = I.
StateSpace close_inner(const StateSpace& position, const StateSpace& k) {
  const int n = 5, nk = k.states();
  MatrixXd Cy = MatrixXd::Zero(3, n);
  Cy.rightCols(3) = MatrixXd::Identity(3, 3);
  VectorXd E = VectorXd::Zero(3);
  E(0) = 1.0;
  StateSpace s;
  s.A = MatrixXd::Zero(n + nk, n + nk);
  s.A.topLeftCorner(n, n) = position.A + position.B * k.D * Cy;
  s.A.topRightCorner(n, nk) = position.B * k.C;
  s.A.bottomLeftCorner(nk, n) = k.B * Cy;
  s.A.bottomRightCorner(nk, nk) = k.A;
  s.B = MatrixXd::Zero(n + nk, 1);
  s.B.topRows(n) = -position.B * k.D * E;
  s.B.bottomRows(nk) = -k.B * E;
  s.C = MatrixXd::Identity(n + nk, n + nk);
  s.D = MatrixXd::Zero(n + nk, 1);
  return s;
}

// LQR-based output feedback of an outer loop: z = [wp p; wv p'; wu u], an acceleration disturbance on
// the velocity row (state 1), the position (state 0) measured with noise.
GeneralizedPlant outer_plant(const StateSpace& sys, const CascadeOptions& o, double command_weight) {
  const int n = sys.states();
  GeneralizedPlant g;
  g.A = sys.A;
  g.B1 = MatrixXd::Zero(n, 2);
  g.B1(1, 0) = o.acceleration_noise;
  g.B2 = sys.B;
  g.C1 = MatrixXd::Zero(3, n);
  g.C1(0, 0) = o.position_weight;
  g.C1(1, 1) = o.velocity_weight;
  g.D11 = MatrixXd::Zero(3, 2);
  g.D12 = MatrixXd::Zero(3, 1);
  g.D12(2, 0) = command_weight;
  g.C2 = MatrixXd::Zero(1, n);
  g.C2(0, 0) = 1.0;
  g.D21 = MatrixXd::Zero(1, 2);
  g.D21(0, 1) = o.position_noise;
  g.D22 = MatrixXd::Zero(1, 1);
  return g;
}

CompareDesign output_feedback_design(const std::string& name, GeneralizedPlant plant, double x0) {
  CompareDesign d;
  d.name = name;
  d.controller = h2_synthesis(plant).controller;
  d.cost = cost_of(plant);
  d.x0 = VectorXd::Zero(plant.states());
  d.x0(0) = x0;
  d.plant = std::move(plant);
  d.methods = {CompareMethod::kContinuous, CompareMethod::kZoh, CompareMethod::kTustin,
               CompareMethod::kPrewarp,    CompareMethod::kDh2, CompareMethod::kDh2Current};
  d.report_h2 = true;
  return d;
}

CompareDesign state_feedback_design(const std::string& name, GeneralizedPlant plant, double x0) {
  CompareDesign d;
  d.name = name;
  d.cost = cost_of(plant);
  d.controller = static_gain(-lqr(plant.A, plant.B2, {d.cost.Q, d.cost.R, d.cost.N}).K, 0.0);
  d.x0 = VectorXd::Zero(plant.states());
  d.x0(0) = x0;
  d.plant = std::move(plant);
  d.methods = {CompareMethod::kContinuous, CompareMethod::kZoh, CompareMethod::kDlqr, CompareMethod::kLqrd};
  return d;
}

// compare at the loop's rate alone, then the recommended controller.
LoopDesign finish_loop(CascadeLoop loop, const CompareDesign& d, double rate_hz) {
  CompareOptions co;
  co.rates_hz = {rate_hz};
  co.lab_rate_hz = rate_hz;
  co.simulation_s = 5.0;
  const Comparison c = compare({d}, co);
  const Recommendation& r = c.recommendations.at(0);
  if (!r.method)
    throw NumericalError(fmt::format("cascade: no discrete controller of the {} loop is stable at {} Hz ({})",
                                     to_string(loop), rate_hz, r.reason));
  LoopDesign l;
  l.loop = loop;
  l.plant = d.plant;
  l.controller = d.controller;
  l.method = *r.method;
  l.Ts_s = 1.0 / rate_hz;
  l.discrete = discrete_controller_for(d, l.method, l.Ts_s, c.summaries.at(0).prewarp_rad_s);
  l.reason = r.reason;
  l.spectral_radius = spectral_radius(sample_loop(d.plant, l.discrete, false));
  return l;
}

LoopDesign inner_loop(const qball::Parameters& p, CascadeLoop loop, const CascadeOptions& o) {
  const StateSpace chain = attitude_chain(p, loop);
  const std::string name = to_string(loop);
  const CompareDesign d =
      o.inner_design == InnerDesign::kH2
          ? output_feedback_design(name, attitude_h2_plant(chain, o), 0.1)
          : state_feedback_design(name,
                                  state_feedback_plant(chain, Eigen::Vector3d(o.attitude_weight, o.rate_weight, 0.0),
                                                       o.attitude_control_weight),
                                  0.1);
  LoopDesign l = finish_loop(loop, d, o.inner_rate_hz);
  l.measured_states = loop == CascadeLoop::kPitch ? std::vector<int>{2, 3, 4} : std::vector<int>{7, 8, 9};
  l.command = loop == CascadeLoop::kPitch ? "u_theta" : "u_phi";
  return l;
}

LoopDesign yaw_loop(const qball::Parameters& p, const CascadeOptions& o) {
  LoopDesign l =
      finish_loop(CascadeLoop::kYaw,
                  state_feedback_design("yaw", state_feedback_plant(qball::yaw(p), Eigen::Vector2d(1, 1), 1.0), 0.1),
                  o.inner_rate_hz);
  l.measured_states = {13, 14};
  l.command = "u_psi";
  return l;
}

LoopDesign position_loop(const qball::Parameters& p, CascadeLoop loop, const LoopDesign& inner,
                         const CascadeOptions& o) {
  const StateSpace chain = loop == CascadeLoop::kX ? qball::x_position(p) : qball::y_position(p);
  const GeneralizedPlant g = outer_plant(close_inner(chain, inner.controller), o, o.tilt_command_weight);
  LoopDesign l = finish_loop(loop, output_feedback_design(to_string(loop), g, 0.3), o.outer_rate_hz);
  l.measured_states = {loop == CascadeLoop::kX ? 0 : 5};
  l.command = loop == CascadeLoop::kX ? "theta_ref" : "phi_ref";
  return l;
}

LoopDesign altitude_loop(const qball::Parameters& p, const CascadeOptions& o) {
  const GeneralizedPlant g = outer_plant(qball::altitude(p), o, o.thrust_command_weight);
  LoopDesign l = finish_loop(CascadeLoop::kAltitude, output_feedback_design("altitude", g, 0.3), o.outer_rate_hz);
  l.measured_states = {10};
  l.command = "u_z";
  return l;
}

}  // namespace

bool is_inner(CascadeLoop loop) {
  return loop == CascadeLoop::kPitch || loop == CascadeLoop::kRoll || loop == CascadeLoop::kYaw;
}

void CascadeOptions::validate() const {
  const std::pair<const char*, double> fields[] = {{"inner_rate_hz", inner_rate_hz},
                                                   {"outer_rate_hz", outer_rate_hz},
                                                   {"attitude_weight", attitude_weight},
                                                   {"attitude_control_weight", attitude_control_weight},
                                                   {"attitude_disturbance_weight", attitude_disturbance_weight},
                                                   {"attitude_state_noise", attitude_state_noise},
                                                   {"rate_weight", rate_weight},
                                                   {"position_weight", position_weight},
                                                   {"velocity_weight", velocity_weight},
                                                   {"tilt_command_weight", tilt_command_weight},
                                                   {"thrust_command_weight", thrust_command_weight},
                                                   {"acceleration_noise", acceleration_noise},
                                                   {"position_noise", position_noise}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v) || v <= 0.0)
      throw InputError(fmt::format("cascade options: {} = {} must be finite and positive", name, v));
  if (outer_rate_hz > inner_rate_hz)
    throw InputError(fmt::format("cascade options: the outer rate {} Hz exceeds the inner rate {} Hz", outer_rate_hz,
                                 inner_rate_hz));
}

StateSpace attitude_chain(const qball::Parameters& p, CascadeLoop loop) {
  if (loop != CascadeLoop::kPitch && loop != CascadeLoop::kRoll) throw InputError("attitude_chain: pitch or roll only");
  const StateSpace s = loop == CascadeLoop::kPitch ? qball::x_position(p) : qball::y_position(p);
  return {s.A.bottomRightCorner(3, 3), s.B.bottomRows(3), MatrixXd::Identity(3, 3), MatrixXd::Zero(3, 1), 0.0};
}

StateSpace discrete_controller_for(const CompareDesign& d, CompareMethod m, double Ts, std::optional<double> prewarp) {
  const auto state_feedback = [&] {
    if (d.plant.C2.rows() != d.plant.states() || !d.plant.C2.isIdentity())
      throw InputError(fmt::format("{}: {} needs a state-feedback design (C2 = I)", d.name, to_string(m)));
    return LqrWeights{d.cost.Q, d.cost.R, d.cost.N};
  };
  switch (m) {
    case CompareMethod::kZoh: return discretize_controller(d.controller, Ts, C2dMethod::kZoh);
    case CompareMethod::kTustin: return discretize_controller(d.controller, Ts, C2dMethod::kTustin);
    case CompareMethod::kPrewarp:
      if (!prewarp || *prewarp * Ts >= std::numbers::pi)
        throw InputError(fmt::format("{}: prewarp needs a crossover below Nyquist", d.name));
      return discretize_controller(d.controller, Ts, C2dMethod::kPrewarp, {*prewarp});
    case CompareMethod::kDlqr: return static_gain(-dlqr_zoh(d.plant.A, d.plant.B2, state_feedback(), Ts).K, Ts);
    case CompareMethod::kLqrd: return static_gain(-lqrd(d.plant.A, d.plant.B2, state_feedback(), Ts).riccati.K, Ts);
    case CompareMethod::kDh2: return h2_synthesis(sampled_h2_plant(d.plant, Ts)).controller;
    case CompareMethod::kDh2Current:
      return h2_synthesis(sampled_h2_plant(d.plant, Ts), DiscreteH2Form::kCurrent).controller;
    case CompareMethod::kContinuous: break;
  }
  throw InputError(fmt::format("{}: the continuous design has no discrete controller", d.name));
}

CascadeDesign design_cascade(const qball::Parameters& p, const CascadeOptions& o) {
  p.validate("cascade parameters");
  o.validate();
  CascadeDesign c;
  c.options = o;
  c.parameters = p;
  // A failing design names its loop.
  const auto add = [&](CascadeLoop loop, const auto& design) {
    try {
      c.loops.push_back(design());
    } catch (const NumericalError& e) {
      throw NumericalError(fmt::format("cascade, {} loop: {}", to_string(loop), e.what()));
    }
  };
  add(CascadeLoop::kPitch, [&] { return inner_loop(p, CascadeLoop::kPitch, o); });
  add(CascadeLoop::kRoll, [&] { return inner_loop(p, CascadeLoop::kRoll, o); });
  add(CascadeLoop::kYaw, [&] { return yaw_loop(p, o); });
  add(CascadeLoop::kX, [&] { return position_loop(p, CascadeLoop::kX, c.loops[0], o); });
  add(CascadeLoop::kY, [&] { return position_loop(p, CascadeLoop::kY, c.loops[1], o); });
  add(CascadeLoop::kAltitude, [&] { return altitude_loop(p, o); });
  return c;
}

CompensationModel attitude_compensation_model(const CascadeDesign& d) {
  const double Ts = 1.0 / d.options.inner_rate_hz;
  const StateSpace pitch = attitude_chain(d.parameters, CascadeLoop::kPitch);
  const StateSpace roll = attitude_chain(d.parameters, CascadeLoop::kRoll);
  return {c2d(block_diagonal({pitch, roll, qball::yaw(d.parameters)}), Ts, C2dMethod::kZoh), MatrixXd()};
}

CompensationModel position_compensation_model(const CascadeDesign& d) {
  const double Ts = 1.0 / d.options.outer_rate_hz;
  std::vector<StateSpace> loops;
  MatrixXd G = MatrixXd::Zero(0, 0), Rn = MatrixXd::Zero(3, 3);
  for (CascadeLoop l : {CascadeLoop::kX, CascadeLoop::kY, CascadeLoop::kAltitude}) {
    const GeneralizedPlant& g = d.loop(l).plant;
    loops.push_back({g.A, g.B2, g.C2, MatrixXd::Zero(1, 1), 0.0});
  }
  const StateSpace continuous = block_diagonal(loops);
  G = MatrixXd::Zero(continuous.states(), 3);
  int row = 0;
  for (int i = 0; i < 3; ++i) {
    G(row + 1, i) = d.options.acceleration_noise;  // the velocity row of each loop plant
    Rn(i, i) = d.options.position_noise * d.options.position_noise;
    row += loops[i].states();
  }
  const KalmdDesign k = kalmd(continuous.A, continuous.C, {G, MatrixXd::Identity(3, 3), Rn, MatrixXd()}, Ts);
  return {c2d(continuous, Ts, C2dMethod::kZoh), k.gain.M};
}

StateSpace CascadeDesign::attitude_controller() const {
  return block_diagonal(
      {loop(CascadeLoop::kPitch).discrete, loop(CascadeLoop::kRoll).discrete, loop(CascadeLoop::kYaw).discrete});
}

StateSpace CascadeDesign::position_controller() const {
  return block_diagonal(
      {loop(CascadeLoop::kX).discrete, loop(CascadeLoop::kY).discrete, loop(CascadeLoop::kAltitude).discrete});
}

}  // namespace sdtk::lab
