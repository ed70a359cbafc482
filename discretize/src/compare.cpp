#include "sdtk/discretize/compare.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <numbers>
#include <thread>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/model/io.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/hinf_norm.h"
#include "sdtk/synthesis/lqr.h"
#include "sdtk/synthesis/lyapunov.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;

StateSpace static_gain(const MatrixXd& D, double Ts) {
  return {MatrixXd::Zero(0, 0), MatrixXd::Zero(0, D.cols()), MatrixXd::Zero(D.rows(), 0), D, Ts};
}

LqrWeights weights_of(const QuadraticCost& c) { return {c.Q, c.R, c.N}; }

void require_state_feedback(const CompareDesign& d, CompareMethod m) {
  const auto n = d.plant.states();
  if (d.plant.C2.rows() != n || !d.plant.C2.isIdentity())
    throw InputError(
        fmt::format("compare: {} is a state feedback design; design '{}' does not measure the full state "
                    "(C2 != I)",
                    to_string(m), d.name));
}

// The discrete controller of method m at period Ts.
StateSpace discrete_controller(const CompareDesign& d, CompareMethod m, double Ts, std::optional<double> prewarp) {
  switch (m) {
    case CompareMethod::kZoh: return discretize_controller(d.controller, Ts, C2dMethod::kZoh);
    case CompareMethod::kTustin: return discretize_controller(d.controller, Ts, C2dMethod::kTustin);
    case CompareMethod::kPrewarp:
      if (!prewarp) throw DiscretizeError("prewarp: the loop has no gain crossover to prewarp at");
      if (*prewarp * Ts >= std::numbers::pi)
        throw DiscretizeError(fmt::format("prewarp: w Ts = {:.3g} >= pi, the crossover {:.4g} rad/s is above Nyquist",
                                          *prewarp * Ts, *prewarp));
      return discretize_controller(d.controller, Ts, C2dMethod::kPrewarp, {*prewarp});
    case CompareMethod::kDlqr:
      require_state_feedback(d, m);
      return static_gain(-dlqr_zoh(d.plant.A, d.plant.B2, weights_of(d.cost), Ts).K, Ts);
    case CompareMethod::kLqrd:
      require_state_feedback(d, m);
      return static_gain(-lqrd(d.plant.A, d.plant.B2, weights_of(d.cost), Ts).riccati.K, Ts);
    case CompareMethod::kDh2: return h2_synthesis(sampled_h2_plant(d.plant, Ts)).controller;
    case CompareMethod::kDh2Current:
      return h2_synthesis(sampled_h2_plant(d.plant, Ts), DiscreteH2Form::kCurrent).controller;
    case CompareMethod::kContinuous: break;
  }
  throw InputError("compare: the continuous design has no discrete controller");
}

HybridSetup simulation_setup(const CompareDesign& d, const CompareOptions& o) {
  HybridSetup s;
  s.parameters = o.parameters;
  s.measurement = *d.qball_measurement;
  s.initial_X_m = d.x0(0);
  s.duration_s = o.simulation_s;
  s.computation_delay = o.computation_delay;
  s.seed = o.seed;
  return s;
}

HybridSetup task_setup(const CompareDesign& d, const CompareOptions& o, bool record) {
  HybridSetup s = simulation_setup(d, o);
  s.task = o.task;
  s.record = record;
  return s;
}

// The linear simulation needs a non-zero first state (its metrics are relative to it).
bool simulates_linear(const CompareDesign& d, const CompareOptions& o) {
  return o.simulate && !d.qball_measurement && d.x0.size() > 0 && d.x0(0) != 0.0;
}

LinearSimulationSetup linear_setup(const CompareDesign& d, const CompareOptions& o, bool record) {
  LinearSimulationSetup s;
  s.x0 = d.x0;
  s.duration_s = o.simulation_s;
  s.computation_delay = o.computation_delay;
  s.record = record;
  return s;
}

constexpr const char* kNoDisturbedLinear = "simulation_disturbed and simulation_task: only for the nonlinear QBall-X4";

RateResult continuous_result(const CompareDesign& d, const DesignSummary& summary, const CompareOptions& o) {
  RateResult r;
  r.Ts_s = 0.0;
  const StateSpace cl = closed_loop(d.plant, d.controller);
  r.poles = cl.A.eigenvalues();
  r.stable = r.poles.real().maxCoeff() < 0.0;
  r.cost = summary.continuous_cost;
  r.cost_ratio = 1.0;
  r.h2_norm = summary.continuous_h2;
  r.hinf_norm = summary.continuous_hinf;
  if (o.simulate && d.qball_measurement) {
    HybridSetup s = simulation_setup(d, o);
    s.record = true;
    HybridResult sim = simulate_continuous(d.controller, s);
    r.simulation = sim.metrics;
    r.response = std::move(sim.trajectory);
    HybridResult task = simulate_continuous(d.controller, task_setup(d, o, true));
    r.simulation_task = task.metrics;
    r.response_task = std::move(task.trajectory);
    r.note = "disturbed simulation only for sampled loops";
  } else if (simulates_linear(d, o)) {
    HybridResult sim = simulate_linear(d.plant, d.controller, linear_setup(d, o, true));
    r.simulation = sim.metrics;
    r.response = std::move(sim.trajectory);
    r.note = kNoDisturbedLinear;
  } else if (o.simulate) {
    r.note = "no simulation: x0(0) = 0";
  }
  return r;
}

RateResult sampled_result(const CompareDesign& d, CompareMethod m, double Ts, const DesignSummary& summary,
                          const CompareOptions& o, bool record, const std::vector<SampledPlant>* draws) {
  RateResult r;
  r.Ts_s = Ts;
  StateSpace k;
  try {
    k = discrete_controller(d, m, Ts, summary.prewarp_rad_s);
  } catch (const NumericalError& e) {
    r.note = e.what();
    return r;
  }
  const SampledLoop loop = sample_loop(d.plant, k, o.computation_delay);
  r.poles = loop_poles(loop);
  r.spectral_radius = spectral_radius(loop);
  r.stable = *r.spectral_radius < 1.0;
  if (r.stable) {
    r.cost = sampled_data_cost(loop, d.cost, d.x0);
    r.cost_ratio = *r.cost / summary.continuous_cost;
    if (d.report_h2) {
      r.h2_norm = sampled_data_h2_norm(d.plant, k, o.computation_delay);
      r.hinf_norm = sampled_data_hinf_norm(d.plant, k, o.computation_delay).norm;
    }
  }
  r.delay_margin = delay_margin(d.plant, k, o.computation_delay, o.delay_margin);
  r.gain_margin = gain_margin(d.plant, k, o.computation_delay, o.gain_margin);
  if (draws) r.robust = robust_statistics(*draws, k, o.computation_delay, d.x0);
  if (o.simulate && d.qball_measurement) {
    HybridSetup s = simulation_setup(d, o);
    s.record = record;
    HybridResult clean = simulate_hybrid(k, s);
    r.simulation = clean.metrics;
    r.response = std::move(clean.trajectory);
    s.record = false;
    s.disturbances = true;
    r.simulation_disturbed = simulate_hybrid(k, s).metrics;
    HybridResult task = simulate_hybrid(k, task_setup(d, o, record));
    r.simulation_task = task.metrics;
    r.response_task = std::move(task.trajectory);
  } else if (simulates_linear(d, o)) {
    HybridResult sim = simulate_linear(d.plant, k, linear_setup(d, o, record));
    r.simulation = sim.metrics;
    r.response = std::move(sim.trajectory);
    r.note = kNoDisturbedLinear;
  } else if (o.simulate) {
    r.note = "no simulation: x0(0) = 0";
  }
  return r;
}

std::size_t lab_position(const CompareOptions& o) {
  const auto lab = std::find(o.rates_hz.begin(), o.rates_hz.end(), o.lab_rate_hz);
  if (lab == o.rates_hz.end())
    throw InputError(fmt::format("compare: the lab rate {} Hz is not among the rates", o.lab_rate_hz));
  return static_cast<std::size_t>(lab - o.rates_hz.begin());
}

void validate(const std::vector<CompareDesign>& designs, const CompareOptions& o) {
  o.validate();
  if (o.rates_hz.empty()) throw InputError("compare: no sample rates given");
  for (double f : o.rates_hz)
    if (!(f > 0.0) || !std::isfinite(f)) throw InputError(fmt::format("compare: rate {} Hz must be positive", f));
  lab_position(o);
  for (const auto& d : designs) {
    d.plant.validate(fmt::format("compare: design '{}' plant", d.name));
    d.controller.validate(fmt::format("compare: design '{}' controller", d.name));
    if (d.plant.is_discrete() || d.controller.is_discrete())
      throw InputError(fmt::format("compare: design '{}' must be continuous (plant and controller Ts = 0)", d.name));
    if (d.x0.size() != d.plant.states())
      throw InputError(fmt::format("compare: design '{}' x0 has {} entries, the plant {} states", d.name, d.x0.size(),
                                   d.plant.states()));
    if (d.qball_measurement && (d.plant.states() < 5 || d.qball_measurement->cols() != 5))
      throw InputError(fmt::format("compare: design '{}' cannot drive the QBall-X4 simulation", d.name));
    if (!o.uncertainty.empty() && !d.plant_of)
      throw InputError(fmt::format("compare: parameter uncertainty ({}) needs a parameter model; design '{}' has none",
                                   o.uncertainty.source, d.name));
  }
  o.delay_margin.validate();
  o.gain_margin.validate();
  if (!o.uncertainty.empty() && o.robust_samples < 1)
    throw InputError(fmt::format("compare: {} robustness samples; at least 1", o.robust_samples));
}

// The plants of the parameter draws, prepared at each rate: draws[design][rate][draw].
using DrawnPlants = std::vector<std::vector<std::vector<SampledPlant>>>;

void add_draw_tasks(const std::vector<CompareDesign>& designs, const CompareOptions& o, DrawnPlants& draws,
                    std::vector<std::function<void()>>& tasks) {
  draws.assign(designs.size(), std::vector<std::vector<SampledPlant>>(o.rates_hz.size()));
  if (o.uncertainty.empty()) return;
  const std::vector<qball::Parameters> parameters =
      draw_parameters(o.parameters, o.uncertainty, o.robust_samples, o.seed);
  for (std::size_t di = 0; di < designs.size(); ++di)
    for (std::size_t i = 0; i < o.rates_hz.size(); ++i)
      tasks.push_back([&designs, &draws, parameters, di, i, Ts = 1.0 / o.rates_hz[i]] {
        const CompareDesign& d = designs[di];
        auto& plants = draws[di][i];
        plants.reserve(parameters.size());
        for (const auto& p : parameters) plants.push_back(sample_plant(d.plant_of(p), Ts, &d.cost, d.report_h2));
      });
}

// Runs tasks on the machine's cores; each task writes only its own result slot.
void run_parallel(std::vector<std::function<void()>>& tasks) {
  const unsigned workers = std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(), tasks.size()));
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (std::size_t i; (i = next++) < tasks.size();) {
      try {
        tasks[i]();
      } catch (...) {
        std::lock_guard lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

std::optional<double> value_or_null(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? v : std::nullopt;
}

nlohmann::json to_json(const std::optional<double>& v) {
  return value_or_null(v) ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json to_json(const std::optional<HybridMetrics>& m) {
  if (!m) return nullptr;
  return {{"settling_time_s", to_json(m->settling_time_s)},
          {"overshoot_percent", m->overshoot_percent},
          {"peak_u", m->peak_u},
          {"intersample_error_m", m->intersample_error_m},
          {"diverged", m->diverged},
          {"diverged_at_s", to_json(m->diverged_at_s)},
          {"saturated_s", to_json(m->saturated_s)},
          {"max_tilt_rad", to_json(m->max_tilt_rad)},
          {"simulated_s", m->simulated_s}};
}

// The sentences of the eligibility checks, from the task run at the lab rate.
std::string task_failure(const EligibilityContext& x) {
  const auto& t = x.at_lab.simulation_task;
  if (!t || !t->diverged) return "";
  return fmt::format("diverged in the waypoint task at t = {:.3g} s (|theta| {:.3g} rad, peak |u| {:.3g} PWM)",
                     t->diverged_at_s.value_or(t->simulated_s), t->max_tilt_rad.value_or(0.0), t->peak_u);
}

std::string envelope_failure(const EligibilityContext& x) {
  const auto& t = x.at_lab.simulation_task;
  const double limit = x.comparison.options.max_tilt_rad;
  if (!t || !t->max_tilt_rad || *t->max_tilt_rad <= limit) return "";
  return fmt::format("leaves the flight envelope in the waypoint task: |theta| up to {:.3g} rad (limit {:.3g} rad)",
                     *t->max_tilt_rad, limit);
}

std::string saturation_failure(const EligibilityContext& x) {
  const auto& t = x.at_lab.simulation_task;
  const double fraction = x.comparison.options.max_saturated_fraction;
  if (!t || !t->saturated_s || !(t->simulated_s > 0)) return "";
  const double share = *t->saturated_s / t->simulated_s;
  if (share <= fraction) return "";
  return fmt::format(
      "a motor is at its limit for {:.3g} s of the {:.3g} s waypoint task ({:.3g} %, limit {:.3g} %; "
      "peak |u| {:.3g} PWM)",
      *t->saturated_s, t->simulated_s, 100.0 * share, 100.0 * fraction, t->peak_u);
}

nlohmann::json delay_margin_json(const std::optional<DelayMargin>& m) {
  if (!m || m->outcome == MarginOutcome::kUnstable) return nullptr;
  return m->outcome == MarginOutcome::kCapped ? m->cap_s : *m->delay_s;
}

nlohmann::json gain_margin_json(const std::optional<GainMargin>& g) {
  if (!g || g->outcome == MarginOutcome::kUnstable) return nullptr;
  return nlohmann::json::array({g->lower, to_json(g->upper)});
}

nlohmann::json to_json(const std::optional<RobustStatistics>& r) {
  if (!r) return nullptr;
  return {{"samples", r->samples},
          {"stable_fraction", r->stable_fraction},
          {"cost_p50", to_json(r->cost_p50)},
          {"cost_p95", to_json(r->cost_p95)},
          {"h2_norm_p50", to_json(r->h2_norm_p50)},
          {"h2_norm_p95", to_json(r->h2_norm_p95)}};
}

}  // namespace

bool is_emulation(CompareMethod m) {
  return m == CompareMethod::kZoh || m == CompareMethod::kTustin || m == CompareMethod::kPrewarp;
}

namespace {

// The LQR design's plant: z = [C x; sqrt(rho) u], the full state measured, no noise input.
GeneralizedPlant lqr_plant(const StateSpace& x, double rho) {
  const int n = x.states(), m = x.inputs();
  GeneralizedPlant g;
  g.A = x.A;
  g.B1 = MatrixXd::Zero(n, 0);
  g.B2 = x.B;
  g.C1 = MatrixXd::Zero(n + m, n);
  g.C1.topRows(n) = x.C;
  g.D12 = MatrixXd::Zero(n + m, m);
  g.D12.bottomRows(m) = std::sqrt(rho) * MatrixXd::Identity(m, m);
  g.D11 = MatrixXd::Zero(n + m, 0);
  g.C2 = MatrixXd::Identity(n, n);
  g.D21 = MatrixXd::Zero(n, 0);
  g.D22 = MatrixXd::Zero(n, m);
  return g;
}

}  // namespace

CompareDesign lqr_design(const StateSpace& plant, double rho) {
  if (plant.is_discrete()) throw InputError("lqr_design: the plant must be continuous (Ts = 0)");
  const LqrWeights w = output_weights(plant.C, plant.inputs(), rho);
  const int n = plant.states(), m = plant.inputs();
  CompareDesign d;
  d.name = "lqr";
  d.plant = lqr_plant(plant, rho);
  d.controller = static_gain(-lqr(plant.A, plant.B, w).K, 0.0);
  d.cost = {w.Q, w.R, MatrixXd::Zero(n, m)};
  d.x0 = Eigen::VectorXd::Zero(n);
  d.x0(0) = 0.5;
  d.methods = {CompareMethod::kContinuous, CompareMethod::kZoh, CompareMethod::kDlqr, CompareMethod::kLqrd};
  return d;
}

CompareDesign h2_design(const GeneralizedPlant& plant) {
  if (plant.is_discrete()) throw InputError("h2_design: the generalized plant must be continuous (Ts = 0)");
  CompareDesign d;
  d.name = "h2";
  d.plant = plant;
  d.controller = h2_synthesis(plant).controller;
  d.cost = {plant.C1.transpose() * plant.C1, plant.D12.transpose() * plant.D12, plant.C1.transpose() * plant.D12};
  d.x0 = Eigen::VectorXd::Zero(plant.states());
  d.x0(0) = 0.5;
  d.methods = {CompareMethod::kContinuous, CompareMethod::kZoh, CompareMethod::kTustin,
               CompareMethod::kPrewarp,    CompareMethod::kDh2, CompareMethod::kDh2Current};
  d.report_h2 = true;
  return d;
}

CompareDesign qball_lqr_design(const qball::Parameters& p, double rho) {
  CompareDesign d = lqr_design(qball::x_position(p), rho);
  d.plant_of = [rho](const qball::Parameters& q) { return lqr_plant(qball::x_position(q), rho); };
  d.qball_measurement = MatrixXd::Identity(5, 5);
  return d;
}

CompareDesign qball_h2_design(const qball::Parameters& p) {
  CompareDesign d = h2_design(qball::h2_seed_plant(p));
  d.plant_of = [](const qball::Parameters& q) { return qball::h2_seed_plant(q); };
  d.qball_measurement = d.plant.C2.leftCols(5);
  return d;
}

std::optional<double> crossover_frequency(const GeneralizedPlant& plant, const StateSpace& k) {
  const StateSpace p22{plant.A, plant.B2, plant.C2, MatrixXd::Zero(plant.measurements(), plant.controls()), 0.0};
  const auto gain = [&](double w) {
    const std::complex<double> s(0.0, w);
    const Eigen::MatrixXcd L = -transfer_at(k, s) * transfer_at(p22, s);
    return Eigen::JacobiSVD<Eigen::MatrixXcd>(L).singularValues()(0);
  };
  const int points = 601;
  const double lo = -1.0, hi = 5.0;
  std::optional<double> crossing;
  double prev_w = std::pow(10.0, lo), prev_g = gain(prev_w);
  for (int i = 1; i < points; ++i) {
    const double w = std::pow(10.0, lo + (hi - lo) * i / (points - 1)), g = gain(w);
    if (prev_g >= 1.0 && g < 1.0) {
      double a = std::log(prev_w), b = std::log(w);
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        (gain(std::exp(mid)) >= 1.0 ? a : b) = mid;
      }
      crossing = std::exp(0.5 * (a + b));
    }
    prev_w = w;
    prev_g = g;
  }
  return crossing;
}

std::vector<double> default_rates_hz(double lab_rate_hz) {
  std::vector<double> rates;
  for (int i = 0; i <= 8; ++i) rates.push_back(std::round(std::pow(10.0, 1.0 + i / 4.0) * 1e6) / 1e6);
  rates.push_back(lab_rate_hz);
  rates.push_back(100.0);
  std::sort(rates.begin(), rates.end(), std::greater<>());
  rates.erase(std::unique(rates.begin(), rates.end()), rates.end());
  return rates;
}

Comparison compare(const std::vector<CompareDesign>& designs, const CompareOptions& o,
                   const CompareProgress& progress) {
  validate(designs, o);
  Comparison c;
  c.options = o;
  std::vector<std::function<void()>> tasks;
  // Slots first (tasks hold references into them), then the work.
  for (const auto& d : designs) {
    DesignSummary s;
    s.design = d.name;
    s.continuous_cost = continuous_loop_cost(d.plant, d.controller, d.cost, d.x0);
    if (!std::isfinite(s.continuous_cost))
      throw NumericalError(fmt::format("compare: the continuous design '{}' does not stabilize its plant", d.name));
    if (d.report_h2) {
      s.continuous_h2 = h2_norm(closed_loop(d.plant, d.controller));
      s.continuous_hinf = hinf_norm(closed_loop(d.plant, d.controller)).norm;
    }
    if (std::find(d.methods.begin(), d.methods.end(), CompareMethod::kPrewarp) != d.methods.end())
      s.prewarp_rad_s = crossover_frequency(d.plant, d.controller);
    s.simulated_plant = !o.simulate              ? SimulatedPlant::kNone
                        : d.qball_measurement    ? SimulatedPlant::kNonlinearQBall
                        : simulates_linear(d, o) ? SimulatedPlant::kLinear
                                                 : SimulatedPlant::kNone;
    c.summaries.push_back(s);
    for (CompareMethod m : d.methods) {
      MethodResult r;
      r.design = d.name;
      r.method = m;
      r.rates.resize(m == CompareMethod::kContinuous ? 1 : o.rates_hz.size());
      if (m == CompareMethod::kPrewarp && !s.prewarp_rad_s) {
        r.skipped = true;
        r.note =
            "skipped: the loop gain sigma_max(K(jw) P22(jw)) never falls through 1 on 0.1 .. 1e5 rad/s, so "
            "there is no gain crossover to prewarp at";
        for (std::size_t i = 0; i < r.rates.size(); ++i) {
          r.rates[i].Ts_s = 1.0 / o.rates_hz[i];
          r.rates[i].note = r.note;
        }
      }
      c.results.push_back(std::move(r));
    }
  }
  // The parameter draws' plants first: every method at a rate evaluates on the same ones.
  DrawnPlants draws;
  std::vector<std::function<void()>> draw_tasks;
  add_draw_tasks(designs, o, draws, draw_tasks);
  run_parallel(draw_tasks);
  std::size_t slot = 0;
  std::mutex progress_mutex;
  std::atomic<int> done{0};
  int total = 0;
  const auto report = [&](const std::string& what) {
    const int now = ++done;
    if (progress) {
      std::lock_guard lock(progress_mutex);
      progress(now, total, what);
    }
  };
  for (std::size_t di = 0; di < designs.size(); ++di) {
    const CompareDesign& d = designs[di];
    const DesignSummary& s = c.summaries[di];
    for (CompareMethod m : d.methods) {
      MethodResult& r = c.results[slot++];
      const std::string label = fmt::format("{} {}", d.name, to_string(m));
      if (r.skipped) continue;
      if (m == CompareMethod::kContinuous) {
        tasks.push_back([&, label] {
          r.rates[0] = continuous_result(d, s, o);
          report(label);
        });
        continue;
      }
      for (std::size_t i = 0; i < o.rates_hz.size(); ++i) {
        const double f = o.rates_hz[i];
        tasks.push_back([&, m, f, i, di, label] {
          r.rates[i] =
              sampled_result(d, m, 1.0 / f, s, o, f == o.lab_rate_hz, o.uncertainty.empty() ? nullptr : &draws[di][i]);
          report(fmt::format("{} at {:g} Hz", label, f));
        });
      }
      if (is_emulation(m)) {
        tasks.push_back([&, m, label] {
          try {
            r.Ts_max_s = largest_stable_period(
                [&](double Ts) {
                  return sample_loop(d.plant, discrete_controller(d, m, Ts, s.prewarp_rad_s), o.computation_delay);
                },
                o.stability_search);
            r.Ts_max_unbounded = !r.Ts_max_s;
          } catch (const NumericalError& e) {
            // Unstable already at the search's smallest period: no Ts_max, and the rates say so.
            r.note = fmt::format("Ts_max not defined: {}", e.what());
          }
          report(label + " Ts_max");
        });
      }
    }
  }
  total = static_cast<int>(tasks.size());
  // The long simulations first, so that the cores stay busy to the end.
  std::reverse(tasks.begin(), tasks.end());
  run_parallel(tasks);
  c.recommendations = recommend(c);
  return c;
}

namespace {

// Why a method stable at the lab rate may still not be flown: a delay margin under one
// period (the loop would not survive one more sample of latency) or, with uncertainty,
// instability in more than 1 % of the parameter draws. nullopt when it qualifies.
std::optional<std::string> margin_shortfall(const RateResult& at, const CompareOptions& o) {
  const auto& dm = at.delay_margin;
  if (!dm || dm->outcome == MarginOutcome::kUnstable) return "without a delay margin";
  if (dm->outcome == MarginOutcome::kFound && *dm->delay_s < at.Ts_s)
    return fmt::format("delay margin {:.3g} ms < one period", 1e3 * *dm->delay_s);
  if (!o.uncertainty.empty() && (!at.robust || at.robust->stable_fraction < kMinStableFraction))
    return fmt::format("stable in only {:.1f} % of the draws", at.robust ? 100.0 * at.robust->stable_fraction : 0.0);
  return std::nullopt;
}

// ", delay margin 6.8 ms (3.4 periods), gain margin [0.41, 3.2], stable in 100 % of 500 draws (...)".
std::string margins_phrase(const RateResult& at) {
  std::string out;
  if (const auto& dm = at.delay_margin; dm && dm->outcome != MarginOutcome::kUnstable) {
    const double tau = dm->outcome == MarginOutcome::kCapped ? dm->cap_s : *dm->delay_s;
    out += fmt::format(", delay margin {}{:.4g} ms ({:.3g} periods)",
                       dm->outcome == MarginOutcome::kCapped ? ">= " : "", 1e3 * tau, tau / at.Ts_s);
  }
  if (const auto& g = at.gain_margin; g && g->outcome != MarginOutcome::kUnstable)
    out += fmt::format(", gain margin [{:.4g}, {}]", g->lower, g->upper ? fmt::format("{:.4g}", *g->upper) : "inf");
  if (const auto& r = at.robust) {
    out += fmt::format(", stable in {:.1f} % of {} parameter draws", 100.0 * r->stable_fraction, r->samples);
    if (r->h2_norm_p95) out += fmt::format(" (H2 norm p95 {:.6g})", *r->h2_norm_p95);
    else if (r->cost_p95) out += fmt::format(" (cost p95 {:.6g})", *r->cost_p95);
  }
  return out;
}

}  // namespace

void CompareOptions::validate() const {
  if (!(max_saturated_fraction >= 0.0 && max_saturated_fraction <= 1.0))
    throw InputError(fmt::format("compare: max_saturated_fraction = {} must be within [0, 1]", max_saturated_fraction));
  if (!(max_tilt_rad > 0.0 && max_tilt_rad <= 1.5))
    throw InputError(fmt::format("compare: max_tilt_rad = {} must be within (0, 1.5] rad", max_tilt_rad));
  if (!(simulation_s > 0.0) || !std::isfinite(simulation_s))
    throw InputError(fmt::format("compare: simulation_s = {} must be positive", simulation_s));
}

std::vector<EligibilityCheck> default_eligibility_checks() {
  return {{"stable",
           [](const EligibilityContext& x) -> std::string {
             if (x.method.skipped) return x.method.note;
             const auto& v = x.summary.continuous_h2 ? x.at_lab.h2_norm : x.at_lab.cost_ratio;
             if (x.at_lab.stable && value_or_null(v)) return "";
             return x.at_lab.spectral_radius
                        ? fmt::format("unstable (spectral radius {:.6g})", *x.at_lab.spectral_radius)
                        : fmt::format("no discrete controller ({})", x.at_lab.note);
           }},
          {"task", task_failure},
          {"envelope", envelope_failure},
          {"saturation", saturation_failure},
          {"margins", [](const EligibilityContext& x) -> std::string {
             return margin_shortfall(x.at_lab, x.comparison.options).value_or("");
           }}};
}

namespace {

std::string first_failure(const std::vector<EligibilityCheck>& checks, const EligibilityContext& x,
                          std::string& check) {
  for (const auto& c : checks) {
    std::string why = c.failure(x);
    if (!why.empty()) {
      check = c.name;
      return why;
    }
  }
  return "";
}

// "flies the waypoint task (saturated 0.12 s, max |theta| 0.08 rad)" or why it was not checked.
std::string vehicle_sentence(const Comparison& c, const DesignSummary& s, const RateResult& at) {
  if (const auto& t = at.simulation_task)
    return fmt::format("flies the {:.3g} s waypoint task (max |theta| {:.3g} rad, a motor at its limit {:.3g} s)",
                       t->simulated_s, t->max_tilt_rad.value_or(0.0), t->saturated_s.value_or(0.0));
  if (!c.options.simulate) return "not checked on the vehicle (no simulation)";
  return s.simulated_plant == SimulatedPlant::kLinear ? "checked on the linear plant only (no vehicle task)" : "";
}

std::string offset_sentence(const RateResult& at, SimulatedPlant plant) {
  if (!at.simulation) return "";
  if (at.simulation->diverged)
    return fmt::format(", but diverges from the initial offset at t = {:.3g} s",
                       at.simulation->diverged_at_s.value_or(at.simulation->simulated_s));
  if (at.simulation->settling_time_s)
    return fmt::format(", settles from the initial offset in {:.3g} s on the {}", *at.simulation->settling_time_s,
                       plant == SimulatedPlant::kLinear ? "linear plant" : "nonlinear plant");
  return "";
}

// What the design asks of the motors in the task against what they give: "the motors give
// |u_theta| <= 0.0286 PWM at hover; the task runs ask up to 3.48 PWM (122 x)".
std::string limits_sentence(const Comparison& c, const DesignSummary& s) {
  if (s.simulated_plant != SimulatedPlant::kNonlinearQBall) return "";
  const qball::Parameters& p = c.options.parameters;
  const double available = std::min(p.hover_command() - p.pwm_min(), p.pwm_max() - p.hover_command());
  // The continuous loop's run is the design's own demand (a diverging sampled run's peak is
  // its runaway, not a demand).
  double asked = 0.0;
  for (const auto& r : c.results)
    if (r.design == s.design && r.method == CompareMethod::kContinuous && r.rates[0].simulation_task)
      asked = r.rates[0].simulation_task->peak_u;
  if (!(asked > available)) return "";
  return fmt::format(
      ". The motors give |u_theta| <= {:.3g} PWM about hover; in the task the continuous design "
      "asks up to {:.3g} PWM ({:.3g} x): it needs more than the actuator limits",
      available, asked, asked / available);
}

}  // namespace

std::size_t Comparison::lab_index() const { return lab_position(options); }

std::vector<Recommendation> recommend(const Comparison& c, const std::vector<EligibilityCheck>& checks) {
  const std::size_t li = c.lab_index();
  std::vector<Recommendation> out;
  for (const auto& s : c.summaries) {
    Recommendation rec;
    rec.design = s.design;
    rec.criterion = s.continuous_h2 ? "h2_norm" : "cost_ratio";
    const auto criterion = [&](const RateResult& r) {
      return value_or_null(s.continuous_h2 ? r.h2_norm : r.cost_ratio);
    };
    const MethodResult* best = nullptr;
    const MethodResult* smallest = nullptr;
    std::vector<std::string> others;
    for (const auto& r : c.results) {
      if (r.design != s.design || r.method == CompareMethod::kContinuous) continue;
      const RateResult& at = r.rates[li];
      std::string check;
      const std::string why = first_failure(checks, {c, s, r, at}, check);
      if (!why.empty()) {
        rec.excluded.push_back({r.method, check, why});
        others.push_back(fmt::format("{} {}", to_string(r.method), why));
        continue;
      }
      others.push_back(fmt::format("{} {:.6g}", to_string(r.method), *criterion(at)));
      // Methods come in order of simplicity; a later one must be better by more than 0.1 %.
      if (!best || *criterion(at) < *criterion(best->rates[li]) * (1.0 - 1e-3)) best = &r;
      if (!smallest || *criterion(at) < *criterion(smallest->rates[li])) smallest = &r;
    }
    if (!best) {
      rec.reason = fmt::format("no sampled {} controller is fit to fly at {:g} Hz: {}", s.design, c.options.lab_rate_hz,
                               fmt::join(others, "; "));
      rec.reason += limits_sentence(c, s);
    } else {
      const RateResult& at = best->rates[li];
      rec.method = best->method;
      const std::string standing =
          smallest == best
              ? fmt::format("has the smallest {}, {:.6g}", rec.criterion, *criterion(at))
              : fmt::format("has {} {:.6g}, within 0.1 % of the smallest ({} {:.6g}) and simpler", rec.criterion,
                            *criterion(at), to_string(smallest->method), *criterion(smallest->rates[li]));
      rec.reason = fmt::format(
          "at {:g} Hz {} {} among the methods fit to fly (all: {}; continuous {:.6g}), "
          "spectral radius {:.6g}",
          c.options.lab_rate_hz, to_string(best->method), standing, fmt::join(others, "; "),
          s.continuous_h2 ? *s.continuous_h2 : 1.0, at.spectral_radius.value_or(0.0));
      if (const std::string v = vehicle_sentence(c, s, at); !v.empty()) rec.reason += ", " + v;
      rec.reason += offset_sentence(at, s.simulated_plant);
      if (best->Ts_max_s)
        rec.reason += fmt::format(", stable up to Ts = {:.4g} s ({:.3g} times the lab period)", *best->Ts_max_s,
                                  *best->Ts_max_s * c.options.lab_rate_hz);
      rec.reason += margins_phrase(at);
    }
    out.push_back(rec);
  }
  return out;
}

namespace {

nlohmann::json excluded_json(const std::vector<Exclusion>& excluded) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& e : excluded)
    out.push_back({{"method", to_string(e.method)}, {"check", e.check}, {"reason", e.reason}});
  return out;
}

}  // namespace

nlohmann::json to_json(const Comparison& c) {
  nlohmann::json j;
  j["lab_rate_hz"] = c.options.lab_rate_hz;
  j["rates_hz"] = c.options.rates_hz;
  j["computation_delay"] = c.options.computation_delay;
  j["seed"] = c.options.seed;
  j["simulation_s"] = c.options.simulate ? nlohmann::json(c.options.simulation_s) : nlohmann::json(nullptr);
  const Eigen::Matrix2d& rc = c.options.uncertainty.relative_covariance;
  j["uncertainty"] = c.options.uncertainty.empty()
                         ? nlohmann::json(nullptr)
                         : nlohmann::json{{"source", c.options.uncertainty.source},
                                          {"samples", c.options.robust_samples},
                                          {"relative_covariance", {{rc(0, 0), rc(0, 1)}, {rc(1, 0), rc(1, 1)}}}};
  j["delay_margin_cap_samples"] = c.options.delay_margin.max_delay_samples;
  j["gain_margin_search"] = {c.options.gain_margin.min_gain, c.options.gain_margin.max_gain};
  j["task"] = {{"waypoints_m", c.options.task.xy},
               {"hold_s", c.options.task.hold_s},
               {"ramp_s", c.options.task.ramp_s},
               {"duration_s", c.options.task.duration_s()}};
  j["max_saturated_fraction"] = c.options.max_saturated_fraction;
  j["max_tilt_rad"] = c.options.max_tilt_rad;
  const bool vehicle = std::any_of(c.summaries.begin(), c.summaries.end(), [](const DesignSummary& s) {
    return s.simulated_plant == SimulatedPlant::kNonlinearQBall;
  });
  // The QBall-X4 model the designs and simulations were made with (the CLI sets it unless
  // --plant); a caller's QBall-X4 comparison without one used Table 3.1.
  j["model"] = c.options.model ? to_json(*c.options.model)
               : vehicle       ? to_json(default_qball_model())
                               : nlohmann::json(nullptr);
  j["summaries"] = nlohmann::json::array();
  for (const auto& s : c.summaries)
    j["summaries"].push_back({{"design", s.design},
                              {"continuous_cost", s.continuous_cost},
                              {"continuous_h2_norm", to_json(s.continuous_h2)},
                              {"continuous_hinf_norm", to_json(s.continuous_hinf)},
                              {"prewarp_rad_s", to_json(s.prewarp_rad_s)}});
  j["designs"] = nlohmann::json::array();
  for (const auto& r : c.results) {
    nlohmann::json rates = nlohmann::json::array();
    for (const auto& x : r.rates) {
      rates.push_back({{"Ts", x.Ts_s},
                       {"rate_hz", x.Ts_s > 0 ? nlohmann::json(1.0 / x.Ts_s) : nlohmann::json(nullptr)},
                       {"stable", x.stable},
                       {"spectral_radius", to_json(x.spectral_radius)},
                       {"poles", eigenvalues_to_json(x.poles)},
                       {"cost", to_json(x.cost)},
                       {"cost_ratio", to_json(x.cost_ratio)},
                       {"h2_norm", to_json(x.h2_norm)},
                       {"hinf_norm", to_json(x.hinf_norm)},
                       {"simulation", to_json(x.simulation)},
                       {"simulation_disturbed", to_json(x.simulation_disturbed)},
                       {"delay_margin_s", delay_margin_json(x.delay_margin)},
                       {"delay_margin_capped", x.delay_margin && x.delay_margin->outcome == MarginOutcome::kCapped},
                       {"gain_margin", gain_margin_json(x.gain_margin)},
                       {"robust", to_json(x.robust)},
                       {"simulation_task", to_json(x.simulation_task)},
                       {"note", x.note}});
    }
    j["designs"].push_back({{"design", r.design},
                            {"method", to_string(r.method)},
                            {"Ts_max", to_json(r.Ts_max_s)},
                            {"Ts_max_unbounded", r.Ts_max_unbounded},
                            {"skipped", r.skipped},
                            {"note", r.note},
                            {"rates", rates}});
  }
  j["recommendations"] = nlohmann::json::array();
  for (const auto& rec : c.recommendations)
    j["recommendations"].push_back(
        {{"design", rec.design},
         {"method", rec.method ? nlohmann::json(to_string(*rec.method)) : nlohmann::json(nullptr)},
         {"criterion", rec.criterion},
         {"reason", rec.reason},
         {"excluded", excluded_json(rec.excluded)}});
  return j;
}

}  // namespace sdtk
