// The stages of compare() one by one (compare_stages.h): the sweep's summary, slots,
// controllers, failed discretizations and parallel runner on small general plants; the
// recommendation rule and its sentences on hand-built comparisons (no solver); the JSON's
// null rules.
#include <catch2/catch.hpp>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/compare_stages.h"
#include "sdtk/discretize/hybrid.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/synthesis/lqr.h"

namespace {

using namespace sdtk;
using namespace sdtk::compare_stages;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using Eigen::MatrixXd;

// The double integrator, both states measured: x'' = u.
StateSpace double_integrator() {
  return {(MatrixXd(2, 2) << 0, 1, 0, 0).finished(), (MatrixXd(2, 1) << 0, 1).finished(), MatrixXd::Identity(2, 2),
          MatrixXd::Zero(2, 1)};
}

CompareOptions two_rates() {
  CompareOptions o;
  o.rates_hz = {500.0, 100.0};
  o.lab_rate_hz = 500.0;
  o.simulation_s = 2.0;
  return o;
}

// A sampled rate entry that passes the "stable" and "margins" checks with this criterion.
RateResult passing(double Ts, double cost_ratio) {
  RateResult r;
  r.Ts_s = Ts;
  r.stable = true;
  r.spectral_radius = 0.9;
  r.cost_ratio = cost_ratio;
  r.delay_margin = DelayMargin{MarginOutcome::kFound, 10 * Ts, 100 * Ts, 1};
  return r;
}

MethodResult method(CompareMethod m, const RateResult& at_lab) {
  MethodResult r;
  r.design = "lqr";
  r.method = m;
  r.rates = {at_lab, passing(0.01, 2.0)};
  return r;
}

// One LQR design (criterion cost_ratio, no simulation) with the given sampled methods.
Comparison hand_built(const std::vector<MethodResult>& sampled) {
  Comparison c;
  c.options = two_rates();
  c.options.simulate = false;
  DesignSummary s;
  s.design = "lqr";
  s.continuous_cost = 1.0;
  c.summaries = {s};
  MethodResult continuous;
  continuous.design = "lqr";
  continuous.rates.resize(1);
  c.results = {continuous};
  c.results.insert(c.results.end(), sampled.begin(), sampled.end());
  return c;
}

}  // namespace

TEST_CASE("compare stages: summarize gives the continuous loop's numbers and what is simulated", "[compare]") {
  const CompareDesign d = lqr_design(double_integrator());
  CompareOptions o = two_rates();
  const DesignSummary s = summarize(d, o);
  CHECK(s.design == "lqr");
  // J from x0 = [0.5 0] is x0' X x0 with X the CARE solution.
  const RiccatiSolution care = lqr(double_integrator().A, double_integrator().B, {d.cost.Q, d.cost.R, d.cost.N});
  CHECK(s.continuous_cost == Approx(0.25 * care.X(0, 0)).epsilon(1e-9));
  CHECK_FALSE(s.continuous_h2);  // LQR designs report no H2 norm
  CHECK_FALSE(s.prewarp_rad_s);  // and have no prewarp method
  CHECK(s.simulated_plant == SimulatedPlant::kLinear);
  o.simulate = false;
  CHECK(summarize(d, o).simulated_plant == SimulatedPlant::kNone);
  CompareDesign open = d;
  open.controller = static_gain(MatrixXd::Zero(1, 2), 0.0);  // no feedback: the integrator stays unstable
  CHECK_THROWS_AS(summarize(open, o), NumericalError);
}

TEST_CASE("compare stages: method_slot sizes the rates and skips prewarp without a crossover", "[compare]") {
  const CompareDesign d = lqr_design(double_integrator());
  const CompareOptions o = two_rates();
  DesignSummary s;
  const MethodResult continuous = method_slot(d, CompareMethod::kContinuous, s, o);
  CHECK(continuous.rates.size() == 1);
  CHECK_FALSE(continuous.skipped);
  const MethodResult zoh = method_slot(d, CompareMethod::kZoh, s, o);
  CHECK(zoh.rates.size() == 2);
  CHECK_FALSE(zoh.skipped);
  const MethodResult prewarp = method_slot(d, CompareMethod::kPrewarp, s, o);
  REQUIRE(prewarp.skipped);
  CHECK_THAT(prewarp.note, Contains("no gain crossover"));
  REQUIRE(prewarp.rates.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    CHECK(prewarp.rates[i].Ts_s == Approx(1.0 / o.rates_hz[i]));
    CHECK(prewarp.rates[i].note == prewarp.note);
  }
  s.prewarp_rad_s = 3.0;
  CHECK_FALSE(method_slot(d, CompareMethod::kPrewarp, s, o).skipped);
}

TEST_CASE("compare stages: discrete_controller refuses what does not apply", "[compare]") {
  const CompareDesign lqr = lqr_design(double_integrator());
  const double Ts = 0.01;
  // The ZOH of a static gain is the gain; dlqr is the discrete LQR of the ZOH plant.
  const StateSpace zoh = discrete_controller(lqr, CompareMethod::kZoh, Ts, std::nullopt);
  CHECK((zoh.D - lqr.controller.D).norm() < 1e-12);
  CHECK(zoh.Ts == Ts);
  const StateSpace k = discrete_controller(lqr, CompareMethod::kDlqr, Ts, std::nullopt);
  CHECK((k.D + dlqr_zoh(lqr.plant.A, lqr.plant.B2, {lqr.cost.Q, lqr.cost.R, lqr.cost.N}, Ts).K).norm() < 1e-12);
  CHECK_THROWS_AS(discrete_controller(lqr, CompareMethod::kContinuous, Ts, std::nullopt), InputError);
  CHECK_THROWS_AS(discrete_controller(lqr, CompareMethod::kPrewarp, Ts, std::nullopt), DiscretizeError);
  CHECK_THROWS_AS(discrete_controller(lqr, CompareMethod::kPrewarp, Ts, std::numbers::pi / Ts), DiscretizeError);
  // dlqr and lqrd need the full state: an output feedback design does not measure it.
  CompareDesign output = lqr;
  output.plant.C2 = MatrixXd::Identity(2, 2).topRows(1);
  output.plant.D21 = MatrixXd::Zero(1, 0);
  output.plant.D22 = MatrixXd::Zero(1, 1);
  CHECK_THROWS_AS(discrete_controller(output, CompareMethod::kLqrd, Ts, std::nullopt), InputError);
}

TEST_CASE("compare stages: a failed discretization is a not-stable rate with its note", "[compare][heavy]") {
  const CompareDesign d = lqr_design(double_integrator());
  const CompareOptions o = two_rates();
  DesignSummary s = summarize(d, o);
  s.prewarp_rad_s = 1e4;  // above Nyquist at 100 Hz
  const RateResult r = sampled_result(d, CompareMethod::kPrewarp, 0.01, s, o, false, nullptr);
  CHECK_FALSE(r.stable);
  CHECK_FALSE(r.spectral_radius);
  CHECK_THAT(r.note, Contains("above Nyquist"));
  const RateResult z = sampled_result(d, CompareMethod::kZoh, 0.002, s, o, false, nullptr);
  CHECK(z.stable);
  REQUIRE(z.cost_ratio);
  CHECK(*z.cost_ratio >= 1.0 - 1e-9);  // the sampled loop costs at least the continuous optimum
  CHECK(z.simulation);                 // the linear plant from x0
}

TEST_CASE("compare stages: draw_plants has one empty list per design and rate without uncertainty", "[compare]") {
  const std::vector<CompareDesign> designs{lqr_design(double_integrator())};
  const DrawnPlants draws = draw_plants(designs, two_rates());
  REQUIRE(draws.size() == 1);
  REQUIRE(draws[0].size() == 2);
  CHECK(draws[0][0].empty());
  CHECK(draws[0][1].empty());
}

TEST_CASE("compare stages: run_parallel runs every task once and rethrows a failure", "[compare]") {
  std::vector<std::atomic<int>> runs(64);
  std::vector<std::function<void()>> tasks;
  for (std::size_t i = 0; i < runs.size(); ++i)
    tasks.push_back([&runs, i] {
      ++runs[i];
      if (i == 7) throw std::runtime_error("task 7");
    });
  CHECK_THROWS_WITH(run_parallel(tasks), "task 7");
  for (const auto& n : runs) CHECK(n.load() == 1);
  std::vector<std::function<void()>> none;
  CHECK_NOTHROW(run_parallel(none));
}

TEST_CASE("compare stages: without a vehicle each controller is simulated on the linear plant", "[compare][heavy]") {
  const CompareDesign d = lqr_design(double_integrator());
  REQUIRE_FALSE(d.vehicle);
  const CompareOptions o = two_rates();
  const Comparison c = compare({d}, o);
  CHECK(c.summaries[0].simulated_plant == SimulatedPlant::kLinear);
  CHECK(c.summaries[0].vehicle.empty());
  LinearSimulationSetup s;
  s.x0 = d.x0;
  s.duration_s = o.simulation_s;
  for (const auto& r : c.results) {
    for (const auto& x : r.rates) {
      INFO(to_string(r.method) << " Ts " << x.Ts_s);
      REQUIRE(x.simulation);
      CHECK_FALSE(x.simulation_disturbed);  // no disturbance model
      CHECK_FALSE(x.simulation_task);       // no task: the vehicle checks pass
      CHECK_FALSE(x.simulation->saturated_s);
      const StateSpace k = r.method == CompareMethod::kContinuous
                               ? d.controller
                               : discrete_controller(d, r.method, x.Ts_s, std::nullopt);
      // The run is simulate_linear's from x0 (the same numbers, not a second model).
      const HybridMetrics direct = simulate_linear(d.plant, k, s).metrics;
      CHECK(x.simulation->peak_u == direct.peak_u);
      CHECK(x.simulation->settling_time_s == direct.settling_time_s);
    }
  }
  REQUIRE(c.recommendations[0].method);
  CHECK_THAT(c.recommendations[0].reason, Contains("checked on the linear plant only"));
}

namespace {

// A vehicle that records what compare() asks of it and returns runs marked by the period.
struct CountingVehicle {
  std::mutex mutex;
  int checks = 0;
  std::vector<std::pair<double, bool>> calls;  // (controller Ts, record)
  bool diverge = false;                        // the task runs diverge

  VehicleSimulation simulation() {
    VehicleSimulation v;
    v.name = "counting vehicle";
    v.check = [this](const CompareDesign&) {
      std::lock_guard lock(mutex);
      ++checks;
    };
    v.simulate = [this](const VehicleRunRequest& q) {
      {
        std::lock_guard lock(mutex);
        calls.emplace_back(q.controller.Ts, q.record);
      }
      VehicleRuns runs;
      runs.offset.metrics.peak_u = 100.0 + q.controller.Ts;
      runs.offset.metrics.simulated_s = q.options.simulation_s;
      if (q.record) runs.offset.trajectory.push_back({0.0, q.design.x0(0), 0.0, 0.0});
      if (q.controller.is_discrete()) runs.disturbed = runs.offset.metrics;
      runs.task.metrics.simulated_s = 25.0;
      runs.task.metrics.diverged = diverge;
      runs.task.metrics.saturated_s = 0.0;
      runs.task.metrics.max_tilt_rad = 0.01;
      runs.task.metrics.peak_u = 1.0;  // what the design asks of the actuators
      return runs;
    };
    return v;
  }
};

}  // namespace

TEST_CASE("compare stages: a vehicle is checked once and flies every controller once", "[compare][heavy]") {
  CountingVehicle counter;
  CompareDesign d = lqr_design(double_integrator());
  d.vehicle = counter.simulation();
  const CompareOptions o = two_rates();
  const Comparison c = compare({d}, o);
  CHECK(counter.checks == 1);
  // continuous + (zoh, dlqr, lqrd) x 2 rates; recorded: the continuous loop and the lab rate.
  REQUIRE(counter.calls.size() == 7);
  int recorded = 0;
  for (const auto& [Ts, record] : counter.calls) {
    recorded += record ? 1 : 0;
    CHECK(record == (Ts == 0.0 || Ts == 1.0 / o.lab_rate_hz));
  }
  CHECK(recorded == 4);
  CHECK(c.summaries[0].simulated_plant == SimulatedPlant::kVehicle);
  CHECK(c.summaries[0].vehicle == "counting vehicle");
  for (const auto& r : c.results) {
    for (const auto& x : r.rates) {
      INFO(to_string(r.method) << " Ts " << x.Ts_s);
      REQUIRE(x.simulation);
      CHECK(x.simulation->peak_u == 100.0 + x.Ts_s);  // the vehicle's numbers, not the linear plant's
      CHECK(x.simulation_disturbed.has_value() == (x.Ts_s > 0.0));
      REQUIRE(x.simulation_task);
      CHECK(x.simulation_task->simulated_s == 25.0);
      CHECK(x.response.empty() == !(x.Ts_s == 0.0 || x.Ts_s == 1.0 / o.lab_rate_hz));
    }
  }
  REQUIRE(c.recommendations[0].method);
  CHECK_THAT(c.recommendations[0].reason, Contains("flies the 25 s waypoint task"));
  CHECK_FALSE(c.summaries[0].command_limit);  // the vehicle gives none
}

TEST_CASE("compare stages: the vehicle's task runs gate the recommendation and its check refuses early",
          "[compare][heavy]") {
  CountingVehicle diverging;
  diverging.diverge = true;
  CompareDesign d = lqr_design(double_integrator());
  d.vehicle = diverging.simulation();
  const Comparison c = compare({d}, two_rates());
  CHECK_FALSE(c.recommendations[0].method);
  REQUIRE(c.recommendations[0].excluded.size() == 3);
  for (const auto& e : c.recommendations[0].excluded) CHECK(e.check == "task");
  // Without a command limit nothing is said of the actuators; with one below the continuous
  // design's demand in the task (peak |u| 1) the reason says so.
  CHECK_THAT(c.recommendations[0].reason, !Contains("actuator limits"));
  d.vehicle->command_limit = 0.25;
  const Comparison limited = compare({d}, two_rates());
  CHECK(limited.summaries[0].command_limit == 0.25);
  CHECK_THAT(limited.recommendations[0].reason,
             Contains("asks up to 1 PWM (4 x): it needs more than the actuator limits"));
  // No simulation asked for: the vehicle is not flown and nothing is simulated.
  CountingVehicle idle;
  d.vehicle = idle.simulation();
  CompareOptions o = two_rates();
  o.simulate = false;
  const Comparison none = compare({d}, o);
  CHECK(idle.calls.empty());
  CHECK(none.summaries[0].simulated_plant == SimulatedPlant::kNone);
  // A check that refuses the design stops compare() before any run.
  CountingVehicle refused;
  d.vehicle = refused.simulation();
  d.vehicle->check = [](const CompareDesign& x) { throw InputError("cannot fly " + x.name); };
  CHECK_THROWS_AS(compare({d}, two_rates()), InputError);
  CHECK(refused.calls.empty());
  d.vehicle->simulate = nullptr;
  d.vehicle->check = nullptr;
  CHECK_THROWS_AS(compare({d}, two_rates()), InputError);  // a vehicle must simulate
}

TEST_CASE("compare stages: a later method replaces the best only when better by more than 0.1 %", "[compare]") {
  const double Ts = 0.002;
  const Comparison close =
      hand_built({method(CompareMethod::kZoh, passing(Ts, 1.0005)), method(CompareMethod::kDlqr, passing(Ts, 1.0)),
                  method(CompareMethod::kLqrd, passing(Ts, 1.0002))});
  const Recommendation r = recommend_design(close, close.summaries[0], default_eligibility_checks());
  REQUIRE(r.method);
  CHECK(*r.method == CompareMethod::kZoh);
  CHECK(r.criterion == "cost_ratio");
  CHECK_THAT(r.reason, Contains("within 0.1 % of the smallest (dlqr 1) and simpler"));
  CHECK_THAT(r.reason, Contains("not checked on the vehicle (no simulation)"));
  CHECK(r.excluded.empty());
  const Comparison better =
      hand_built({method(CompareMethod::kZoh, passing(Ts, 1.0005)), method(CompareMethod::kDlqr, passing(Ts, 0.99))});
  const Recommendation b = recommend_design(better, better.summaries[0], default_eligibility_checks());
  REQUIRE(b.method);
  CHECK(*b.method == CompareMethod::kDlqr);
  CHECK_THAT(b.reason, Contains("has the smallest cost_ratio, 0.99"));
}

TEST_CASE("compare stages: each excluded method names its first failed check", "[compare]") {
  const double Ts = 0.002;
  RateResult unstable = passing(Ts, 1.0);
  unstable.stable = false;
  unstable.spectral_radius = 1.25;
  RateResult short_margin = passing(Ts, 1.0);
  short_margin.delay_margin->delay_s = 0.5 * Ts;
  RateResult saturated = passing(Ts, 1.0);
  saturated.simulation_task = HybridMetrics{};
  saturated.simulation_task->simulated_s = 10.0;
  saturated.simulation_task->saturated_s = 1.0;  // 10 % against the default 5 %
  const Comparison c = hand_built({method(CompareMethod::kZoh, unstable), method(CompareMethod::kDlqr, short_margin),
                                   method(CompareMethod::kLqrd, saturated)});
  const Recommendation r = recommend_design(c, c.summaries[0], default_eligibility_checks());
  CHECK_FALSE(r.method);
  CHECK_THAT(r.reason, StartsWith("no sampled lqr controller is fit to fly at 500 Hz: zoh unstable"));
  REQUIRE(r.excluded.size() == 3);
  CHECK(r.excluded[0].check == "stable");
  CHECK(r.excluded[0].reason == "unstable (spectral radius 1.25)");
  CHECK(r.excluded[1].check == "margins");
  CHECK(r.excluded[1].reason == "delay margin 1 ms < one period");
  CHECK(r.excluded[2].check == "saturation");
  CHECK_THAT(r.excluded[2].reason, StartsWith("a motor is at its limit for 1 s of the 10 s waypoint task (10 %"));
  // first_failure stops at the first check that fails, in order.
  std::string check = "untouched";
  const std::vector<EligibilityCheck> never{{"a", [](const EligibilityContext&) { return std::string(); }}};
  CHECK(first_failure(never, {c, c.summaries[0], c.results[1], c.results[1].rates[0]}, check).empty());
  CHECK(check == "untouched");
}

TEST_CASE("compare stages: margin_shortfall and margins_phrase read the margins", "[compare]") {
  const double Ts = 0.002;
  CompareOptions o = two_rates();
  RateResult at = passing(Ts, 1.0);
  CHECK_FALSE(margin_shortfall(at, o));
  CHECK(margins_phrase(at) == ", delay margin 20 ms (10 periods)");
  at.gain_margin = GainMargin{MarginOutcome::kFound, 0.5, std::nullopt};
  CHECK_THAT(margins_phrase(at), Contains(", gain margin [0.5, inf]"));
  at.delay_margin = DelayMargin{MarginOutcome::kCapped, std::nullopt, 0.2, 1};
  CHECK_THAT(margins_phrase(at), StartsWith(", delay margin >= 200 ms (100 periods)"));
  CHECK_FALSE(margin_shortfall(at, o));
  o.uncertainty.source = "delta=10%";
  CHECK(margin_shortfall(at, o) == "stable in only 0.0 % of the draws");
  at.robust = RobustStatistics{500, 0.995, 1.1, 1.2, std::nullopt, std::nullopt};
  CHECK_FALSE(margin_shortfall(at, o));
  at.delay_margin.reset();
  CHECK(margin_shortfall(at, o) == "without a delay margin");
}

TEST_CASE("compare stages: the JSON writes a non-finite or missing number as null", "[compare]") {
  CHECK(number_json(2.5) == 2.5);
  CHECK(number_json(std::nullopt).is_null());
  CHECK(number_json(std::numeric_limits<double>::infinity()).is_null());
  CHECK(number_json(std::numeric_limits<double>::quiet_NaN()).is_null());
  CHECK(metrics_json(std::nullopt).is_null());
  CHECK(robust_json(std::nullopt).is_null());
  CHECK(delay_margin_json(DelayMargin{MarginOutcome::kUnstable, std::nullopt, 0.2, 1}).is_null());
  CHECK(delay_margin_json(DelayMargin{MarginOutcome::kCapped, std::nullopt, 0.2, 1}) == 0.2);
  CHECK(delay_margin_json(DelayMargin{MarginOutcome::kFound, 0.01, 0.2, 1}) == 0.01);
  CHECK(gain_margin_json(GainMargin{MarginOutcome::kUnstable, 0.0, std::nullopt}).is_null());
  const nlohmann::json g = gain_margin_json(GainMargin{MarginOutcome::kFound, 0.4, std::nullopt});
  REQUIRE(g.size() == 2);
  CHECK(g[0] == 0.4);
  CHECK(g[1].is_null());
  RateResult continuous;
  continuous.cost = std::numeric_limits<double>::infinity();
  const nlohmann::json j = rate_json(continuous);
  CHECK(j["rate_hz"].is_null());  // Ts 0: the continuous loop
  CHECK(j["cost"].is_null());
  CHECK(rate_json(passing(0.002, 1.0))["rate_hz"].get<double>() == Approx(500.0));
  const Comparison c = hand_built({});
  const nlohmann::json options = options_json(c);
  CHECK(options["lab_rate_hz"] == 500.0);
  CHECK(options["simulation_s"].is_null());  // simulate = false
  CHECK(options["uncertainty"].is_null());
  CHECK(options["model"].is_null());  // no design flown on the QBall-X4
}
