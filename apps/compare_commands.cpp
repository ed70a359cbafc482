// sdtk compare: which discrete controller to fly (discretize/compare.h).
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "cli_checks.h"
#include "cascade_commands.h"
#include "command_registry.h"
#include "compare_report.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/lab/qball_designs.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_model.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/lqr.h"

namespace sdtk::cli {
namespace {

struct CompareArgs {
  std::string model, plant, controller, out, uncertainty, vary;
  int samples = 500;
  std::vector<double> rates, x0;
  double rate = 500.0, rho = 1.0, duration = 15.0;
  double max_saturated_fraction = CompareOptions{}.max_saturated_fraction;
  double max_tilt_rad = CompareOptions{}.max_tilt_rad;
  bool delay = false, json = false, no_simulation = false, accept_unidentifiable = false;
  std::uint64_t seed = 1;
};

// --controller FILE: a continuous controller that must fit the design's plant.
StateSpace load_continuous_controller(const std::string& path, const GeneralizedPlant& plant) {
  const ControllerFile file = load_controller(path);
  const StateSpace& k = file.controller;
  if (k.is_discrete()) throw InputError(fmt::format("{}: Ts must be 0 (compare discretizes it)", path));
  if (k.inputs() != plant.measurements() || k.outputs() != plant.controls())
    throw InputError(
        fmt::format("{}: the controller has {} inputs and {} outputs; the plant has {} measurements and "
                    "{} controls",
                    path, k.inputs(), k.outputs(), plant.measurements(), plant.controls()));
  return k;
}

// --model FILE, refused when `sdtk identify` marked one of its parameters not identifiable
// (unless --accept-unidentifiable): the advice would rest on a number the logs do not determine.
QballModel vehicle_model(const CompareArgs& a) {
  if (a.model.empty()) return default_qball_model();
  QballModel m = load_qball_model(a.model);
  for (const auto& e : m.identified) {
    // A fit the model does not use (identify keeps the base Kf when its unit differs) is no risk.
    const bool applied = e.value == (e.name == "Kf" ? m.parameters.Kf : m.parameters.delta);
    if (e.identifiable || !applied || a.accept_unidentifiable) continue;
    throw InputError(
        fmt::format("{}: parameter '{}' = {:.6g} {} is marked NOT IDENTIFIABLE by sdtk identify from "
                    "the log(s) {} ({}); compare refuses advice built on it. Identify it from a log "
                    "that excites it, remove it from the file to use Table 3.1's value, or pass "
                    "--accept-unidentifiable",
                    a.model, e.name, e.value, e.unit, e.logs.empty() ? "(not named)" : e.logs,
                    e.reason.empty() ? "no reason recorded" : e.reason));
  }
  return m;
}

std::vector<CompareDesign> designs_from(const CompareArgs& a, const qball::Parameters& p) {
  std::vector<CompareDesign> designs;
  if (a.plant.empty()) {
    designs = {lab::qball_lqr_design(p, a.rho), lab::qball_h2_design(p)};
  } else if (is_generalized_plant_file(a.plant)) {
    const GeneralizedPlant g = load_generalized_plant(a.plant);
    if (g.is_discrete()) throw InputError(fmt::format("{}: Ts must be 0 (a continuous plant)", a.plant));
    designs = {h2_design(g)};
  } else {
    const StateSpace s = load_state_space(a.plant);
    if (s.is_discrete()) throw InputError(fmt::format("{}: Ts must be 0 (a continuous plant)", a.plant));
    designs = {lqr_design(s, a.rho)};
  }
  for (auto& d : designs) {
    if (!a.x0.empty()) {
      if (static_cast<int>(a.x0.size()) > d.plant.states())
        throw InputError(
            fmt::format("--x0 has {} entries, the {} plant {} states", a.x0.size(), d.name, d.plant.states()));
      d.x0.setZero();
      for (std::size_t i = 0; i < a.x0.size(); ++i) d.x0(i) = a.x0[i];
      if (d.vehicle && d.x0(0) == 0.0) throw InputError("--x0: the QBall-X4 simulation needs X(0) != 0");
    }
  }
  if (!a.controller.empty()) {
    // Without --plant: a dynamic controller replaces the H2 one, a static gain the LQR.
    const ControllerFile probe = load_controller(a.controller);
    const std::string target = !a.plant.empty() ? designs.front().name : probe.controller.states() > 0 ? "h2" : "lqr";
    for (auto& d : designs)
      if (d.name == target) d.controller = load_continuous_controller(a.controller, d.plant);
  }
  return designs;
}

// One line naming the vehicle model: the file (or Table 3.1) and each parameter with its source.
std::string model_summary(const QballModel& m) {
  const qball::Parameters& p = m.parameters;
  std::vector<std::string> parts;
  const std::pair<const char*, double> values[] = {{"Kf", p.Kf},   {"Ky", p.Ky},   {"delta", p.delta},
                                                   {"m", p.m},     {"l", p.l},     {"Ixx", p.Ixx},
                                                   {"Iyy", p.Iyy}, {"Izz", p.Izz}, {"g", p.g}};
  for (const auto& [name, v] : values) {
    const auto src = m.source.find(name);
    parts.push_back(
        fmt::format("{} {:.6g}{}", name, v, src != m.source.end() && src->second == "file" ? " (file)" : ""));
  }
  std::string identified;
  for (const auto& e : m.identified)
    identified +=
        fmt::format("; {} identified from {}{}", e.name, e.logs, e.identifiable ? "" : " (NOT IDENTIFIABLE, accepted)");
  return fmt::format("model: {} - {}; motor PWM [{:.4g}, {:.4g}] ({}), hover {:.4g}{}",
                     m.file.empty() ? "Table 3.1 (no --model)" : m.file, fmt::join(parts, ", "), p.pwm_min(),
                     p.pwm_max(), m.source.at("motor_pwm_max") == "file" ? "file" : "assumed", p.hover_command(),
                     identified);
}

std::string number(const std::optional<double>& v, const char* spec = "{:.4g}") {
  return v && std::isfinite(*v) ? fmt::format(fmt::runtime(spec), *v) : "-";
}

// The margins of each sampled method at the lab rate (margins.h), and the parameter draws.
void print_margins(const Comparison& c, const DesignSummary& s, std::size_t lab) {
  const bool robust = !c.options.uncertainty.empty(), h2 = s.continuous_h2.has_value();
  fmt::print("  margins at {:g} Hz{}:\n  {:<11} {:>14} {:>9} {:>21}", c.options.lab_rate_hz,
             robust ? fmt::format(", {} draws of {}", c.options.robust_samples, c.options.uncertainty.source) : "",
             "method", "delay_margin", "[periods]", "gain_margin");
  if (robust) fmt::print(" {:>8} {:>11} {:>11}", "stable%", h2 ? "h2_p50" : "cost_p50", h2 ? "h2_p95" : "cost_p95");
  fmt::print("\n");
  for (const auto& r : c.results) {
    if (r.design != s.design || r.method == CompareMethod::kContinuous) continue;
    const RateResult& x = r.rates[lab];
    const auto& dm = x.delay_margin;
    const bool has_delay = dm && dm->outcome != MarginOutcome::kUnstable;
    const double tau = !has_delay ? 0.0 : dm->outcome == MarginOutcome::kCapped ? dm->cap_s : *dm->delay_s;
    const std::string capped = has_delay && dm->outcome == MarginOutcome::kCapped ? ">=" : "";
    const auto& g = x.gain_margin;
    fmt::print("  {:<11} {:>14} {:>9} {:>21}", to_string(r.method),
               has_delay ? fmt::format("{}{:.4g} ms", capped, 1e3 * tau) : "-",
               has_delay ? fmt::format("{}{:.3g}", capped, tau / x.Ts_s) : "-",
               g && g->outcome != MarginOutcome::kUnstable
                   ? fmt::format("[{:.4g}, {}]", g->lower, g->upper ? fmt::format("{:.4g}", *g->upper) : "inf")
                   : "-");
    if (robust && x.robust)
      fmt::print(" {:>8} {:>11} {:>11}", fmt::format("{:.1f}", 100.0 * x.robust->stable_fraction),
                 number(h2 ? x.robust->h2_norm_p50 : x.robust->cost_p50, "{:.6g}"),
                 number(h2 ? x.robust->h2_norm_p95 : x.robust->cost_p95, "{:.6g}"));
    fmt::print("\n");
  }
}

// "diverged 0.41s", "sat 0.12s", or "flies" for a run; "-" without one.
std::string flight_cell(const std::optional<HybridMetrics>& m) {
  if (!m) return "-";
  if (m->diverged) return fmt::format("DIVERGED@{:.2f}s", m->diverged_at_s.value_or(m->simulated_s));
  return m->saturated_s && *m->saturated_s > 0 ? fmt::format("sat {:.2f}s", *m->saturated_s) : "flies";
}

void print_table(const Comparison& c, const std::string& model_line) {
  const auto& rates = c.options.rates_hz;
  const std::size_t lab =
      static_cast<std::size_t>(std::find(rates.begin(), rates.end(), c.options.lab_rate_hz) - rates.begin());
  fmt::print("sdtk compare: {} designs, rates {} Hz, lab rate {:g} Hz{}\n", c.summaries.size(), fmt::join(rates, ", "),
             c.options.lab_rate_hz, c.options.computation_delay ? ", one-sample computation delay" : "");
  fmt::print("{}\n", model_line);
  for (const auto& s : c.summaries) {
    fmt::print("\n{}: continuous cost {:.6g}{}{}\n", s.design, s.continuous_cost,
               s.continuous_h2 ? fmt::format(", continuous H2 norm {:.6g}", *s.continuous_h2) : "",
               s.prewarp_rad_s ? fmt::format(", prewarp at the gain crossover {:.4g} rad/s", *s.prewarp_rad_s) : "");
    fmt::print(
        "  at {:g} Hz (offset: from X = x0; task: the waypoint square):\n  {:<11} {:>10} {:>6} {:>10} {:>10} "
        "{:>9} {:>9} {:>10} {:>8} {:>9} {:>15} {:>15} {:>9}\n",
        c.options.lab_rate_hz, "method", "Ts_max[s]", "stable", "radius", "cost_ratio", "h2_norm", "settle[s]",
        "overshoot%", "peak|u|", s.simulated_plant == SimulatedPlant::kLinear ? "intersample(x1)" : "intersample[m]",
        "offset", "task", "tilt[rad]");
    for (const auto& r : c.results) {
      if (r.design != s.design) continue;
      const RateResult& x = r.method == CompareMethod::kContinuous ? r.rates[0] : r.rates[lab];
      const auto sim = x.simulation;
      const auto task = x.simulation_task;
      fmt::print("  {:<11} {:>10} {:>6} {:>10} {:>10} {:>9} {:>9} {:>10} {:>8} {:>9} {:>15} {:>15} {:>9}\n",
                 to_string(r.method),
                 r.skipped            ? "skipped"
                 : r.Ts_max_unbounded ? "inf"
                                      : number(r.Ts_max_s),
                 r.skipped  ? "-"
                 : x.stable ? "yes"
                            : "NO",
                 number(x.spectral_radius, "{:.6f}"), number(x.cost_ratio, "{:.6f}"), number(x.h2_norm, "{:.5g}"),
                 sim ? number(sim->settling_time_s, "{:.3f}") : "-",
                 sim ? fmt::format("{:.2f}", sim->overshoot_percent) : "-",
                 sim ? fmt::format("{:.4g}", sim->peak_u) : "-",
                 sim ? fmt::format("{:.2e}", sim->intersample_error_m) : "-", flight_cell(sim), flight_cell(task),
                 task && task->max_tilt_rad ? fmt::format("{:.3f}", *task->max_tilt_rad) : "-");
    }
    print_margins(c, s, lab);
    for (const auto& r : c.results)
      if (r.design == s.design && !r.note.empty()) fmt::print("  note ({}): {}\n", to_string(r.method), r.note);
    const bool h2 = s.continuous_h2.has_value();
    fmt::print("  {} against rate:\n  {:<11}", h2 ? "h2_norm" : "cost_ratio", "method");
    for (double f : rates) fmt::print(" {:>9}", fmt::format("{:g}Hz", f));
    fmt::print("\n");
    for (const auto& r : c.results) {
      if (r.design != s.design || r.method == CompareMethod::kContinuous) continue;
      fmt::print("  {:<11}", to_string(r.method));
      for (const auto& x : r.rates)
        fmt::print(" {:>9}", r.skipped  ? "skipped"
                             : x.stable ? number(h2 ? x.h2_norm : x.cost_ratio, "{:.5g}")
                                        : "unstable");
      fmt::print("\n");
    }
  }
  fmt::print("\n");
  for (const auto& rec : c.recommendations)
    fmt::print("fly ({}): {} - {}\n", rec.design, rec.method ? to_string(*rec.method) : "NOTHING", rec.reason);
}

// A one-line bar on stderr, redrawn in place; only on a terminal, so logs and pipes stay clean.
class ProgressBar {
 public:
  void operator()(int done, int total, const std::string& what) {
    if (!on_terminal_) return;
    const int width = 30, filled = total > 0 ? width * done / total : width;
    fmt::print(stderr, "\r[{}{}] {:3d}/{:d} {:<40.40}", std::string(filled, '#'), std::string(width - filled, '.'),
               done, total, what);
    if (done == total) fmt::print(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool on_terminal_ = isatty(fileno(stderr)) != 0;
};

void add_compare(CLI::App& app) {
  auto args = std::make_shared<CompareArgs>();
  auto* cmd =
      app.add_subcommand("compare",
                         "Compare discrete controllers (emulation by ZOH/Tustin/prewarp, dlqr, lqrd, discrete H2) "
                         "over sample rates: poles, Ts_max, exact sampled-data cost, H2 norm, nonlinear simulation");
  cmd->add_option("--model", args->model, "QBall-X4 parameter file (default: Table 3.1)");
  cmd->add_flag("--accept-unidentifiable", args->accept_unidentifiable,
                "use a --model whose parameters identify marked not identifiable");
  cmd->add_option("--max-saturated-fraction", args->max_saturated_fraction,
                  "a method with a motor at its limit for longer than this fraction of the waypoint task is not "
                  "recommended")
      ->capture_default_str()
      ->check(number_between(0.0, 1.0));
  cmd->add_option("--max-tilt", args->max_tilt_rad, "flight envelope: largest |theta| in the waypoint task, rad")
      ->capture_default_str()
      ->check((positive_number() & number_between(0.0, 1.5)).description("a number in (0, 1.5]"));
  cmd->add_option("--plant", args->plant, "plant file (LQR design) or generalized plant file (H2 design)");
  cmd->add_option("--controller", args->controller, "continuous controller file replacing the design's controller");
  cmd->add_option("--rate", args->rate, "lab sample rate, Hz (the report recommends for it)")
      ->capture_default_str()
      ->check(positive_number());
  cmd->add_option("--rates", args->rates,
                  "sample rates in Hz, replacing the default sweep around --rate (e.g. 1000,500,100)")
      ->delimiter(',')
      ->check(positive_number());
  cmd->add_option("--rho", args->rho, "LQR input weight R = rho I")->capture_default_str()->check(positive_number());
  cmd->add_option("--x0", args->x0, "initial plant state of the cost (default 0.5 on the first state)")
      ->delimiter(',')
      ->check(finite_number());
  cmd->add_option("--duration", args->duration, "simulated time, s")->capture_default_str()->check(positive_number());
  cmd->add_option("--seed", args->seed, "seed of the disturbance and noise")->capture_default_str();
  auto* uncertainty = cmd->add_option("--uncertainty", args->uncertainty,
                                      "fit.json of `sdtk identify --out`: draw delta and Kf from its covariance and "
                                      "evaluate every controller on the drawn plants");
  auto* vary = cmd->add_option("--vary", args->vary,
                               "independent 1-sigma relative uncertainty, e.g. delta=10%,Kf=5% (instead of "
                               "--uncertainty)");
  auto* samples = cmd->add_option("--samples", args->samples, "parameter draws of --uncertainty / --vary")
                      ->capture_default_str()
                      ->check(CLI::Range(1, 100000));
  uncertainty->excludes(vary);
  cmd->add_flag("--delay", args->delay, "one sample of computation delay in every sampled loop");
  cmd->add_flag("--no-simulation", args->no_simulation, "skip the nonlinear simulations");
  cmd->add_flag("--json", args->json, "print one JSON object instead of the table");
  cmd->add_option("--out", args->out, "write CSV, PNG figures and report.md into this directory");
  auto rules = std::make_shared<OptionRules>(cmd);
  rules->excludes("--duration", "--no-simulation", "it sets the nonlinear simulation");
  rules->excludes("--model", "--plant", "the QBall-X4 model does not apply to --plant (its linear plant is simulated)");
  rules->needs("--accept-unidentifiable", "--model", "it accepts the parameters of a --model FILE");
  // The envelope and saturation checks judge the QBall-X4's waypoint task, which a linear
  // --plant has no motors or tilt for and --no-simulation does not fly.
  for (const char* vehicle : {"--max-tilt", "--max-saturated-fraction"}) {
    rules->excludes(vehicle, "--plant", "it judges the QBall-X4's waypoint task; a linear plant has no tilt or motors");
    rules->excludes(vehicle, "--no-simulation", "it judges the simulated waypoint task");
  }
  // --seed seeds the disturbed simulation and the parameter draws: it needs one of them.
  rules->only_if(
      "--seed",
      [args, uncertainty, vary] { return !args->no_simulation || uncertainty->count() > 0 || vary->count() > 0; },
      "it seeds the nonlinear simulation and the parameter draws, and --no-simulation without "
      "--uncertainty / --vary leaves neither");
  auto cascade = add_cascade_options(cmd);
  cmd->callback(checked(rules, [args, cascade, cmd, uncertainty, vary, samples] {
    const CompareArgs& a = *args;
    if (run_cascade_if_selected(*cmd, *cascade, {a.model, a.out, a.duration, !a.no_simulation, a.json})) return;
    // The draws rebuild the QBall-X4 from perturbed parameters; a --plant file has none.
    for (const auto* opt : {uncertainty, vary})
      if (opt->count() > 0 && !a.plant.empty())
        throw CLI::ValidationError(opt->get_name(), "applies to the QBall-X4 designs only, not to --plant");
    if (samples->count() > 0 && uncertainty->count() == 0 && vary->count() == 0)
      throw CLI::ValidationError("--samples", "applies only with --uncertainty or --vary");
    CompareOptions o;
    o.lab_rate_hz = a.rate;
    o.rates_hz = a.rates.empty() ? default_rates_hz(a.rate) : a.rates;
    if (!a.rates.empty() && std::find(o.rates_hz.begin(), o.rates_hz.end(), a.rate) == o.rates_hz.end())
      o.rates_hz.push_back(a.rate);
    o.computation_delay = a.delay;
    o.seed = a.seed;
    const QballModel model = vehicle_model(a);
    if (a.plant.empty()) o.model_json = to_json(model);
    o.simulation_s = a.duration;
    o.simulate = !a.no_simulation;
    if (!a.uncertainty.empty()) o.uncertainty = uncertainty_from_fit(a.uncertainty, lab::qball_parameter_names());
    if (vary->count() > 0) {
      try {
        o.uncertainty = uncertainty_from_vary(a.vary, lab::qball_parameter_names());
      } catch (const InputError& e) {
        throw CLI::ValidationError("--vary", e.what());
      }
    }
    o.robust_samples = a.samples;
    o.max_saturated_fraction = a.max_saturated_fraction;
    o.max_tilt_rad = a.max_tilt_rad;
    o.validate();
    const std::vector<CompareDesign> designs = designs_from(a, model.parameters);
    ProgressBar bar;
    const Comparison c = compare(designs, o, bar);
    const std::string model_line =
        !a.plant.empty() ? fmt::format("plant: {} (linear, simulated as such)", a.plant) : model_summary(model);
    if (!a.out.empty()) write_compare_report(c, a.out, model_line, model.parameters);
    if (a.json) {
      print_json(to_json(c));
    } else {
      print_table(c, model_line);
      if (!a.out.empty()) fmt::print("report written to {}/report.md\n", a.out);
    }
  }));
}

SDTK_REGISTER_COMMANDS(add_compare);

}  // namespace
}  // namespace sdtk::cli
