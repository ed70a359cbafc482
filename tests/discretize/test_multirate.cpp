// The two-rate cascade (multirate.h): the lifting over the outer period against an
// independent fine-step simulation of the same loop (Boost.Odeint, exact stops at every
// event), against the single-rate sampled loop when both rates are equal, and the delay
// margins against the spectral radius on either side. Two plants: a generic position /
// attitude / actuator chain with its own numbers and the QBall-X4 X axis (3.32).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <vector>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/multirate.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/lqr.h"

namespace {

using namespace sdtk;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// x = [p, p', a, a', w]: p'' = g a, a'' = b w, w' = delta (u - w) (the QBall-X4 axis shape).
StateSpace chain(double g, double b, double delta) {
  MatrixXd A = MatrixXd::Zero(5, 5), B = MatrixXd::Zero(5, 1);
  A(0, 1) = 1.0;
  A(1, 2) = g;
  A(2, 3) = 1.0;
  A(3, 4) = b;
  A(4, 4) = -delta;
  B(4, 0) = delta;
  return {A, B, MatrixXd::Identity(5, 5), MatrixXd::Zero(5, 1), 0.0};
}

// Continuous cascade by two LQR designs, both with integral action (so both controllers have
// a state): the inner one on [a, a', w, int (a - r)], the outer one on [p, p', int p] of the
// reduced model p'' = g r (the inner loop taken as ideal). Inner inputs [a, a', w; r], outer
// inputs [p, p'], r = v.
MultirateLoop continuous_cascade(const StateSpace& axis, double inner_weight, double outer_weight) {
  const double g = axis.A(1, 2), b = axis.A(3, 4), delta = -axis.A(4, 4);
  MatrixXd Ai = MatrixXd::Zero(4, 4), Bi = MatrixXd::Zero(4, 1);
  Ai(0, 1) = 1.0;
  Ai(1, 2) = b;
  Ai(2, 2) = -delta;
  Ai(3, 0) = 1.0;
  Bi(2, 0) = delta;
  const VectorXd qi = (VectorXd(4) << inner_weight, 1.0, 0.0, inner_weight).finished();
  const MatrixXd Ki = lqr(Ai, Bi, {qi.asDiagonal(), MatrixXd::Identity(1, 1), {}}).K;
  MatrixXd Ao = MatrixXd::Zero(3, 3), Bo = MatrixXd::Zero(3, 1);
  Ao(0, 1) = 1.0;
  Ao(2, 0) = 1.0;
  Bo(1, 0) = g;
  const VectorXd qo = (VectorXd(3) << outer_weight, 1.0, 0.2 * outer_weight).finished();
  const MatrixXd Ko = lqr(Ao, Bo, {qo.asDiagonal(), MatrixXd::Identity(1, 1), {}}).K;
  MultirateLoop loop;
  loop.A = axis.A;
  loop.B = axis.B;
  loop.C_inner = MatrixXd::Identity(5, 5).middleRows(2, 3);
  loop.C_outer = MatrixXd::Identity(5, 5).topRows(2);
  loop.reference = MatrixXd::Identity(1, 1);
  // xi' = a - r, u = -Ki [a - r, a', w, xi].
  loop.inner = {MatrixXd::Zero(1, 1), (MatrixXd(1, 4) << 1, 0, 0, -1).finished(), -Ki.rightCols(1),
                (MatrixXd(1, 4) << -Ki(0), -Ki(1), -Ki(2), Ki(0)).finished(), 0.0};
  // xo' = p, v = -Ko [p, p', xo].
  loop.outer = {MatrixXd::Zero(1, 1), (MatrixXd(1, 2) << 1, 0).finished(), -Ko.rightCols(1), -Ko.leftCols(2), 0.0};
  return loop;
}

MultirateLoop sampled(const MultirateLoop& continuous, double Ti, int N, C2dMethod method) {
  MultirateLoop loop = continuous;
  loop.inner = discretize_controller(continuous.inner, Ti, method);
  loop.outer = discretize_controller(continuous.outer, N * Ti, method);
  return loop;
}

QuadraticCost unit_cost(int n, int m) { return {MatrixXd::Identity(n, n), MatrixXd::Identity(m, m), {}}; }

VectorXd offset(int n) {
  VectorXd x0 = VectorXd::Zero(n);
  x0(0) = 0.5;
  return x0;
}

const MultirateLoop& generic() {
  static const MultirateLoop loop = continuous_cascade(chain(5.0, 40.0, 20.0), 100.0, 4.0);
  return loop;
}

const MultirateLoop& qball_x() {
  static const MultirateLoop loop = continuous_cascade(qball::x_position(qball::Parameters{}), 100.0, 4.0);
  return loop;
}

// The plant state after `periods` outer periods by the lifting.
VectorXd lifted_state(const MultirateLifting& l, const VectorXd& x0, long periods) {
  VectorXd s = VectorXd::Zero(l.lifted_states());
  s.head(x0.size()) = x0;
  for (long j = 0; j < periods; ++j) s = l.Phi * s;
  return s.head(x0.size());
}

struct Case {
  double Ti;
  int N;
  C2dMethod method;
  LoopDelays delays;
};

// Inner periods of 1 to 10 ms, ratios 1 to 10, no delay, whole and fractional delays of
// either loop and of both.
std::vector<Case> cases() {
  std::vector<Case> out;
  for (const auto& [Ti, N] : std::vector<std::pair<double, int>>{{0.002, 5}, {0.001, 10}, {0.005, 2}, {0.01, 1}})
    for (C2dMethod method : {C2dMethod::kZoh, C2dMethod::kTustin})
      for (const LoopDelays& d :
           {LoopDelays{0.0, 0.0}, LoopDelays{1.37 * Ti, 0.0}, LoopDelays{2.0 * Ti, 0.0}, LoopDelays{0.0, 0.43 * N * Ti},
            LoopDelays{0.0, 1.0 * N * Ti}, LoopDelays{0.6 * Ti, 1.7 * N * Ti}})
        out.push_back({Ti, N, method, d});
  return out;
}

void check_against_simulation(const MultirateLoop& continuous, const char* name) {
  // Finite horizon of 1.5 s: the lifted sum over the same periods and Phi^K s0 are exact,
  // so the differences are the integrator's (Dormand-Prince 5(4), 1e-12 abs, 1e-10 rel per
  // step, exact stops at every event): measured 1.6e-11 (state) and 2.7e-11 (cost) relative
  // at worst over the 96 cases; 1e-9 is the tolerance.
  const int n = continuous.states(), m = continuous.inputs();
  const QuadraticCost cost = unit_cost(n, m);
  const VectorXd x0 = offset(n);
  int stable = 0;
  for (const Case& c : cases()) {
    const MultirateLoop loop = sampled(continuous, c.Ti, c.N, c.method);
    const MultirateLifting lifting = lift_multirate(loop, c.delays, cost);
    // Unstable cases run until they have grown 1e4 times, within the simulation's 1e6 limit.
    const double rho = spectral_radius(lifting);
    long periods = std::lround(1.5 / (c.N * c.Ti));
    if (rho > 1.0) periods = std::min(periods, static_cast<long>(std::log(1e4) / std::log(rho)));
    MultirateSimulationSetup s;
    s.x0 = x0;
    s.duration_s = periods * c.N * c.Ti;
    s.delays = c.delays;
    s.cost = cost;
    const MultirateSimulation sim = simulate_multirate_linear(loop, s);
    INFO(name << ": Ti " << c.Ti << " N " << c.N << " " << to_string(c.method) << " delays " << c.delays.inner_s << ", "
              << c.delays.outer_s << " s; rho " << spectral_radius(lifting));
    REQUIRE_FALSE(sim.diverged);
    const VectorXd x_lift = lifted_state(lifting, x0, periods);
    CHECK((sim.x_end - x_lift).cwiseAbs().maxCoeff() <= 1e-9 * std::max(1.0, x_lift.cwiseAbs().maxCoeff()));
    CHECK(sim.cost == Approx(multirate_cost(lifting, x0, periods)).epsilon(1e-9));
    if (rho < 1.0) ++stable;
  }
  CHECK(stable >= 20);  // of the 48 cases (generic 30, QBall-X4 28); the rest check the unstable growth
}

}  // namespace

TEST_CASE("multirate lifting: state and cost after K periods equal the fine-step simulation, generic plant",
          "[multirate]") {
  check_against_simulation(generic(), "generic");
}

TEST_CASE("multirate lifting: state and cost after K periods equal the fine-step simulation, QBall-X4 X axis",
          "[multirate]") {
  check_against_simulation(qball_x(), "qball X");
}

TEST_CASE("multirate lifting: the infinite-horizon cost equals a long simulation to 1e-6", "[multirate]") {
  for (const MultirateLoop* continuous : {&generic(), &qball_x()}) {
    const int n = continuous->states();
    const QuadraticCost cost = unit_cost(n, continuous->inputs());
    for (const auto& [Ti, N] : std::vector<std::pair<double, int>>{{0.002, 5}, {0.002, 25}, {0.004, 5}}) {
      const MultirateLoop loop = sampled(*continuous, Ti, N, C2dMethod::kTustin);
      const MultirateLifting lifting = lift_multirate(loop, {}, cost);
      const double rho = spectral_radius(lifting);
      REQUIRE(rho < 1.0);
      // Until the slowest mode has decayed by e^-16 (e^-32 in the cost): the tail is below
      // 1e-13. Measured 5e-13 (generic) to 3.3e-11 (QBall-X4) relative; 1e-6 is the tolerance.
      MultirateSimulationSetup s;
      s.x0 = offset(n);
      s.duration_s = std::ceil(-16.0 / std::log(rho)) * N * Ti;
      s.cost = cost;
      INFO("Ti " << Ti << " N " << N << " rho " << rho << " horizon " << s.duration_s << " s");
      const double simulated = simulate_multirate_linear(loop, s).cost, exact = multirate_cost(lifting, s.x0);
      CHECK(simulated == Approx(exact).epsilon(1e-6));
    }
  }
}

TEST_CASE("multirate lifting: equal rates give the single-rate sampled loop (poles, cost, one-sample delay)",
          "[multirate]") {
  // With N = 1 the cascade is one discrete controller on y = [C_inner; C_outer] x with state
  // [xi; xo]; sample_loop (sampled_data.h) is a third computation of the same numbers.
  const MultirateLoop loop = sampled(qball_x(), 0.005, 1, C2dMethod::kTustin);
  const auto& ki = loop.inner;
  const auto& ko = loop.outer;
  const int nyi = 3, ni = ki.states(), no = ko.states();
  // v = Co xo + Do yo; in = [yi; v]; u = Ci xi + Di in; xi+ = Ai xi + Bi in; xo+ = Ao xo + Bo yo.
  const MatrixXd Bi_y = ki.B.leftCols(nyi), Bi_r = ki.B.rightCols(1), Di_y = ki.D.leftCols(nyi),
                 Di_r = ki.D.rightCols(1);
  StateSpace k{MatrixXd::Zero(ni + no, ni + no), MatrixXd::Zero(ni + no, 5), MatrixXd::Zero(1, ni + no),
               MatrixXd::Zero(1, 5), 0.005};
  k.A.topLeftCorner(ni, ni) = ki.A;
  k.A.topRightCorner(ni, no) = Bi_r * ko.C;
  k.A.bottomRightCorner(no, no) = ko.A;
  k.B.topLeftCorner(ni, 2) = Bi_r * ko.D;
  k.B.topRightCorner(ni, nyi) = Bi_y;
  k.B.bottomLeftCorner(no, 2) = ko.B;
  k.C << ki.C, Di_r * ko.C;
  k.D << Di_r * ko.D, Di_y;
  GeneralizedPlant plant{loop.A,
                         MatrixXd::Zero(5, 0),
                         loop.B,
                         MatrixXd::Zero(0, 5),
                         MatrixXd::Identity(5, 5),
                         MatrixXd::Zero(0, 0),
                         MatrixXd::Zero(0, 1),
                         MatrixXd::Zero(5, 0),
                         MatrixXd::Zero(5, 1),
                         0.0};
  const QuadraticCost cost = unit_cost(5, 1);
  const VectorXd x0 = offset(5);
  for (bool delay : {false, true}) {
    INFO("one-sample delay " << delay);
    const SampledLoop single = sample_loop(plant, k, delay);
    const MultirateLifting lifted = lift_multirate(loop, {delay ? 0.005 : 0.0, 0.0}, cost);
    CHECK(spectral_radius(lifted) == Approx(spectral_radius(single)).epsilon(1e-10));
    CHECK(multirate_cost(lifted, x0) == Approx(sampled_data_cost(single, cost, x0)).epsilon(1e-9));
  }
}

TEST_CASE("multirate lifting: tends to the continuous cascade cost as both periods shrink", "[multirate]") {
  const QuadraticCost cost = unit_cost(5, 1);
  const VectorXd x0 = offset(5);
  const double J = continuous_cascade_cost(qball_x(), cost, x0);
  REQUIRE(std::isfinite(J));
  // The hold acts like a delay of about Ti / 2, so the gap is first order in Ti (measured
  // 0.0856, 0.0166, 0.0040 at 4, 1, 0.25 ms); its first-order extrapolation to Ti = 0 from the
  // two smallest periods must vanish (measured -2.3e-4).
  std::vector<double> gaps;
  for (double Ti : {0.004, 0.001, 0.00025}) {
    gaps.push_back(multirate_cost(lift_multirate(sampled(qball_x(), Ti, 2, C2dMethod::kTustin), {}, cost), x0) / J -
                   1.0);
    INFO("Ti " << Ti << " relative gap " << gaps.back());
    CHECK(gaps.back() > 0.0);
  }
  CHECK(gaps[1] < gaps[0] / 3.0);
  CHECK(gaps[2] < gaps[1] / 3.0);
  CHECK(std::abs((4.0 * gaps[2] - gaps[1]) / 3.0) < 1e-3);
}

TEST_CASE("multirate lifting: a slow outer loop is unstable and the simulation grows as rho^K", "[multirate]") {
  const MultirateLoop loop = sampled(qball_x(), 0.002, 100, C2dMethod::kZoh);  // 5 Hz position loop
  const MultirateLifting lifting = lift_multirate(loop);
  const double rho = spectral_radius(lifting);
  REQUIRE(rho > 1.0);
  MultirateSimulationSetup s;
  s.x0 = offset(5);
  s.duration_s = 40 * 0.2;
  const MultirateSimulation sim = simulate_multirate_linear(loop, s);
  // The growth over the last 20 periods follows the dominant lifted pole.
  MultirateSimulationSetup half = s;
  half.duration_s = 20 * 0.2;
  const double growth = sim.x_end.norm() / simulate_multirate_linear(loop, half).x_end.norm();
  CHECK(std::pow(growth, 1.0 / 20.0) == Approx(rho).epsilon(0.05));
}

TEST_CASE("multirate lifting: a non-integer rate ratio is refused with RateRatioError", "[multirate]") {
  MultirateLoop loop = sampled(generic(), 0.002, 1, C2dMethod::kZoh);
  loop.outer = discretize_controller(generic().outer, 0.005, C2dMethod::kZoh);  // 2.5 inner periods
  CHECK_THROWS_AS(lift_multirate(loop), RateRatioError);
  CHECK_THROWS_AS(multirate_delay_margins(loop), RateRatioError);
  loop.outer = discretize_controller(generic().outer, 0.001, C2dMethod::kZoh);  // faster than the inner
  CHECK_THROWS_AS(lift_multirate(loop), RateRatioError);
  loop.outer = discretize_controller(generic().outer, 0.006, C2dMethod::kZoh);
  CHECK_NOTHROW(lift_multirate(loop));
  CHECK_THROWS_AS(lift_multirate(loop, {-1e-3, 0.0}), InputError);
  CHECK_THROWS_AS(lift_multirate(loop, {0.0, std::nan("")}), InputError);
}

TEST_CASE("multirate delay margins: stable just below, unstable just above, for each loop", "[multirate]") {
  for (const MultirateLoop* continuous : {&generic(), &qball_x()}) {
    const MultirateLoop loop = sampled(*continuous, 0.002, 5, C2dMethod::kTustin);
    const MultirateDelayMargins margins = multirate_delay_margins(loop);
    REQUIRE(margins.inner.delay_s);
    REQUIRE(margins.outer.delay_s);
    for (const auto& margin : {std::pair{*margins.inner.delay_s, true}, std::pair{*margins.outer.delay_s, false}}) {
      const double d = margin.first;  // not bindings: the lambda below captures them (clang 14)
      const bool inner = margin.second;
      INFO((inner ? "inner" : "outer") << " margin " << d << " s");
      CHECK(d > 0.0);
      const auto at = [&](double delay) {
        return spectral_radius(lift_multirate(loop, inner ? LoopDelays{delay, 0.0} : LoopDelays{0.0, delay}));
      };
      CHECK(at(d) < 1.0);
      CHECK(at(d + 2e-6) >= 1.0);
      // Below the margin every scanned delay is stable (the first crossing, not a later one).
      for (int i = 0; i < 20; ++i) CHECK(at(d * i / 20.0) < 1.0);
    }
  }
}
