// Stage 1 of compare(): the sweep over designs, methods and rates (compare_stages.h).
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <numbers>
#include <thread>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare_stages.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/hinf_norm.h"
#include "sdtk/synthesis/lqr.h"
#include "sdtk/synthesis/lyapunov.h"

namespace sdtk::compare_stages {
namespace {

using Eigen::MatrixXd;

LqrWeights weights_of(const QuadraticCost& c) { return {c.Q, c.R, c.N}; }

void require_state_feedback(const CompareDesign& d, CompareMethod m) {
  const auto n = d.plant.states();
  if (d.plant.C2.rows() != n || !d.plant.C2.isIdentity())
    throw InputError(
        fmt::format("compare: {} is a state feedback design; design '{}' does not measure the full state "
                    "(C2 != I)",
                    to_string(m), d.name));
}

// The linear simulation needs a non-zero first state (its metrics are relative to it).
bool simulates_linear(const CompareDesign& d, const CompareOptions& o) {
  return o.simulate && !d.vehicle && d.x0.size() > 0 && d.x0(0) != 0.0;
}

LinearSimulationSetup linear_setup(const CompareDesign& d, const CompareOptions& o, bool record) {
  LinearSimulationSetup s;
  s.x0 = d.x0;
  s.duration_s = o.simulation_s;
  s.computation_delay = o.computation_delay;
  s.record = record;
  return s;
}

constexpr const char* kNoDisturbedLinear =
    "simulation_disturbed and simulation_task: only on a vehicle model (the linear plant is flown without disturbance or task)";

// The vehicle's runs of controller k into r.
void fly_vehicle(const CompareDesign& d, const StateSpace& k, const CompareOptions& o, bool record, RateResult& r) {
  VehicleRuns runs = d.vehicle->simulate({d, k, o, record});
  r.simulation = runs.offset.metrics;
  r.response = std::move(runs.offset.trajectory);
  r.simulation_disturbed = runs.disturbed;
  r.simulation_task = runs.task.metrics;
  r.response_task = std::move(runs.task.trajectory);
}

// A design without a vehicle model: the linear plant's run from x0 under controller k into r,
// or the note why there is none.
void simulate_linear_plant(const CompareDesign& d, const StateSpace& k, const CompareOptions& o, bool record,
                           RateResult& r) {
  if (simulates_linear(d, o)) {
    HybridResult sim = simulate_linear(d.plant, k, linear_setup(d, o, record));
    r.simulation = sim.metrics;
    r.response = std::move(sim.trajectory);
    r.note = kNoDisturbedLinear;
  } else if (o.simulate) {
    r.note = "no simulation: x0(0) = 0";
  }
}

}  // namespace

StateSpace static_gain(const MatrixXd& D, double Ts) {
  return {MatrixXd::Zero(0, 0), MatrixXd::Zero(0, D.cols()), MatrixXd::Zero(D.rows(), 0), D, Ts};
}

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
  if (o.simulate && d.vehicle) {
    fly_vehicle(d, d.controller, o, true, r);
    r.simulation_disturbed.reset();
    r.note = "disturbed simulation only for sampled loops";
  } else {
    simulate_linear_plant(d, d.controller, o, true, r);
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
  if (o.simulate && d.vehicle) {
    fly_vehicle(d, k, o, record, r);
  } else {
    simulate_linear_plant(d, k, o, record, r);
  }
  return r;
}

DesignSummary summarize(const CompareDesign& d, const CompareOptions& o) {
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
                      : d.vehicle              ? SimulatedPlant::kVehicle
                      : simulates_linear(d, o) ? SimulatedPlant::kLinear
                                               : SimulatedPlant::kNone;
  if (s.simulated_plant == SimulatedPlant::kVehicle) {
    s.vehicle = d.vehicle->name;
    s.command_limit = d.vehicle->command_limit;
  }
  return s;
}

MethodResult method_slot(const CompareDesign& d, CompareMethod m, const DesignSummary& summary,
                         const CompareOptions& o) {
  MethodResult r;
  r.design = d.name;
  r.method = m;
  r.rates.resize(m == CompareMethod::kContinuous ? 1 : o.rates_hz.size());
  if (m == CompareMethod::kPrewarp && !summary.prewarp_rad_s) {
    r.skipped = true;
    r.note =
        "skipped: the loop gain sigma_max(K(jw) P22(jw)) never falls through 1 on 0.1 .. 1e5 rad/s, so "
        "there is no gain crossover to prewarp at";
    for (std::size_t i = 0; i < r.rates.size(); ++i) {
      r.rates[i].Ts_s = 1.0 / o.rates_hz[i];
      r.rates[i].note = r.note;
    }
  }
  return r;
}

DrawnPlants draw_plants(const std::vector<CompareDesign>& designs, const CompareOptions& o) {
  DrawnPlants draws(designs.size(), std::vector<std::vector<SampledPlant>>(o.rates_hz.size()));
  if (o.uncertainty.empty()) return draws;
  const std::vector<Eigen::VectorXd> scales = draw_scales(o.uncertainty, o.robust_samples, o.seed);
  std::vector<std::function<void()>> tasks;
  for (std::size_t di = 0; di < designs.size(); ++di)
    for (std::size_t i = 0; i < o.rates_hz.size(); ++i)
      tasks.push_back([&designs, &draws, &scales, di, i, Ts = 1.0 / o.rates_hz[i]] {
        const CompareDesign& d = designs[di];
        auto& plants = draws[di][i];
        plants.reserve(scales.size());
        for (const auto& s : scales) plants.push_back(sample_plant(d.plant_of(s), Ts, &d.cost, d.report_h2));
      });
  run_parallel(tasks);
  return draws;
}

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

namespace {

// Counts the finished evaluations for the caller's progress callback (which is called
// under a lock, from the worker threads).
class ProgressCounter {
 public:
  explicit ProgressCounter(const CompareProgress& progress) : progress_(progress) {}
  void set_total(int total) { total_ = total; }
  void operator()(const std::string& what) {
    const int now = ++done_;
    if (progress_) {
      std::lock_guard lock(mutex_);
      progress_(now, total_, what);
    }
  }

 private:
  const CompareProgress& progress_;
  std::mutex mutex_;
  std::atomic<int> done_{0};
  int total_ = 0;
};

// The tasks of one method of design d: the continuous loop, or each rate and, for an
// emulation, the largest stable period. They write into r and read the draws.
void add_method_tasks(const CompareDesign& d, const DesignSummary& s, CompareMethod m, const CompareOptions& o,
                      const std::vector<std::vector<SampledPlant>>& draws, MethodResult& r, ProgressCounter& report,
                      std::vector<std::function<void()>>& tasks) {
  const std::string label = fmt::format("{} {}", d.name, to_string(m));
  if (r.skipped) return;
  if (m == CompareMethod::kContinuous) {
    tasks.push_back([&, label] {
      r.rates[0] = continuous_result(d, s, o);
      report(label);
    });
    return;
  }
  for (std::size_t i = 0; i < o.rates_hz.size(); ++i) {
    const double f = o.rates_hz[i];
    tasks.push_back([&, m, f, i, label] {
      r.rates[i] = sampled_result(d, m, 1.0 / f, s, o, f == o.lab_rate_hz, o.uncertainty.empty() ? nullptr : &draws[i]);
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

}  // namespace

void sweep(const std::vector<CompareDesign>& designs, const CompareOptions& o, const DrawnPlants& draws, Comparison& c,
           const CompareProgress& progress) {
  ProgressCounter report(progress);
  std::vector<std::function<void()>> tasks;
  std::size_t slot = 0;
  for (std::size_t di = 0; di < designs.size(); ++di)
    for (CompareMethod m : designs[di].methods)
      add_method_tasks(designs[di], c.summaries[di], m, o, draws[di], c.results[slot++], report, tasks);
  report.set_total(static_cast<int>(tasks.size()));
  // The long simulations first, so that the cores stay busy to the end.
  std::reverse(tasks.begin(), tasks.end());
  run_parallel(tasks);
}

}  // namespace sdtk::compare_stages
