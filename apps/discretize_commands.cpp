// Discretization commands: c2d, d2c, lqrd (docs/discretize.md). Each prints a summary, or
// with --json one JSON object; --out writes a file only after everything succeeded.
#include <CLI/CLI.hpp>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <numbers>
#include <yaml-cpp/yaml.h>

#include "cli_checks.h"
#include "command_registry.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/delay.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"

namespace sdtk::cli {
namespace {

using Eigen::MatrixXd;
using nlohmann::json;

void print_matrix(const std::string& name, const Eigen::Ref<const MatrixXd>& m) {
  fmt::print("{} ({}x{})\n", name, m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) fmt::print(" {:>14.7g}", m(i, j));
    fmt::print("\n");
  }
}

void print_poles(const std::string& title, const Eigen::VectorXcd& p) {
  fmt::print("{}:", title);
  for (const auto& x : p) {
    if (x.imag() == 0.0) fmt::print("  {:.9g}", x.real());
    else fmt::print("  {:.9g}{:+.9g}i", x.real(), x.imag());
  }
  fmt::print("\n");
}

/// The plant file, else the QBall-X4 X subsystem (3.32) of --model or Table 3.1.
StateSpace plant_or_default(const std::string& plant_path, const std::string& model_path) {
  if (!plant_path.empty()) return load_state_space(plant_path);
  return qball::x_position(model_or_default(model_path));
}

/// Writes a plant file that load_state_space reads back.
void save_plant(const std::string& path, const StateSpace& s, const std::map<std::string, std::string>& provenance) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap << YAML::Key << "Ts" << YAML::Value << s.Ts << YAML::Comment("s");
  for (const auto& [key, m] :
       {std::pair{"A", &s.A}, std::pair{"B", &s.B}, std::pair{"C", &s.C}, std::pair{"D", &s.D}}) {
    out << YAML::Key << key << YAML::Value;
    emit_matrix(out, *m);
  }
  out << YAML::Key << "provenance" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : provenance) out << YAML::Key << k << YAML::Value << v;
  out << YAML::EndMap << YAML::EndMap;
  write_output_file(path, std::string(out.c_str()) + "\n");
}

json system_json(const StateSpace& s, const std::string& method) {
  const auto dc = dc_gain(s);
  return {{"A", matrix_to_json(s.A)},
          {"B", matrix_to_json(s.B)},
          {"C", matrix_to_json(s.C)},
          {"D", matrix_to_json(s.D)},
          {"Ts", s.Ts},
          {"method", method},
          {"poles", eigenvalues_to_json(poles(s))},
          {"dc_gain", dc ? matrix_to_json(*dc) : json(nullptr)}};
}

void print_system(const StateSpace& s, const std::string& heading) {
  fmt::print("{}\n", heading);
  print_matrix("A", s.A);
  print_matrix("B", s.B);
  print_matrix("C", s.C);
  print_matrix("D", s.D);
  print_poles(s.is_discrete() ? "poles (z)" : "poles (s)", poles(s));
  if (const auto dc = dc_gain(s)) print_matrix("DC gain", *dc);
  else fmt::print("DC gain: infinite (pole at {})\n", s.is_discrete() ? "z = 1" : "s = 0");
}

struct C2dArgs {
  std::string plant, model, controller, method = "zoh", out;
  double Ts = 0.0, prewarp = 0.0, delay = 0.0;
  bool json = false;
};

void run_c2d(const C2dArgs& a) {
  const C2dMethod method = c2d_method_from_string(a.method);
  const C2dOptions options{a.prewarp};
  if (a.controller.empty()) {
    const StateSpace plant = plant_or_default(a.plant, a.model);
    StateSpace d;
    if (a.delay == 0.0) {
      d = c2d(plant, a.Ts, method, options);
    } else if (method == C2dMethod::kZoh) {
      d = zoh_with_input_delay(plant, a.Ts, a.delay);
    } else {
      const double samples = a.delay / a.Ts;
      if (samples > static_cast<double>(input_limits().max_matrix_dim))  // before the int below
        throw InputError(
            fmt::format("--delay {} s is {:.6g} samples of {} s, more than the matrix dimension limit {} "
                        "(SDTK_MAX_MATRIX_DIM)",
                        a.delay, samples, a.Ts, input_limits().max_matrix_dim));
      if (std::abs(samples - std::round(samples)) > 1e-9 * std::max(1.0, samples))
        throw InputError(
            fmt::format("--delay {} s is not a whole number of samples of {} s; a fractional delay "
                        "is exact only with --method zoh",
                        a.delay, a.Ts));
      d = delay_input_samples(c2d(plant, a.Ts, method, options), static_cast<int>(std::round(samples)));
    }
    json j = system_json(d, a.method);
    j["kind"] = "plant";
    j["delay_s"] = a.delay;
    if (method == C2dMethod::kPrewarp) j["prewarp_rad_s"] = a.prewarp;
    if (!a.out.empty())
      save_plant(a.out, d,
                 {{"c2d", a.method},
                  {"source", a.plant.empty() ? "QBall-X4 X subsystem (3.32)" : a.plant},
                  {"delay_s", fmt::format("{}", a.delay)}});
    if (a.json) return print_json(j);
    print_system(d, fmt::format("{} equivalent, Ts = {} s{}", a.method, a.Ts,
                                a.delay > 0.0 ? fmt::format(", input delay {} s", a.delay) : ""));
    return;
  }
  const ControllerFile k = load_controller(a.controller);
  const ControllerFile d = discretize_controller_file(k, a.Ts, method, options, a.controller);
  if (!a.out.empty()) save_controller(a.out, d);
  json j = system_json(d.controller, a.method);
  j["kind"] = "controller";
  if (method == C2dMethod::kPrewarp) j["prewarp_rad_s"] = a.prewarp;
  if (a.json) return print_json(j);
  print_system(d.controller, fmt::format("{} emulation of {}, Ts = {} s{}", a.method, a.controller, a.Ts,
                                         k.controller.states() == 0 ? " (static gain: unchanged)" : ""));
}

// File options are not checked by CLI11 (CLI::ExistingFile exits with its own code): the
// loaders open them and a missing file exits 2 with "FILE: cannot open file", like every
// other bad input (README: exit codes).
void register_c2d(CLI::App& app) {
  auto args = std::make_shared<C2dArgs>();
  auto* c = app.add_subcommand("c2d", "Discretize a plant (default: the QBall-X4 X subsystem) or a controller");
  c->add_option("--plant", args->plant, "Plant file (A, B, C, D); default the QBall-X4 X subsystem");
  c->add_option("--model", args->model, "QBall-X4 parameter file for the default plant");
  c->add_option("--controller", args->controller, "Continuous controller file to emulate");
  c->add_option("--Ts", args->Ts, "Sample period, s")->required()->check(positive_number());
  c->add_option("--method", args->method, "zoh | foh | tustin | prewarp | matched | impulse | euler | backward-euler")
      ->capture_default_str();
  c->add_option("--prewarp", args->prewarp, "Prewarp frequency, rad/s (required by --method prewarp, below pi/Ts)")
      ->check(positive_number());
  c->add_option("--delay", args->delay, "Input delay, s (fractional samples with zoh)")
      ->capture_default_str()
      ->check(non_negative_number());
  c->add_option("--out", args->out, "Write the discrete plant (or controller) file");
  c->add_flag("--json", args->json, "Print one JSON object");
  auto rules = std::make_shared<OptionRules>(c);
  rules
      ->only_if(
          "--prewarp", [args] { return args->method == "prewarp"; }, "it is the frequency of --method prewarp")
      .only_if(
          "--prewarp", [args] { return args->prewarp * args->Ts / 2.0 < std::numbers::pi / 2.0; },
          "it must be below the Nyquist frequency pi/Ts")
      .excludes("--controller", "--plant", "c2d discretizes either a plant or a controller")
      .excludes("--model", "--plant", "--model sets the default QBall-X4 plant, which --plant replaces")
      .excludes("--model", "--controller", "--model sets the default QBall-X4 plant, which is not used")
      .excludes("--delay", "--controller", "the input delay is a plant's");
  c->callback(checked(rules, [args] { run_c2d(*args); }));
}

struct D2cArgs {
  std::string plant, method = "zoh", out;
  double prewarp = 0.0;
  bool json = false;
};

void run_d2c(const D2cArgs& a) {
  const C2dMethod method = c2d_method_from_string(a.method);
  // Without a plant: the ZOH QBall-X4 X subsystem at 5 ms, which d2c takes back to (3.32).
  const StateSpace d =
      a.plant.empty() ? c2d(qball::x_position(qball::Parameters{}), 0.005, C2dMethod::kZoh) : load_state_space(a.plant);
  if (!d.is_discrete())
    throw InputError(fmt::format("{}: Ts is 0 (continuous); d2c needs a discrete plant with Ts > 0", a.plant));
  const StateSpace c = d2c(d, method, {a.prewarp});
  if (!a.out.empty()) save_plant(a.out, c, {{"d2c", a.method}, {"source", a.plant.empty() ? "default" : a.plant}});
  if (a.json) {
    json j = system_json(c, a.method);
    j["from_Ts"] = d.Ts;
    return print_json(j);
  }
  print_system(c, fmt::format("continuous system whose {} equivalent at Ts = {} s is the input", a.method, d.Ts));
}

void register_d2c(CLI::App& app) {
  auto args = std::make_shared<D2cArgs>();
  auto* c = app.add_subcommand("d2c", "Continuous system of a discrete one (zoh, tustin or prewarp)");
  c->add_option("--plant", args->plant, "Discrete plant file (Ts > 0); default the 5 ms ZOH QBall-X4 X subsystem");
  c->add_option("--method", args->method, "zoh | tustin | prewarp")
      ->capture_default_str()
      ->check(CLI::IsMember({"zoh", "tustin", "prewarp"}));
  c->add_option("--prewarp", args->prewarp, "Prewarp frequency, rad/s (required by --method prewarp)")
      ->check(positive_number());
  c->add_option("--out", args->out, "Write the continuous plant file");
  c->add_flag("--json", args->json, "Print one JSON object");
  auto rules = std::make_shared<OptionRules>(c);
  rules->only_if(
      "--prewarp", [args] { return args->method == "prewarp"; }, "it is the frequency of --method prewarp");
  c->callback(checked(rules, [args] { run_d2c(*args); }));
}

struct LqrdArgs {
  std::string plant, model, Q, out;
  double Ts = 0.005, rho = 1.0;
  bool json = false;
};

void run_lqrd(const LqrdArgs& a) {
  const StateSpace plant = plant_or_default(a.plant, a.model);
  if (plant.is_discrete()) throw InputError(fmt::format("{}: lqrd needs a continuous plant (Ts = 0)", a.plant));
  LqrWeights w = output_weights(plant.C, plant.inputs(), a.rho);
  if (!a.Q.empty()) {
    const YAML::Node root = load_yaml_file(a.Q);
    check_keys(root, {"Q", "R", "N"}, a.Q);
    w.Q = matrix_from_yaml(root, "Q", a.Q);
    if (auto R = optional_matrix_from_yaml(root, "R", a.Q)) w.R = *R;
    if (auto N = optional_matrix_from_yaml(root, "N", a.Q)) w.N = *N;
  }
  const LqrdDesign d = lqrd(plant.A, plant.B, w, a.Ts);
  const auto& s = d.sampled;
  const auto& r = d.riccati;
  if (!a.out.empty()) {
    const auto n = plant.states(), m = plant.inputs();
    save_controller(a.out, {{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, n), MatrixXd::Zero(m, 0), -r.K, a.Ts},
                            {{"design", "lqrd"},
                             {"Ts", fmt::format("{}", a.Ts)},
                             {"plant", a.plant.empty() ? "QBall-X4 X subsystem (3.32)" : a.plant},
                             {"weights", a.Q.empty() ? fmt::format("Q = C'C, R = {} I", a.rho) : a.Q}}});
  }
  if (a.json) {
    return print_json({{"K", matrix_to_json(r.K)},
                       {"X", matrix_to_json(r.X)},
                       {"eig", eigenvalues_to_json(r.closed_loop_eigenvalues)},
                       {"Qd", matrix_to_json(s.Qd)},
                       {"Rd", matrix_to_json(s.Rd)},
                       {"Nd", matrix_to_json(s.Nd)},
                       {"Ad", matrix_to_json(s.Ad)},
                       {"Bd", matrix_to_json(s.Bd)},
                       {"residual", r.relative_residual},
                       {"rcond", r.rcond},
                       {"Ts", a.Ts}});
  }
  fmt::print("lqrd: continuous cost sampled by Van Loan, Ts = {} s; u[k] = -K x[k]\n", a.Ts);
  print_matrix("K", r.K);
  print_matrix("X (cost matrix: J = x0' X x0)", r.X);
  print_poles("closed-loop eigenvalues (z)", r.closed_loop_eigenvalues);
  fmt::print("spectral radius {:.9g}, relative DARE residual {:.3g}\n", r.closed_loop_eigenvalues.cwiseAbs().maxCoeff(),
             r.relative_residual);
  print_matrix("Qd", s.Qd);
  print_matrix("Rd", s.Rd);
  print_matrix("Nd", s.Nd);
}

void register_lqrd(CLI::App& app) {
  auto args = std::make_shared<LqrdArgs>();
  auto* c = app.add_subcommand("lqrd", "Discrete LQR of the continuous cost over ZOH inputs (Van Loan + DARE)");
  c->add_option("--plant", args->plant, "Continuous plant file; default the QBall-X4 X subsystem");
  c->add_option("--model", args->model, "QBall-X4 parameter file for the default plant");
  c->add_option("--Ts", args->Ts, "Sample period, s")->capture_default_str()->check(positive_number());
  auto* weights = c->add_option("--weights", args->Q, "Weights file: Q, optional R (default rho I) and N");
  deprecated_alias(c, "--Q", weights, args->Q);
  c->add_option("--rho", args->rho, "R = rho I, with Q = C'C unless --weights is given")
      ->capture_default_str()
      ->check(positive_number());
  c->add_option("--out", args->out, "Write the static gain as a discrete controller file (u = -K x)");
  c->add_flag("--json", args->json, "Print one JSON object");
  auto rules = std::make_shared<OptionRules>(c);
  rules->excludes("--model", "--plant", "--model sets the default QBall-X4 plant, which --plant replaces")
      .only_if(
          "--rho", [args] { return args->Q.empty() || !load_yaml_file(args->Q)["R"]; }, "the weights file sets R");
  c->callback(checked(rules, [args] { run_lqrd(*args); }));
}

void register_discretize_commands(CLI::App& app) {
  register_c2d(app);
  register_d2c(app);
  register_lqrd(app);
}

}  // namespace

SDTK_REGISTER_COMMANDS(register_discretize_commands);

}  // namespace sdtk::cli
