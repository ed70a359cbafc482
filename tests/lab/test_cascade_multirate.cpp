// The lab cascade (lab/cascade.h) as the two-rate loop it flies (discretize/multirate.h): the
// X axis of the flight's design (design_flight_cascade: the two-rate recommendation) lifted over the outer period against the fine-step
// simulation of the same loop, and `sdtk compare --structure cascade` against that lifting,
// its nonlinear scenarios and its option checks.
#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <cmath>
#include <filesystem>

#include "cli_support.h"
#include "sdtk/discretize/multirate.h"
#include "sdtk/lab/cascade_analysis.h"

namespace {

using namespace sdtk;
using Eigen::MatrixXd;
using Eigen::VectorXd;

const lab::CascadeDesign& design() {
  static const lab::CascadeDesign d = lab::design_flight_cascade(qball::Parameters{});
  return d;
}

std::string pair_of(const nlohmann::json& p) { return p["inner_method"].dump() + "+" + p["outer_method"].dump(); }

// X axis: x_position, pitch at 500 Hz on [theta, theta', v_theta] - [theta_ref, 0, 0], X at
// 100 Hz on X, theta_ref = its output. multirate.h's inner controller reads [y; r].
MultirateLoop x_axis(const StateSpace& pitch, const StateSpace& x) {
  const StateSpace plant = qball::x_position(qball::Parameters{});
  MultirateLoop l;
  l.A = plant.A;
  l.B = plant.B;
  l.C_inner = MatrixXd::Identity(5, 5).bottomRows(3);
  l.C_outer = MatrixXd::Identity(5, 5).topRows(1);
  l.reference = MatrixXd::Identity(1, 1);
  l.inner = pitch;
  l.inner.B = MatrixXd(pitch.B.rows(), 4);
  l.inner.B << pitch.B, -pitch.B.col(0);
  l.inner.D = MatrixXd(1, 4);
  l.inner.D << pitch.D, -pitch.D.col(0);
  l.outer = x;
  return l;
}

MultirateLoop flown_x_axis() {
  return x_axis(design().loop(lab::CascadeLoop::kPitch).discrete, design().loop(lab::CascadeLoop::kX).discrete);
}

QuadraticCost unit_cost() { return {MatrixXd::Identity(5, 5), MatrixXd::Identity(1, 1), MatrixXd::Zero(5, 1)}; }

VectorXd x0() {
  VectorXd x = VectorXd::Zero(5);
  x(0) = 0.5;
  return x;
}

}  // namespace

TEST_CASE("lab cascade X axis: the lifting equals the fine-step simulation of the two-rate loop", "[lab][multirate]") {
  // 2 s (200 outer periods), with and without the delays of a lab network (10 ms at the
  // rotors, 20 and 55 ms of motion-capture latency): the plant state and the integrated cost
  // against Phi^K and the lifted sum. Tolerance 1e-9 relative (the integrator's error).
  const MultirateLoop loop = flown_x_axis();
  for (const LoopDelays& d : {LoopDelays{0.0, 0.0}, LoopDelays{0.010, 0.020}, LoopDelays{0.0013, 0.055}}) {
    const MultirateLifting lifting = lift_multirate(loop, d, unit_cost());
    INFO("delays " << d.inner_s << ", " << d.outer_s << " s: rho " << spectral_radius(lifting));
    REQUIRE(spectral_radius(lifting) < 1.0);
    MultirateSimulationSetup s;
    s.x0 = x0();
    s.duration_s = 2.0;
    s.delays = d;
    s.cost = unit_cost();
    const MultirateSimulation sim = simulate_multirate_linear(loop, s);
    VectorXd state = VectorXd::Zero(lifting.lifted_states());
    state.head(5) = x0();
    for (int j = 0; j < 200; ++j) state = lifting.Phi * state;
    CHECK((sim.x_end - state.head(5)).cwiseAbs().maxCoeff() <=
          1e-9 * std::max(1.0, state.head(5).cwiseAbs().maxCoeff()));
    CHECK(sim.cost == Approx(multirate_cost(lifting, x0(), 200)).epsilon(1e-9));
  }
}

TEST_CASE("compare --structure cascade: the JSON of each axis, the X axis equal to the library lifting",
          "[lab][multirate]") {
  const nlohmann::json j = test::run_json("compare --structure cascade --no-sweep --json");
  test::require_keys(j, {"structure", "inner_rate_hz", "outer_rate_hz", "ratio", "inner_design", "simulation_s", "axes",
                         "scenarios", "sweep"});
  CHECK(j["ratio"] == 5);
  REQUIRE(j["axes"].size() == 4);
  for (const auto& a : j["axes"]) {
    INFO(a.dump(1).substr(0, 600));
    test::require_keys(a, {"axis", "inner_loop", "outer_loop", "continuous_cost", "flown", "per_loop", "poles",
                           "delay_margin", "pairs", "recommended", "recommended_delay_margin", "reason"});
    CHECK(a["flown"]["stable"] == true);
    // What is flown is the two-rate recommendation, with its margins; per_loop is one of the pairs.
    CHECK(pair_of(a["flown"]) == pair_of(a["recommended"]));
    CHECK(a["delay_margin"] == a["recommended_delay_margin"]);
    int per_loop_found = 0;
    for (const auto& p : a["pairs"]) per_loop_found += pair_of(p) == pair_of(a["per_loop"]);
    CHECK(per_loop_found == 1);
    CHECK(a["flown"]["spectral_radius"].get<double>() < 1.0);
    CHECK(a["recommended"].is_object());
    if (!a["outer_loop"].is_null())  // the recommendation tolerates the fault matrix' 100 ms
      CHECK(a["recommended_delay_margin"]["outer"]["delay_s"].get<double>() >= 0.1);
    // Each inner loop tolerates at least one lab sample of extra delay, each outer loop tens of
    // milliseconds of motion-capture latency (measured: pitch/roll 20.7 ms, yaw 3.1 ms, X/Y
    // 214 ms, altitude 130 ms).
    if (!a["inner_loop"].is_null()) CHECK(a["delay_margin"]["inner"]["delay_s"].get<double>() > 0.002);
    if (!a["outer_loop"].is_null()) CHECK(a["delay_margin"]["outer"]["delay_s"].get<double>() > 0.05);
  }
  const auto& x = j["axes"][0];
  REQUIRE(x["axis"] == "x_pitch");
  const MultirateLifting lifting = lift_multirate(flown_x_axis(), {}, unit_cost());
  CHECK(x["flown"]["spectral_radius"].get<double>() == Approx(spectral_radius(lifting)).epsilon(1e-12));
  CHECK(x["flown"]["cost"].get<double>() == Approx(multirate_cost(lifting, x0())).epsilon(1e-12));
  // The flight's design flies the JSON's flown methods; per_loop are design_cascade's picks.
  const lab::CascadeDesign per_loop = lab::design_cascade(qball::Parameters{});
  CHECK(x["flown"]["inner_method"] == to_string(design().loop(lab::CascadeLoop::kPitch).method));
  CHECK(x["flown"]["outer_method"] == to_string(design().loop(lab::CascadeLoop::kX).method));
  CHECK(x["per_loop"]["inner_method"] == to_string(per_loop.loop(lab::CascadeLoop::kPitch).method));
  CHECK(x["per_loop"]["outer_method"] == to_string(per_loop.loop(lab::CascadeLoop::kX).method));
  const MultirateDelayMargins m = multirate_delay_margins(flown_x_axis());
  CHECK(x["delay_margin"]["inner"]["delay_s"].get<double>() == Approx(*m.inner.delay_s).epsilon(1e-12));
  CHECK(x["delay_margin"]["outer"]["delay_s"].get<double>() == Approx(*m.outer.delay_s).epsilon(1e-12));
  // Every pair of methods is reported; the recommended one is the cheapest stable one up to 0.1 %.
  double cheapest = 1e300;
  for (const auto& p : x["pairs"])
    if (p["stable"] == true) cheapest = std::min(cheapest, p["cost_ratio"].get<double>());
  // Every (inner, outer) combination once: the LQR inner loop's methods times the H2 outer loop's.
  std::set<std::string> inner_methods, outer_methods, combinations;
  for (const auto& p : x["pairs"]) {
    inner_methods.insert(p["inner_method"].dump());
    outer_methods.insert(p["outer_method"].dump());
    combinations.insert(p["inner_method"].dump() + "/" + p["outer_method"].dump());
  }
  CHECK(inner_methods.size() >= 3);
  CHECK(outer_methods.size() >= 5);
  CHECK(combinations.size() == x["pairs"].size());
  CHECK(x["pairs"].size() == inner_methods.size() * outer_methods.size());
  CHECK(x["recommended"]["cost_ratio"].get<double>() <= cheapest * 1.001 + 1e-15);
  // The vehicle at both rates: from X = 0.5 m and through the thesis waypoints, nothing diverges,
  // every waypoint is reached within 1 cm.
  REQUIRE(j["scenarios"].size() == 4);
  for (const auto& s : j["scenarios"]) {
    INFO(s.dump());
    CHECK(s["diverged"] == false);
    CHECK(s["max_tilt_rad"].get<double>() < 0.6);
    for (const auto& e : s["waypoint_error_m"]) CHECK(e.get<double>() < 0.01);
  }
}

TEST_CASE("compare --structure cascade: inapplicable and out-of-range options are refused with exit 1",
          "[lab][multirate]") {
  test::check_error("compare --inner-rate 250", 1, {"--inner-rate", "--structure cascade"});
  test::check_error("compare --no-sweep", 1, {"--no-sweep"});
  test::check_error("compare --structure cascade --rates 100", 1, {"--rates", "does not apply"});
  test::check_error("compare --structure cascade --delay", 1, {"--delay"});
  test::check_error("compare --structure cascade --inner-rate 500 --outer-rate 200", 1, {"--outer-rate", "2.5"});
  test::check_error("compare --structure cascade --outer-rate 1000", 1, {"--outer-rate"});
  test::check_error("compare --structure cascade --inner-rate -5", 1, {"--inner-rate"});
  test::check_error("compare --structure tree", 1, {"--structure"});
}

TEST_CASE("compare --structure cascade --out: report, CSV and the rate-pair sweep figure", "[lab][multirate][heavy]") {
  test::Scratch scratch("sdtk_cascade_out_");
  const std::string dir = scratch.path("report");
  const nlohmann::json j = test::run_json("compare --structure cascade --no-simulation --json --out " + dir);
  CHECK(j["simulation_s"].is_null());
  CHECK(j["scenarios"].empty());
  // 1000/500/250/200/100 Hz inner, 200/100/50/25 Hz outer, To a multiple of Ti: 16 pairs, 4 axes.
  CHECK(j["sweep"].size() == 16 * 4);
  for (const auto& p : j["sweep"]) {
    INFO(p.dump());
    CHECK(std::fmod(p["inner_hz"].get<double>(), p["outer_hz"].get<double>()) == 0.0);
    CHECK(p["stable"] == true);
  }
  for (const char* f :
       {"report.md", "cascade_pairs.csv", "cascade_sweep.csv", "cascade_sweep.png", "cascade_figures.gp"})
    CHECK(std::filesystem::exists(std::filesystem::path(dir) / f));
}
