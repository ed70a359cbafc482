// Hybrid simulation of a linear continuous plant (simulate_linear in hybrid.h), the
// simulation behind `sdtk compare --plant`. Each result is checked a second, independent way:
// the integrated cost against the exact sampled-data cost (Van Loan + Lyapunov, no
// simulation), the state at the sample instants against the ZOH recursion of the sampled
// loop, the continuous loop against its Lyapunov cost.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/hybrid.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/io.h"
#include "sdtk/lab/qball_designs.h"
#include "support.h"

namespace {

using namespace sdtk;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using sdtk::lab::qball_h2_design;
using sdtk::lab::qball_lqr_design;

const qball::Parameters kTable31;

LinearSimulationSetup setup_for(const CompareDesign& d, double duration_s, bool delay) {
  LinearSimulationSetup s;
  s.x0 = d.x0;
  s.duration_s = duration_s;
  s.computation_delay = delay;
  s.cost = d.cost;
  return s;
}

}  // namespace

TEST_CASE("linear hybrid simulation: the integrated cost equals the exact sampled-data cost", "[linear_simulation]") {
  // The horizon runs until the slowest loop mode has decayed by rho^k = e^-15 in amplitude,
  // e^-30 ~ 1e-13 in the cost, so the truncation is negligible; what remains is the
  // integrator's error (Dormand-Prince, 1e-10 relative per step, over 10^3..10^5 periods):
  // measured 2e-13 (LQR) to 3.2e-9 (H2, Tustin, delay, 2 ms); 1e-8 is the tolerance.
  int checked = 0;
  for (const CompareDesign& d : {qball_lqr_design(kTable31), qball_h2_design(kTable31)}) {
    for (double Ts : {0.002, 0.005}) {
      for (bool delay : {false, true}) {
        for (C2dMethod method : {C2dMethod::kZoh, C2dMethod::kTustin}) {
          if (d.name == "lqr" && method == C2dMethod::kTustin) continue;  // a static gain: same as zoh
          const StateSpace k = discretize_controller(d.controller, Ts, method);
          const SampledLoop loop = sample_loop(d.plant, k, delay);
          const double rho = spectral_radius(loop);
          if (rho >= 1.0) continue;  // beyond this emulation's Ts_max
          ++checked;
          const double duration = std::ceil(-15.0 / std::log(rho)) * Ts;
          INFO(d.name << " Ts = " << Ts << " delay " << delay << " " << to_string(method) << ", " << duration << " s");
          const HybridResult sim = simulate_linear(d.plant, k, setup_for(d, duration, delay));
          REQUIRE(sim.cost);
          CHECK(*sim.cost == Approx(sampled_data_cost(loop, d.cost, d.x0)).epsilon(1e-8));
          CHECK_FALSE(sim.metrics.diverged);
          CHECK(sim.metrics.settling_time_s.has_value());
        }
      }
    }
  }
  CHECK(checked >= 8);
}

TEST_CASE("linear hybrid simulation: exact stops, the samples follow the ZOH recursion", "[linear_simulation]") {
  const CompareDesign d = qball_h2_design(kTable31);  // a dynamic controller (6 states)
  const double Ts = 0.002;
  const StateSpace k = discretize_controller(d.controller, Ts, C2dMethod::kTustin);
  const SampledLoop loop = sample_loop(d.plant, k);
  LinearSimulationSetup s = setup_for(d, 1.0, false);
  s.record = true;
  const HybridResult sim = simulate_linear(d.plant, k, s);
  VectorXd xi = VectorXd::Zero(loop.loop_states());
  xi.head(d.plant.states()) = d.x0;
  long checked = 0;
  double worst = 0.0;
  long next = 0;
  for (const auto& p : sim.trajectory) {
    // The observer reports the state at the start of each period at exactly t0 = k Ts.
    if (p.t_s != next * Ts) continue;
    worst = std::max(worst, std::abs(p.X_m - xi(0)));
    xi = loop.Phi * xi;
    ++next;
    ++checked;
  }
  CHECK(checked >= 500);                    // 1 s of samples (plus the end point when t0 + Ts rounds to it)
  CHECK(worst < 1e-9 * std::abs(d.x0(0)));  // integrator tolerance 1e-10 relative per step
  // The chord error is what the samples cannot see: positive, and far below the motion.
  CHECK(sim.metrics.intersample_error_m > 0.0);
  CHECK(sim.metrics.intersample_error_m < 1e-3 * std::abs(d.x0(0)));
}

TEST_CASE("linear simulation of a continuous controller: cost equals the Lyapunov cost", "[linear_simulation]") {
  const CompareDesign d = qball_lqr_design(kTable31);
  const HybridResult sim = simulate_linear(d.plant, d.controller, setup_for(d, 30.0, false));
  REQUIRE(sim.cost);
  // The slowest LQR pole decays like e^{-0.99 t}: e^-59 of the cost is left after 30 s.
  CHECK(*sim.cost == Approx(continuous_loop_cost(d.plant, d.controller, d.cost, d.x0)).epsilon(1e-7));
  CHECK(sim.metrics.intersample_error_m == 0.0);
  CHECK(sim.metrics.peak_u == Approx(0.5).epsilon(1e-6));  // u(0) = -K x0 with K(0) = 1.000
  // Sampling at 1 kHz changes the settling time by a fraction of a percent (delay ~ Ts/2).
  const HybridResult fast =
      simulate_linear(d.plant, discretize_controller(d.controller, 1e-3, C2dMethod::kZoh), setup_for(d, 8.0, false));
  REQUIRE(fast.metrics.settling_time_s);
  REQUIRE(sim.metrics.settling_time_s);
  CHECK(*fast.metrics.settling_time_s == Approx(*sim.metrics.settling_time_s).epsilon(0.01));
}

TEST_CASE("linear simulation: an unstable sampled loop is reported diverged and stops", "[linear_simulation]") {
  const CompareDesign d = qball_lqr_design(kTable31);
  const StateSpace k = discretize_controller(d.controller, 0.02, C2dMethod::kZoh);  // zoh Ts_max 9.4 ms
  REQUIRE(spectral_radius(sample_loop(d.plant, k)) > 1.0);
  const HybridResult sim = simulate_linear(d.plant, k, setup_for(d, 60.0, false));
  CHECK(sim.metrics.diverged);
  CHECK_FALSE(sim.metrics.settling_time_s);
  LinearSimulationSetup bad = setup_for(d, 1.0, false);
  bad.x0(0) = 0.0;
  CHECK_THROWS_AS(simulate_linear(d.plant, k, bad), InputError);
  bad = setup_for(d, 1.0, false);
  bad.x0 = VectorXd::Ones(3);
  CHECK_THROWS_AS(simulate_linear(d.plant, k, bad), InputError);
}

TEST_CASE("compare of a design without the QBall-X4 model simulates its linear plant", "[linear_simulation]") {
  CompareDesign d = qball_lqr_design(kTable31);
  d.vehicle.reset();
  CompareOptions o;
  o.rates_hz = {500.0, 50.0};
  o.lab_rate_hz = 500.0;
  o.simulation_s = 8.0;
  const Comparison c = compare({d}, o);
  CHECK(c.summaries[0].simulated_plant == SimulatedPlant::kLinear);
  for (const auto& r : c.results) {
    for (const auto& x : r.rates) {
      INFO(to_string(r.method) << " Ts " << x.Ts_s);
      REQUIRE(x.simulation);
      CHECK_FALSE(x.simulation_disturbed);
      CHECK(x.simulation->diverged == !x.stable);  // zoh at 50 Hz is beyond its Ts_max
    }
  }
  // x0(0) = 0: nothing to scale the metrics by, so no simulation and a note saying why.
  d.x0 = VectorXd::Zero(5);
  d.x0(1) = 0.1;
  const Comparison z = compare({d}, o);
  CHECK_FALSE(z.results[1].rates[0].simulation);
  CHECK_THAT(z.results[1].rates[0].note, Catch::Contains("x0(0) = 0"));
}

TEST_CASE("sdtk compare --plant FILE reports the linear simulation metrics", "[linear_simulation]") {
  // The X subsystem (3.32) as a plant file: the --plant LQR design is then the default one,
  // so the simulated numbers can be checked against the library.
  const StateSpace x = qball::x_position(kTable31);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("sdtk_linear_sim_" + std::to_string(getpid()) + ".yaml")).string();
  {
    std::ofstream f(path);
    f << "A: " << matrix_to_json(x.A).dump() << "\nB: " << matrix_to_json(x.B).dump()
      << "\nC: " << matrix_to_json(x.C).dump() << "\n";
  }
  const auto r = test::run_cli("compare --plant " + path + " --rates 500,50 --duration 8 --json");
  std::filesystem::remove(path);
  INFO(r.out);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["designs"].size() == 4);  // continuous, zoh, dlqr, lqrd
  for (const auto& dsg : j["designs"]) {
    for (const auto& rate : dsg["rates"]) {
      INFO(dsg["method"] << " Ts " << rate["Ts"]);
      REQUIRE(rate["simulation"].is_object());
      for (const char* key : {"settling_time_s", "overshoot_percent", "peak_u", "intersample_error_m", "diverged"})
        CHECK(rate["simulation"].contains(key));
      CHECK(rate["simulation_disturbed"].is_null());
      CHECK(rate["simulation"]["diverged"].get<bool>() == !rate["stable"].get<bool>());
      if (rate["stable"].get<bool>()) CHECK(rate["simulation"]["settling_time_s"].is_number());
    }
  }
  // The recommendation says which plant settled.
  CHECK_THAT(j["recommendations"][0]["reason"].get<std::string>(), Catch::Contains("on the linear plant"));
  // zoh at 500 Hz against the library call on the same loop.
  const CompareDesign d = qball_lqr_design(kTable31);
  LinearSimulationSetup s = setup_for(d, 8.0, false);
  const HybridMetrics want =
      simulate_linear(d.plant, discretize_controller(d.controller, 0.002, C2dMethod::kZoh), s).metrics;
  const auto& got = j["designs"][1]["rates"][0]["simulation"];
  REQUIRE(j["designs"][1]["method"] == "zoh");
  CHECK(got["settling_time_s"].get<double>() == Approx(*want.settling_time_s).epsilon(1e-9));
  CHECK(got["peak_u"].get<double>() == Approx(want.peak_u).epsilon(1e-9));
  CHECK(got["intersample_error_m"].get<double>() == Approx(want.intersample_error_m).epsilon(1e-6));
}

TEST_CASE("the metrics tracker refuses a run without a segment or a positive scale", "[linear_simulation]") {
  CHECK_THROWS_AS(HybridMetricsTracker({}, 1.0), InputError);
  CHECK_THROWS_AS(HybridMetricsTracker({{0.0, 0.0, -0.5}}, 0.0), InputError);
  CHECK_THROWS_AS(HybridMetricsTracker({{0.0, 0.0, -0.5}}, std::nan("")), InputError);
  // One offset segment from X(0) = 0.5: 0.05 past the target is 10 % overshoot; a tilt of
  // 1.5 rad is a flip, the run's end (that point's tilt is not counted).
  HybridMetricsTracker t({{0.0, 0.0, -0.5}}, 0.5);
  CHECK(t.add(0.0, 0.5, 0.0, 0.0));
  CHECK(t.add(1.0, -0.05, 0.0, 0.1));
  CHECK(t.add(2.0, 0.001, 0.0, 0.0));
  CHECK_FALSE(t.add(3.0, 0.0, 0.0, 1.5));  // flipped
  const HybridMetrics m = t.finish(3.0, true);
  CHECK(m.overshoot_percent == Approx(10.0));
  CHECK(m.diverged);
  CHECK(m.diverged_at_s == 3.0);
  CHECK(m.max_tilt_rad == 0.1);
}
