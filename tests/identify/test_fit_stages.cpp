// The stages of fit_motor one by one (fit_stages.h): FitOptions::validate, the starts, the
// problem set-up, the solve and its summary, the residuals, the covariance against an
// independent finite-difference Gauss-Newton covariance, and the delay interval's kinks.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "sdtk/identify/error.h"
#include "sdtk/identify/fit.h"
#include "sdtk/identify/fit_stages.h"
#include "sdtk/identify/motor_model.h"
#include "sdtk/identify/simulate.h"
#include "sdtk/model/error.h"

using namespace sdtk::identify;
using namespace sdtk::identify::stages;
using Catch::Matchers::Contains;

namespace {

SimulationSpec prbs_log(double delay_s, double noise_std, std::uint64_t seed = 7) {
  SimulationSpec s;
  s.excitation = Excitation::kPrbs;
  s.duration_s = 3.0;
  s.rate_hz = 100.0;
  s.delay_s = delay_s;
  s.offset = 0.3;
  s.noise_std = noise_std;
  s.period_s = 0.1;
  s.seed = seed;
  return s;
}

/// A step log (output only, no command) with two steps at 50 Hz.
MotorLog step_log(double noise_std) {
  MotorLog log;
  log.name = "steps";
  log.spec.kind = LogKind::kStep;
  const int n = 250;
  log.t = Eigen::VectorXd::LinSpaced(n, 0.0, (n - 1) * 0.02);
  LogParameters truth;
  truth.amplitude = 5.7;
  truth.offset = -7.8;
  truth.step_times_s = {1.2345, 3.5071};
  log.y = simulate_output(log, 35.0, 0.0, truth);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, noise_std);
  for (int k = 0; k < n; ++k) log.y[k] += noise(rng);
  return log;
}

/// The stages up to the covariance, as fit_motor runs them.
struct Staged {
  std::vector<MotorLog> logs;
  FitOptions options;
  std::unique_ptr<FitProblem> problem;
  FitSummary summary;
  ResidualSummary residuals;
  Uncertainty uncertainty;
  Staged(std::vector<MotorLog> l, FitOptions o) : logs(std::move(l)), options(o) {
    problem = std::make_unique<FitProblem>(logs, fit_start(logs, options), options);
    summary = solve(*problem, options);
    residuals = assess_residuals(*problem, options);
    uncertainty = stages::uncertainty(*problem, residuals, options);
  }
};

}  // namespace

TEST_CASE("FitOptions validate names the field of each failed precondition") {
  CHECK_NOTHROW(FitOptions{}.validate());
  const auto refused = [](auto change, const char* field) {
    FitOptions o;
    change(o);
    CHECK_THROWS_AS(o.validate(), sdtk::InputError);
    CHECK_THROWS_WITH(o.validate(), Contains(field));
  };
  refused([](FitOptions& o) { o.delay_s = -0.001; }, "delay_s");
  refused([](FitOptions& o) { o.delay_s = std::nan(""); }, "delay_s");
  refused([](FitOptions& o) { o.max_delay_s = 0.0; }, "max_delay_s");
  refused([](FitOptions& o) { o.max_delay_s = INFINITY; }, "max_delay_s");
  refused([](FitOptions& o) { o.max_iterations = 0; }, "max_iterations");
  refused([](FitOptions& o) { o.max_relative_std = -1.0; }, "max_relative_std");
  refused([](FitOptions& o) { o.max_relative_std = std::nan(""); }, "max_relative_std");
  refused([](FitOptions& o) { o.rank_tolerance = 0.0; }, "rank_tolerance");
  refused([](FitOptions& o) { o.rank_tolerance = 1.0; }, "rank_tolerance");
  refused([](FitOptions& o) { o.autocorrelation_lags = 0; }, "autocorrelation_lags");
  FitOptions fixed;
  fixed.delay_s = 0.0;  // a fixed zero delay is valid
  CHECK_NOTHROW(fixed.validate());
  // fit_motor refuses the options before it reads a log
  FitOptions bad;
  bad.max_iterations = -3;
  const std::vector<MotorLog> logs = {simulate_log(prbs_log(0.0, 0.1))};
  CHECK_THROWS_AS(fit_motor(logs, bad), sdtk::InputError);
  CHECK_THROWS_WITH(fit_motor(logs, bad), Contains("max_iterations"));
}

TEST_CASE("command_log_start is exact for a noise-free log with a whole-sample delay") {
  const SimulationSpec s = prbs_log(0.02, 0.0);  // 2 samples at 100 Hz
  const MotorLog log = simulate_log(s);
  const LogStart start = command_log_start(log, FitOptions{});
  CHECK(start.delta == Approx(s.delta).epsilon(1e-6));
  CHECK(start.gain == Approx(s.Kf).epsilon(1e-6));
  CHECK(start.offset == Approx(s.offset).epsilon(1e-6));
  CHECK(start.delay_s == Approx(0.02).margin(1e-12));
  FitOptions fixed;
  fixed.delay_s = 0.01;  // held where the user puts it, however wrong
  CHECK(command_log_start(log, fixed).delay_s == 0.01);
}

TEST_CASE("step_log_start finds the steps within a sample and refuses a log without one") {
  const MotorLog log = step_log(0.05);
  const LogStart start = step_log_start(log);
  REQUIRE(start.steps.size() == 2);
  CHECK(start.steps[0] == Approx(1.2345).margin(0.02));
  CHECK(start.steps[1] == Approx(3.5071).margin(0.02));
  CHECK(start.gain == Approx(5.7).epsilon(0.1));
  MotorLog flat = log;
  flat.y.setConstant(1.0);
  CHECK_THROWS_AS(step_log_start(flat), sdtk::InputError);
}

TEST_CASE("fit_start takes the medians and leaves Kf undetermined by step logs alone") {
  const MotorLog a = simulate_log(prbs_log(0.02, 0.0));
  SimulationSpec sb = prbs_log(0.02, 0.0);
  sb.Kf = 200.0;
  sb.rate_hz = 200.0;
  const MotorLog b = simulate_log(sb);
  const FitStart both = fit_start({a, b, a}, FitOptions{});
  CHECK(both.logs.size() == 3);
  CHECK(both.Kf == Approx(120.0).epsilon(1e-6));  // the median of 120, 200, 120
  CHECK(both.min_step_s == Approx(1.0 / 200.0));
  const FitStart steps = fit_start({step_log(0.05)}, FitOptions{});
  CHECK(std::isnan(steps.Kf));
  CHECK(steps.delta > 0.0);
}

TEST_CASE("FitProblem sets up the blocks, bounds and fixed delays of the logs") {
  const std::vector<MotorLog> logs = {simulate_log(prbs_log(0.015, 0.1))};
  const FitStart start = fit_start(logs, FitOptions{});
  SECTION("estimated delay") {
    FitProblem p(logs, start, FitOptions{});
    CHECK(p.parameters().size() == 5);  // delta, Kf, offset, x0, delay
    CHECK(p.free_parameters().size() == 5);
    CHECK(p.num_residuals() == logs[0].size());
    CHECK(p.delta() == Approx(start.delta));
    CHECK(p.Kf() == Approx(start.Kf));
    const LogParameters v = p.log_values(0);
    CHECK(v.delay_s == Approx(start.logs[0].delay_s));
    CHECK(v.offset == Approx(start.logs[0].offset));
    CHECK(v.x0 == logs[0].u[0]);
    const auto& e = p.report().logs[0].parameters;
    REQUIRE(e.size() == 3);
    CHECK(e[2].name == "delay");
    CHECK(p.delay(0).upper == 0.1);  // max_delay_s
    CHECK(p.delay(0).lower == 0.0);
  }
  SECTION("fixed delay") {
    FitOptions fixed;
    fixed.delay_s = 0.012;
    FitProblem p(logs, fit_start(logs, fixed), fixed);
    CHECK(p.free_parameters().size() == 4);
    for (const Parameter* q : p.free_parameters()) CHECK(q->block != p.delay(0).block);
    CHECK(p.log_values(0).delay_s == Approx(0.012));
  }
  SECTION("a step log without a command: the amplitude instead of Kf") {
    const std::vector<MotorLog> steps = {step_log(0.05)};
    FitProblem p(steps, fit_start(steps, FitOptions{}), FitOptions{});
    CHECK_FALSE(p.report().Kf.estimated);
    CHECK(p.parameters().size() == 5);  // delta, amplitude, offset, two step times
    CHECK(p.report().logs[0].parameters[0].name == "amplitude");
  }
}

TEST_CASE("solve reports its termination and the solves the weights need") {
  const std::vector<MotorLog> one = {simulate_log(prbs_log(0.015, 0.1))};
  SECTION("one log, squared loss: one solve that converges and lowers the cost") {
    FitProblem p(one, fit_start(one, FitOptions{}), FitOptions{});
    const FitSummary s = solve(p, FitOptions{});
    CHECK(s.termination == FitTermination::kConverged);
    CHECK(s.converged());
    CHECK(s.solves == 1);
    CHECK(s.iterations >= 1);
    CHECK(s.final_cost <= s.initial_cost);
    CHECK(p.report().delta.value == p.delta());  // the estimates hold the solution
    CHECK_THAT(s.brief_report(), Contains("converged"));
  }
  SECTION("a robust loss or a second log: reweighted, two solves") {
    FitOptions huber;
    huber.loss = Loss::kHuber;
    FitProblem p(one, fit_start(one, huber), huber);
    CHECK(solve(p, huber).solves == 2);
    const std::vector<MotorLog> two = {one[0], simulate_log(prbs_log(0.015, 0.1, 8))};
    FitProblem q(two, fit_start(two, FitOptions{}), FitOptions{});
    CHECK(solve(q, FitOptions{}).solves == 2);
  }
  SECTION("one iteration allowed: the iteration limit, not convergence") {
    FitOptions short_run;
    short_run.max_iterations = 1;
    FitProblem p(one, fit_start(one, short_run), short_run);
    const FitSummary s = solve(p, short_run);
    CHECK(s.termination == FitTermination::kIterationLimit);
    CHECK_FALSE(s.converged());
    CHECK_THAT(s.brief_report(), Contains("iteration_limit"));
  }
}

TEST_CASE("assess_residuals gives sigma near the noise and the degrees of freedom") {
  const std::vector<MotorLog> logs = {simulate_log(prbs_log(0.015, 0.1))};
  FitProblem p(logs, fit_start(logs, FitOptions{}), FitOptions{});
  solve(p, FitOptions{});
  const ResidualSummary r = assess_residuals(p, FitOptions{});
  CHECK(r.dof == static_cast<int>(logs[0].size()) - 5);
  CHECK(p.report().parameters == 5);
  REQUIRE(r.block_length.size() == 1);
  CHECK(r.block_length[0] == 2);  // white noise decorrelates at lag 1
  // sigma is of the residuals divided by the start's noise scale, over the degrees of freedom
  const FitResult& f = p.report();
  const double n = static_cast<double>(logs[0].size());
  CHECK(f.sigma * f.logs[0].weight_scale == Approx(f.logs[0].residuals.rms * std::sqrt(n / r.dof)).epsilon(1e-12));
  CHECK(f.logs[0].residuals.rms == Approx(0.1).epsilon(0.15));
}

TEST_CASE("uncertainty matches sigma^2 (J'J)^-1 from finite differences of the model output") {
  const SimulationSpec spec = prbs_log(0.015, 0.1);
  Staged st({simulate_log(spec)}, FitOptions{});
  const MotorLog& log = st.logs[0];
  const FitResult& r = st.problem->report();
  REQUIRE(st.uncertainty.covariance_ok);
  // The output's derivatives in delta, Kf, offset, x0, delay (central differences, steps
  // well inside a sample so that no edge crosses one), in output units.
  const double delta = r.delta.value, Kf = r.Kf.value;
  const LogParameters v = r.logs[0].values;
  const std::array<double, 5> step = {1e-5 * delta, 1e-6 * Kf, 1e-6, 1e-6 * std::abs(v.x0), 1e-7};
  Eigen::MatrixXd J(log.size(), 5);
  for (int c = 0; c < 5; ++c) {
    std::array<double, 5> lo = {delta, Kf, v.offset, v.x0, v.delay_s}, hi = lo;
    lo[c] -= step[c];
    hi[c] += step[c];
    const auto out = [&](const std::array<double, 5>& q) {
      LogParameters w = v;
      w.offset = q[2], w.x0 = q[3], w.delay_s = q[4];
      return simulate_output(log, q[0], q[1], w);
    };
    J.col(c) = (out(hi) - out(lo)) / (2 * step[c]);
  }
  const double s2 = std::pow(r.sigma * r.logs[0].weight_scale, 2);  // back to output units
  const Eigen::MatrixXd C = s2 * (J.transpose() * J).inverse();
  const std::array<const Estimate*, 5> e = {&r.delta, &r.Kf, &r.logs[0].parameters[0], &r.logs[0].parameters[1],
                                            &r.logs[0].parameters[2]};
  for (int c = 0; c < 5; ++c) {
    INFO(e[c]->name);
    CHECK(e[c]->std == Approx(std::sqrt(C(c, c))).epsilon(0.02));
    // white noise: the colored correction changes little (x0, seen only in the first
    // transient, has too few blocks for its sandwich estimate to settle)
    if (c != 3) CHECK(e[c]->std_colored == Approx(e[c]->std).epsilon(0.3));
  }
  const double rho = C(0, 1) / std::sqrt(C(0, 0) * C(1, 1));
  CHECK(r.delta_Kf_correlation == Approx(rho).margin(0.02));
  CHECK_FALSE(std::any_of(st.uncertainty.rank_deficient.begin(), st.uncertainty.rank_deficient.end(),
                          [](bool b) { return b; }));
}

TEST_CASE("distance_to_kink measures to the next delay at which an edge crosses a sample") {
  const MotorLog log = simulate_log(prbs_log(0.0, 0.0));  // edges on the 10 ms grid
  CHECK(distance_to_kink(log, 0.013, 1) == Approx(0.007).margin(1e-9));
  CHECK(distance_to_kink(log, 0.013, -1) == Approx(0.003).margin(1e-9));
  CHECK(distance_to_kink(log, 0.02, 1) == Approx(0.01).margin(1e-9));  // on a kink: the next one
  CHECK(std::isinf(distance_to_kink(log, 0.0, -1)));                   // nothing below zero
}

TEST_CASE("delay_intervals continues the interval across a kink and leaves others alone") {
  // 10.3 ms lies just past a whole sample: the linearized interval reaches the kink at 10 ms.
  Staged near({simulate_log(prbs_log(0.0103, 0.1, 3))}, FitOptions{});
  Estimate& d = near.problem->report().logs[0].parameters[2];
  const double low = d.ci95_low, high = d.ci95_high, tau = d.value;
  const double below = distance_to_kink(near.logs[0], tau, -1), above = distance_to_kink(near.logs[0], tau, 1);
  REQUIRE((below < tau - low || above < high - tau));
  delay_intervals(*near.problem, near.uncertainty);
  CHECK(d.ci95_low < tau);
  CHECK(d.ci95_high > tau);
  CHECK((d.ci95_low != low || d.ci95_high != high));
  if (!(below < tau - low)) CHECK(d.ci95_low == low);  // an end that reaches no kink stays
  if (!(above < high - tau)) CHECK(d.ci95_high == high);

  // a long quiet log: the interval is far inside one sample, nothing to continue
  SimulationSpec quiet = prbs_log(0.015, 0.01);
  quiet.duration_s = 20.0;
  Staged far({simulate_log(quiet)}, FitOptions{});
  const Estimate& f = far.problem->report().logs[0].parameters[2];
  const double f_low = f.ci95_low, f_high = f.ci95_high;
  delay_intervals(*far.problem, far.uncertainty);
  CHECK(f.ci95_low == f_low);
  CHECK(f.ci95_high == f_high);
}
