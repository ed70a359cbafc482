// Synthesis commands: care, dare, lqr, dlqr, lqe, dlqe, kalmd, h2, h2norm, hinfnorm, lyap, dlyap
// (docs/synthesis.md).
// Each prints a summary, or with --json one JSON object; --out writes a controller file
// only after the design succeeded.
#include <CLI/CLI.hpp>
#include <ctime>
#include <fmt/chrono.h>
#include <fmt/format.h>
#include <iostream>

#include "cli_checks.h"
#include "command_registry.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/h2_lmi.h"
#include "sdtk/synthesis/hinf_norm.h"
#include "sdtk/synthesis/kalman.h"
#include "sdtk/synthesis/lqr.h"
#include "sdtk/synthesis/lyapunov.h"
#include "sdtk/synthesis/matrix_equations.h"
#include "sdtk/synthesis/riccati.h"
#include "sdtk/synthesis/riccati_problem.h"

namespace sdtk::cli {
namespace {

using Eigen::MatrixXd;
using nlohmann::json;

constexpr double kDefaultTs = 0.005;  // s, the sample period of the reference ZOH model

std::string matrix_text(const Eigen::Ref<const MatrixXd>& m) {
  if (m.size() == 0) return "  (empty)\n";
  std::string out;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    out += " ";
    for (Eigen::Index j = 0; j < m.cols(); ++j) out += fmt::format(" {:>13.6g}", m(i, j) + 0.0);  // no "-0"
    out += "\n";
  }
  return out;
}

std::string eigenvalue_text(const Eigen::VectorXcd& e) {
  std::string out;
  for (Eigen::Index i = 0; i < e.size(); ++i) {
    out += e(i).imag() == 0.0 ? fmt::format("  {:.6g}\n", e(i).real())
                              : fmt::format("  {:.6g} {:+.6g}i\n", e(i).real(), e(i).imag());
  }
  return out;
}

void print_block(const std::string& title, const Eigen::Ref<const MatrixXd>& m) {
  fmt::print("{}\n{}", title, matrix_text(m));
}

json riccati_json(const RiccatiSolution& s) {
  return {{"X", matrix_to_json(s.X)},
          {"K", matrix_to_json(s.K)},
          {"eig", eigenvalues_to_json(s.closed_loop_eigenvalues)},
          {"residual", s.relative_residual},
          {"rcond", s.rcond}};
}

// "sdtk <command> --opt value ...", rebuilt from the options the user gave (for provenance).
std::string command_line(const CLI::App& sub) {
  std::string out = "sdtk " + sub.get_name();
  for (const CLI::Option* opt : sub.get_options()) {
    if (opt->count() == 0 || opt->get_name() == "--help") continue;
    out += " " + opt->get_name();
    if (opt->get_expected_min() > 0)
      for (const auto& r : opt->results()) out += " " + r;
  }
  return out;
}

std::string utc_now() { return fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", fmt::gmtime(std::time(nullptr))); }

void write_controller(const std::string& path, const StateSpace& k, std::map<std::string, std::string> provenance) {
  provenance["date"] = utc_now();
  save_controller(path, ControllerFile{k, std::move(provenance)});
}

// A named system: what the commands print as "plant".
struct NamedSystem {
  StateSpace sys;
  std::string name;
};

NamedSystem plant_or_default(const std::string& path, const std::string& model) {
  if (!path.empty()) return {load_state_space(path), path};
  return {qball::x_position(model_or_default(model)), "built-in QBall-X4 X subsystem (3.32)"};
}

// The discrete plant for dlqr / dlqe: the file's own discrete plant, or the ZOH equivalent
// of a continuous one at --Ts.
NamedSystem discrete_plant(NamedSystem p, double ts, const std::string& command) {
  if (p.sys.is_discrete()) {
    if (ts > 0.0 && ts != p.sys.Ts)
      throw InputError(
          fmt::format("{}: {} is discrete with Ts = {} s, but --Ts {} was given", command, p.name, p.sys.Ts, ts));
    return p;
  }
  if (!(ts > 0.0))
    throw InputError(
        fmt::format("{}: {} is continuous (no Ts key); give a discrete plant file (Ts > 0) or --Ts "
                    "to discretize it with a zero-order hold",
                    command, p.name));
  p.sys = c2d(p.sys, ts, C2dMethod::kZoh);
  p.name += fmt::format(", ZOH at Ts = {} s", ts);
  return p;
}

NamedSystem continuous_plant(NamedSystem p, const std::string& command, const std::string& discrete_command) {
  if (p.sys.is_discrete())
    throw InputError(
        fmt::format("{}: {} is discrete (Ts = {} s); use `sdtk {}`", command, p.name, p.sys.Ts, discrete_command));
  return p;
}

MatrixXd symmetric_from_yaml(const YAML::Node& root, const std::string& key, const std::string& file,
                             Eigen::Index size) {
  const MatrixXd m = matrix_from_yaml(root, key, file);
  if (m.rows() != size || m.cols() != size)
    throw InputError(fmt::format("{}: key '{}' is {}x{}, expected {}x{}", file, key, m.rows(), m.cols(), size, size));
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-12 * std::max(1.0, m.cwiseAbs().maxCoeff()))
    throw InputError(fmt::format("{}: key '{}' is not symmetric", file, key));
  return m;
}

struct WeightOptions {
  std::string file;
  double rho = 1.0;
  std::vector<double> x_max, u_max;
};

LqrWeights weights_for(const WeightOptions& o, const StateSpace& sys, std::string* description) {
  const int n = sys.states(), m = sys.inputs();
  if (!o.file.empty()) {
    const YAML::Node root = load_yaml_file(o.file);
    check_keys(root, {"Q", "R", "N"}, o.file);
    LqrWeights w;
    w.Q = symmetric_from_yaml(root, "Q", o.file, n);
    w.R = symmetric_from_yaml(root, "R", o.file, m);
    w.N = optional_matrix_from_yaml(root, "N", o.file).value_or(MatrixXd::Zero(n, m));
    if (w.N.rows() != n || w.N.cols() != m)
      throw InputError(fmt::format("{}: key 'N' is {}x{}, expected {}x{}", o.file, w.N.rows(), w.N.cols(), n, m));
    *description = "from " + o.file;
    return w;
  }
  if (!o.x_max.empty() || !o.u_max.empty()) {
    if (static_cast<int>(o.x_max.size()) != n || static_cast<int>(o.u_max.size()) != m)
      throw InputError(fmt::format("Bryson's rule needs {} values for --x-max and {} for --u-max (got {} and {})", n, m,
                                   o.x_max.size(), o.u_max.size()));
    *description = "Bryson's rule";
    return bryson_weights(Eigen::Map<const Eigen::VectorXd>(o.x_max.data(), n),
                          Eigen::Map<const Eigen::VectorXd>(o.u_max.data(), m));
  }
  *description = fmt::format("Q = C'C, R = {} I", o.rho);
  return output_weights(sys.C, m, o.rho);
}

void add_weight_options(CLI::App* sub, WeightOptions& o) {
  auto* file = sub->add_option("--weights", o.file, "YAML/JSON file with Q, R and optional N");
  auto* rho = sub->add_option("--rho", o.rho, "R = rho I with Q = C'C (default 1)")->check(positive_number());
  auto* x = sub->add_option("--x-max", o.x_max, "Bryson's rule: largest acceptable state values (inf: unweighted)")
                ->delimiter(',')
                ->check(positive_or_infinite());
  auto* u = sub->add_option("--u-max", o.u_max, "Bryson's rule: largest acceptable inputs")
                ->delimiter(',')
                ->check(positive_number());
  file->excludes(rho)->excludes(x)->excludes(u);
  rho->excludes(x)->excludes(u);
  x->needs(u);
  u->needs(x);
}

struct NoiseOptions {
  std::string file;
  double qn = 1.0, rn = 1.0;
};

NoiseModel noise_for(const NoiseOptions& o, const StateSpace& sys, std::string* description) {
  const int n = sys.states(), p = sys.outputs();
  if (!o.file.empty()) {
    const YAML::Node root = load_yaml_file(o.file);
    check_keys(root, {"G", "Qn", "Rn", "Nn"}, o.file);
    NoiseModel noise;
    noise.G = optional_matrix_from_yaml(root, "G", o.file).value_or(MatrixXd::Identity(n, n));
    if (noise.G.rows() != n)
      throw InputError(
          fmt::format("{}: key 'G' has {} rows, expected {} (the plant's states)", o.file, noise.G.rows(), n));
    noise.Qn = symmetric_from_yaml(root, "Qn", o.file, noise.G.cols());
    noise.Rn = symmetric_from_yaml(root, "Rn", o.file, p);
    noise.Nn = optional_matrix_from_yaml(root, "Nn", o.file).value_or(MatrixXd::Zero(noise.G.cols(), p));
    if (noise.Nn.rows() != noise.G.cols() || noise.Nn.cols() != p)
      throw InputError(fmt::format("{}: key 'Nn' is {}x{}, expected {}x{}", o.file, noise.Nn.rows(), noise.Nn.cols(),
                                   noise.G.cols(), p));
    *description = "from " + o.file;
    return noise;
  }
  if (!(o.qn > 0.0) || !(o.rn > 0.0)) throw InputError(fmt::format("--qn {} and --rn {} must be > 0", o.qn, o.rn));
  *description = fmt::format("G = I, Qn = {} I, Rn = {} I", o.qn, o.rn);
  return {MatrixXd::Identity(n, n), o.qn * MatrixXd::Identity(n, n), o.rn * MatrixXd::Identity(p, p), {}};
}

void add_noise_options(CLI::App* sub, NoiseOptions& o) {
  auto* file = sub->add_option("--noise", o.file, "YAML/JSON file with Qn, Rn and optional G (default I), Nn");
  auto* q = sub->add_option("--qn", o.qn, "Qn = qn I with G = I (default 1)")->check(positive_number());
  auto* r = sub->add_option("--rn", o.rn, "Rn = rn I (default 1)")->check(positive_number());
  file->excludes(q)->excludes(r);
}

// ---- care / dare ---------------------------------------------------------------------------

struct RiccatiOptionsCli {
  std::string problem, model;
  double ts = kDefaultTs;
  bool json = false;
};

void run_riccati(const RiccatiOptionsCli& o, bool discrete) {
  const char* name = discrete ? "dare" : "care";
  RiccatiProblem p;
  std::string what = o.problem;
  if (!o.problem.empty()) {
    p = load_riccati_problem(o.problem);
  } else {
    const StateSpace x = qball::x_position(model_or_default(o.model));
    p.A = x.A;
    p.B = x.B;
    if (discrete) {
      const ZohMatrices zoh = zoh_matrices(x.A, x.B, o.ts);
      p.A = zoh.Ad;
      p.B = zoh.Bd;
    }
    p.Q = MatrixXd::Identity(5, 5);
    p.R = MatrixXd::Identity(1, 1);
    p.S = MatrixXd::Zero(5, 1);
    p.E = MatrixXd::Identity(5, 5);
    what = discrete ? fmt::format("built-in QBall-X4 X subsystem, ZOH at Ts = {} s, Q = I5, R = 1", o.ts)
                    : "built-in QBall-X4 X subsystem (3.32), Q = I5, R = 1";
  }
  const RiccatiSolution s = discrete ? dare(p.A, p.B, p.Q, p.R, p.S, p.E) : care(p.A, p.B, p.Q, p.R, p.S, p.E);
  if (o.json) {
    json j = riccati_json(s);
    j["command"] = name;
    j["problem"] = what;
    print_json(j);
    return;
  }
  fmt::print("{} ({}): n = {}, m = {}\n", discrete ? "DARE" : "CARE", what, p.A.rows(), p.B.cols());
  print_block("X (stabilizing solution) =", s.X);
  print_block("K (u = -K x) =", s.K);
  fmt::print("closed-loop eigenvalues of (A - B K, E):\n{}", eigenvalue_text(s.closed_loop_eigenvalues));
  fmt::print("relative residual {:.3g}, rcond {:.3g}\n", s.relative_residual, s.rcond);
}

// ---- lqr / dlqr ----------------------------------------------------------------------------

struct LqrCli {
  std::string plant, model, out;
  double ts = 0.0;
  WeightOptions weights;
  bool json = false;
};

void run_lqr(const CLI::App& sub, const LqrCli& o, bool discrete) {
  const std::string name = discrete ? "dlqr" : "lqr";
  NamedSystem p = plant_or_default(o.plant, o.model);
  if (discrete) p = discrete_plant(p, o.plant.empty() && o.ts == 0.0 ? kDefaultTs : o.ts, name);
  else p = continuous_plant(p, name, "dlqr");
  std::string weights_text;
  const LqrWeights w = weights_for(o.weights, p.sys, &weights_text);
  const RiccatiSolution s = discrete ? dlqr(p.sys.A, p.sys.B, w) : lqr(p.sys.A, p.sys.B, w);
  // A state feedback as a static controller of the plant state: u = Dk x with Dk = -K.
  StateSpace k{MatrixXd(0, 0), MatrixXd(0, p.sys.states()), MatrixXd(p.sys.inputs(), 0), -s.K, p.sys.Ts};
  if (!o.out.empty())
    write_controller(o.out, k,
                     {{"command", command_line(sub)},
                      {"design", name},
                      {"method", "riccati"},
                      {"plant", p.name},
                      {"weights", weights_text},
                      {"input", "plant state x (u = -K x)"}});
  if (o.json) {
    json j = riccati_json(s);
    j["command"] = name;
    j["plant"] = p.name;
    j["weights"] = weights_text;
    j["Q"] = matrix_to_json(w.Q);
    j["R"] = matrix_to_json(w.R);
    j["Ts"] = p.sys.Ts;
    print_json(j);
    return;
  }
  fmt::print("{} for {}\nweights: {}\n", discrete ? "Discrete LQR" : "LQR", p.name, weights_text);
  print_block("K (u = -K x) =", s.K);
  print_block("X (Riccati solution) =", s.X);
  fmt::print("closed-loop eigenvalues of A - B K:\n{}", eigenvalue_text(s.closed_loop_eigenvalues));
  fmt::print("relative residual {:.3g}, rcond {:.3g}\n", s.relative_residual, s.rcond);
  if (!o.out.empty()) fmt::print("controller (Dk = -K) written to {}\n", o.out);
}

// ---- lqe / dlqe ----------------------------------------------------------------------------

struct LqeCli {
  std::string plant, model;
  double ts = 0.0;
  NoiseOptions noise;
  bool json = false;
};

void run_lqe(const LqeCli& o, bool discrete) {
  const std::string name = discrete ? "dlqe" : "lqe";
  NamedSystem p = plant_or_default(o.plant, o.model);
  if (discrete) p = discrete_plant(p, o.plant.empty() && o.ts == 0.0 ? kDefaultTs : o.ts, name);
  else p = continuous_plant(p, name, "dlqe");
  std::string noise_text;
  const NoiseModel noise = noise_for(o.noise, p.sys, &noise_text);
  json j{{"command", name}, {"plant", p.name}, {"noise", noise_text}, {"Ts", p.sys.Ts}};
  if (discrete) {
    const DiscreteKalmanGain k = dlqe(p.sys.A, p.sys.C, noise);
    j.update({{"L", matrix_to_json(k.L)},
              {"M", matrix_to_json(k.M)},
              {"P", matrix_to_json(k.P)},
              {"Z", matrix_to_json(k.Z)},
              {"eig", eigenvalues_to_json(k.estimator_eigenvalues)},
              {"residual", k.relative_residual},
              {"rcond", k.rcond}});
    if (o.json) return print_json(j);
    fmt::print("Discrete Kalman filter for {}\nnoise: {}\n", p.name, noise_text);
    print_block("L (predictor gain, x[k+1|k] = A x[k|k-1] + B u + L (y - C x[k|k-1] - D u)) =", k.L);
    print_block("M (innovation gain, x[k|k] = x[k|k-1] + M (y - C x[k|k-1] - D u)) =", k.M);
    print_block("P (a priori error covariance) =", k.P);
    print_block("Z (a posteriori error covariance) =", k.Z);
    fmt::print("estimator eigenvalues of A - L C:\n{}", eigenvalue_text(k.estimator_eigenvalues));
    fmt::print("relative residual {:.3g}, rcond {:.3g}\n", k.relative_residual, k.rcond);
    return;
  }
  const KalmanGain k = lqe(p.sys.A, p.sys.C, noise);
  j.update({{"L", matrix_to_json(k.L)},
            {"P", matrix_to_json(k.P)},
            {"eig", eigenvalues_to_json(k.estimator_eigenvalues)},
            {"residual", k.relative_residual},
            {"rcond", k.rcond}});
  if (o.json) return print_json(j);
  fmt::print("Kalman filter for {}\nnoise: {}\n", p.name, noise_text);
  print_block("L (x_hat' = A x_hat + B u + L (y - C x_hat - D u)) =", k.L);
  print_block("P (error covariance) =", k.P);
  fmt::print("estimator eigenvalues of A - L C:\n{}", eigenvalue_text(k.estimator_eigenvalues));
  fmt::print("relative residual {:.3g}, rcond {:.3g}\n", k.relative_residual, k.rcond);
}

// ---- h2 / h2norm ---------------------------------------------------------------------------

struct H2Cli {
  std::string plant, model, out, method = "riccati", form = "predictor";
  double ts = 0.0;
  bool json = false;
};

struct NamedPlant {
  GeneralizedPlant plant;
  std::string name;
};

NamedPlant generalized_plant_or_default(const std::string& path, const std::string& model, double ts) {
  NamedPlant p;
  if (path.empty()) {
    p = {qball::h2_seed_plant(model_or_default(model)), "built-in QBall-X4 H2 plant (5.81)-(5.83)"};
  } else {
    p = {load_generalized_plant(path), path};
  }
  if (ts > 0.0) {
    if (p.plant.is_discrete()) {
      if (ts != p.plant.Ts)
        throw InputError(
            fmt::format("h2: {} is discrete with Ts = {} s, but --Ts {} was given", p.name, p.plant.Ts, ts));
    } else {
      p.plant = GeneralizedPlant::from_state_space(c2d(p.plant.as_state_space(), ts, C2dMethod::kZoh),
                                                   p.plant.disturbances(), p.plant.performance_outputs());
      p.name += fmt::format(", ZOH at Ts = {} s", ts);
    }
  }
  return p;
}

json controller_json(const StateSpace& k) {
  return {{"Ak", matrix_to_json(k.A)},
          {"Bk", matrix_to_json(k.B)},
          {"Ck", matrix_to_json(k.C)},
          {"Dk", matrix_to_json(k.D)},
          {"Ts", k.Ts}};
}

void run_h2(const CLI::App& sub, const H2Cli& o) {
  const NamedPlant np = generalized_plant_or_default(o.plant, o.model, o.ts);
  const GeneralizedPlant& p = np.plant;
  const DiscreteH2Form discrete_form = parse_enum(kDiscreteH2FormNames, o.form, "--form");
  if (discrete_form == DiscreteH2Form::kCurrent && !p.is_discrete())
    throw InputError("h2: --form current is for discrete plants (give --Ts or a plant file with Ts > 0)");
  const std::string form = !p.is_discrete()                            ? "continuous"
                           : discrete_form == DiscreteH2Form::kCurrent ? "discrete, current-estimator form"
                                                                       : "discrete, predictor form";
  json j{{"command", "h2"}, {"method", o.method}, {"plant", np.name}, {"form", form}};
  StateSpace controller;
  std::map<std::string, std::string> provenance{
      {"command", command_line(sub)}, {"design", "h2"}, {"method", o.method}, {"plant", np.name}, {"form", form}};
  std::string summary;

  if (o.method == "lmi") {
    if (o.form == "current") throw InputError("h2: --form current is a Riccati design (--method riccati)");
    const H2LmiDesign d = h2_lmi(p);
    controller = d.controller;
    j.update(controller_json(d.controller));
    j.update({{"gamma", d.gamma},
              {"gamma_bound", d.bound},
              {"csdp_status", d.csdp_status},
              {"csdp_status_text", csdp_status_text(d.csdp_status)},
              {"eig", eigenvalues_to_json(d.closed_loop_eigenvalues)}});
    summary += fmt::format("H2-optimal controller by the LMIs (5.77) (CSDP: {})\nplant: {}\n",
                           csdp_status_text(d.csdp_status), np.name);
    summary += fmt::format("gamma = ||T_zw||_2 = {:.12g} (closed-loop Gramian of the recovered controller)\n", d.gamma);
    summary += fmt::format("        sqrt(trace W_L) = {:.12g} (LMI upper bound)\n", d.bound);
    // The Riccati route, when its assumptions hold, is the cross-check of the LMI's gamma.
    try {
      const H2Design r = h2_synthesis(p);
      const double rel = std::abs(d.gamma - r.gamma) / r.gamma;
      j["gamma_riccati"] = r.gamma;
      j["relative_difference"] = rel;
      summary += fmt::format("        {:.12g} by the Riccati route, relative difference {:.2g}\n", r.gamma, rel);
    } catch (const NumericalError& e) {
      j["gamma_riccati"] = nullptr;
      j["riccati_error"] = e.what();
      summary += fmt::format("        (Riccati route not available: {})\n", e.what());
    }
    summary += "closed-loop eigenvalues (5.62):\n" + eigenvalue_text(d.closed_loop_eigenvalues);
    provenance["gamma"] = fmt::format("{:.12g}", d.gamma);
  } else if (o.method == "riccati") {
    const H2Design d = h2_synthesis(p, discrete_form);
    controller = d.controller;
    const double rel = std::abs(d.gamma - d.gamma_riccati) / d.gamma;
    j.update(controller_json(d.controller));
    j.update({{"gamma", d.gamma},
              {"gamma_riccati", d.gamma_riccati},
              {"relative_difference", rel},
              {"F", matrix_to_json(d.F)},
              {"L", matrix_to_json(d.L)},
              {"X", matrix_to_json(d.x.X)},
              {"Y", matrix_to_json(d.y.X)},
              {"eig", eigenvalues_to_json(d.closed_loop_eigenvalues)},
              {"residual_X", d.x.relative_residual},
              {"residual_Y", d.y.relative_residual},
              {"rcond_X", d.x.rcond},
              {"rcond_Y", d.y.rcond},
              {"loop_shifted", d.loop_shifted}});
    if (d.L0.size() > 0) j["L0"] = matrix_to_json(d.L0);
    summary += fmt::format("H2-optimal controller by the Riccati equations (5.59)-(5.60), DGKF (5.58), {}\n", form);
    summary += fmt::format(
        "plant: {}: {} states, {} disturbances, {} controls, {} performance outputs, {} "
        "measurements{}\n",
        np.name, p.states(), p.disturbances(), p.controls(), p.performance_outputs(), p.measurements(),
        d.loop_shifted ? " (D22 != 0: loop shifted)" : "");
    summary += fmt::format("gamma = ||T_zw||_2 = {:.12g} (closed-loop Gramian)\n", d.gamma);
    summary += fmt::format("        {:.12g} (Riccati formula), relative difference {:.2g}\n", d.gamma_riccati, rel);
    summary += fmt::format("X equation: relative residual {:.3g}, rcond {:.3g}\n", d.x.relative_residual, d.x.rcond);
    summary += fmt::format("Y equation: relative residual {:.3g}, rcond {:.3g}\n", d.y.relative_residual, d.y.rcond);
    summary += "F (u = F x_hat) =\n" + matrix_text(d.F);
    summary += "L (estimator gain, x_hat' = A x_hat + B2 u + L (C2 x_hat - y)) =\n" + matrix_text(d.L);
    if (d.L0.size() > 0) summary += "L0 (feedthrough of the current estimate, Dk) =\n" + matrix_text(d.L0);
    summary += "closed-loop eigenvalues (5.62):\n" + eigenvalue_text(d.closed_loop_eigenvalues);
    provenance["gamma"] = fmt::format("{:.12g}", d.gamma);
  } else {
    throw InputError(fmt::format("h2: --method {} is not one of riccati, lmi", o.method));
  }
  if (!o.out.empty()) write_controller(o.out, controller, provenance);
  if (o.json) return print_json(j);
  fmt::print("{}controller: {} states (Ak, Bk, Ck, Dk{})\n", summary, controller.states(),
             controller.is_discrete() ? fmt::format(", Ts = {} s", controller.Ts) : "");
  if (!o.out.empty()) fmt::print("written to {}\n", o.out);
}

struct NormCli {
  std::string plant, controller, model;
  bool json = false;
};

/// The system whose norm `command` takes: a state-space file, or the closed loop (5.61) of a
/// generalized plant file with --controller (any D22, by the loop shift), or by default the
/// QBall-X4 H2 plant with its H2 controller. `what` describes it.
StateSpace system_for_norm(const NormCli& o, const std::string& command, std::string* what) {
  const bool generalized = o.plant.empty() || is_generalized_plant_file(o.plant);
  if (!generalized) {
    if (!o.controller.empty())
      throw InputError(
          fmt::format("{}: --controller needs a generalized plant file, {} has no B1/B2", command, o.plant));
    *what = o.plant;
    return load_state_space(o.plant);
  }
  const NamedPlant np = generalized_plant_or_default(o.plant, o.model, 0.0);
  StateSpace k;
  if (!o.controller.empty()) {
    k = load_controller(o.controller).controller;
    *what = fmt::format("closed loop (5.61) of {} with {}", np.name, o.controller);
  } else if (o.plant.empty()) {
    k = h2_synthesis(np.plant).controller;
    *what = fmt::format("closed loop (5.61) of the {} with its H2 controller", np.name);
  } else {
    throw InputError(
        fmt::format("{}: {} is a generalized plant; give --controller FILE to close the loop", command, o.plant));
  }
  if (np.plant.D22.size() > 0 && np.plant.D22.cwiseAbs().maxCoeff() != 0.0) *what += " (D22 != 0: loop shifted)";
  return closed_loop_with_d22(np.plant, k);
}

std::string time_domain(const StateSpace& sys) {
  return sys.is_discrete() ? fmt::format("discrete, Ts = {} s", sys.Ts) : "continuous";
}

void run_h2norm(const NormCli& o) {
  std::string what;
  const StateSpace sys = system_for_norm(o, "h2norm", &what);
  std::string reason;
  const double gamma = h2_norm(sys, &reason);
  const bool finite = std::isfinite(gamma);
  if (o.json) {
    print_json({{"command", "h2norm"},
                {"system", what},
                {"gamma", finite ? json(gamma) : json(nullptr)},
                {"finite", finite},
                {"reason", reason},
                {"Ts", sys.Ts},
                {"states", sys.states()}});
    return;
  }
  fmt::print("H2 norm of {} ({} states, {}):\n", what, sys.states(), time_domain(sys));
  if (finite) fmt::print("  ||G||_2 = {:.12g}\n", gamma);
  else fmt::print("  infinite: {}\n", reason);
}

void run_hinfnorm(const NormCli& o) {
  std::string what;
  const StateSpace sys = system_for_norm(o, "hinfnorm", &what);
  const HinfNorm h = hinf_norm(sys);
  const bool finite = h.outcome == HinfOutcome::kFinite;
  const bool peak_finite = finite && std::isfinite(h.peak_frequency_rad_s);
  if (o.json) {
    print_json({{"command", "hinfnorm"},
                {"system", what},
                {"hinf_norm", finite ? json(h.norm) : json(nullptr)},
                {"peak_frequency_rad_s", peak_finite ? json(h.peak_frequency_rad_s) : json(nullptr)},
                {"peak_at_infinity", finite && !peak_finite},
                {"finite", finite},
                {"reason", h.reason},
                {"iterations", h.iterations},
                {"Ts", sys.Ts},
                {"states", sys.states()}});
    return;
  }
  fmt::print("H-infinity norm of {} ({} states, {}):\n", what, sys.states(), time_domain(sys));
  if (!finite) return fmt::print("  infinite: {}\n", h.reason);
  fmt::print("  ||G||_inf = {:.12g} (to 1e-10 relative, {} Hamiltonian iterations)\n", h.norm, h.iterations);
  if (peak_finite) fmt::print("  peak at {:.12g} rad/s\n", h.peak_frequency_rad_s);
  else fmt::print("  peak as the frequency goes to infinity (sigma_max(D))\n");
}

// ---- lyap / dlyap ----------------------------------------------------------------------------

struct LyapCli {
  std::string problem;
  bool json = false;
};

void run_lyap(const LyapCli& o, bool discrete) {
  const char* name = discrete ? "dlyap" : "lyap";
  const YAML::Node root = load_yaml_file(o.problem);
  if (!root.IsMap()) throw InputError(fmt::format("{}: expected a map with keys A, Q and optional B or E", o.problem));
  check_keys(root, {"A", "Q", "B", "E"}, o.problem);
  const MatrixXd A = matrix_from_yaml(root, "A", o.problem), Q = matrix_from_yaml(root, "Q", o.problem);
  const MatrixXd B = optional_matrix_from_yaml(root, "B", o.problem).value_or(MatrixXd());
  const MatrixXd E = optional_matrix_from_yaml(root, "E", o.problem).value_or(MatrixXd());
  if (B.size() > 0 && E.size() > 0)
    throw InputError(fmt::format("{}: keys 'B' (Sylvester) and 'E' (descriptor) exclude each other", o.problem));
  const std::string equation = discrete ? (B.size() > 0   ? "A X B - X + Q = 0"
                                           : E.size() > 0 ? "A X A' - E X E' + Q = 0"
                                                          : "A X A' - X + Q = 0")
                                        : (B.size() > 0   ? "A X + X B + Q = 0"
                                           : E.size() > 0 ? "A X E' + E X A' + Q = 0"
                                                          : "A X + X A' + Q = 0");
  MatrixEquationSolution s;
  try {
    s = discrete ? dlyap(A, Q, B, E) : lyap(A, Q, B, E);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", o.problem, e.what()));
  }
  if (o.json) {
    print_json({{"command", name},
                {"problem", o.problem},
                {"equation", equation},
                {"X", matrix_to_json(s.X)},
                {"residual", s.relative_residual},
                {"rcond", s.rcond}});
    return;
  }
  fmt::print("{} ({}): {}\n", name, o.problem, equation);
  print_block("X =", s.X);
  fmt::print("relative residual {:.3g}, rcond {:.3g}\n", s.relative_residual, s.rcond);
}

// ---- kalmd -------------------------------------------------------------------------------------

struct KalmdCli {
  std::string plant, model;
  double ts = 0.0;
  NoiseOptions noise;
  bool json = false;
};

void run_kalmd(const KalmdCli& o) {
  NamedSystem p = continuous_plant(plant_or_default(o.plant, o.model), "kalmd", "dlqe");
  std::string noise_text;
  const NoiseModel noise = noise_for(o.noise, p.sys, &noise_text);
  const KalmdDesign d = kalmd(p.sys.A, p.sys.C, noise, o.ts);
  const DiscreteKalmanGain& k = d.gain;
  json j{{"command", "kalmd"},
         {"plant", p.name},
         {"noise", noise_text},
         {"Ts", o.ts},
         {"Ad", matrix_to_json(d.Ad)},
         {"Qd", matrix_to_json(d.Qd)},
         {"Rd", matrix_to_json(d.Rd)},
         {"L", matrix_to_json(k.L)},
         {"M", matrix_to_json(k.M)},
         {"P", matrix_to_json(k.P)},
         {"Z", matrix_to_json(k.Z)},
         {"eig", eigenvalues_to_json(k.estimator_eigenvalues)},
         {"residual", k.relative_residual},
         {"rcond", k.rcond}};
  if (o.json) return print_json(j);
  fmt::print("Discrete Kalman filter of the sampled continuous plant {} (kalmd), Ts = {} s\nnoise: {}\n", p.name, o.ts,
             noise_text);
  print_block("Qd (process noise covariance, Van Loan) =", d.Qd);
  print_block("Rd = Rn / Ts =", d.Rd);
  print_block("L (predictor gain) =", k.L);
  print_block("M (innovation gain of the current estimator) =", k.M);
  print_block("P (a priori error covariance) =", k.P);
  fmt::print("estimator eigenvalues of Ad - L C:\n{}", eigenvalue_text(k.estimator_eigenvalues));
  fmt::print("relative residual {:.3g}, rcond {:.3g}\n", k.relative_residual, k.rcond);
}

void add_synthesis_commands(CLI::App& app) {
  for (bool discrete : {false, true}) {
    auto o = std::make_shared<RiccatiOptionsCli>();
    auto* sub = app.add_subcommand(discrete ? "dare" : "care",
                                   discrete ? "Discrete algebraic Riccati equation (stabilizing solution)"
                                            : "Continuous algebraic Riccati equation (stabilizing solution)");
    sub->add_option("--problem", o->problem, "Riccati problem file (A, B, Q, R, optional S, E)");
    sub->add_option("--model", o->model, "QBall-X4 parameter file for the built-in default");
    if (discrete)
      sub->add_option("--Ts", o->ts, "sample period of the built-in default, s (default 0.005)")
          ->check(positive_number());
    sub->add_flag("--json", o->json, "print one JSON object");
    auto rules = std::make_shared<OptionRules>(sub);
    rules->excludes("--model", "--problem", "--model sets the built-in default, which --problem replaces");
    if (discrete)
      rules->excludes("--Ts", "--problem", "--Ts discretizes the built-in default; a problem file is already discrete");
    sub->callback(checked(rules, [o, discrete] { run_riccati(*o, discrete); }));
  }
  for (bool discrete : {false, true}) {
    auto o = std::make_shared<LqrCli>();
    auto* sub = app.add_subcommand(discrete ? "dlqr" : "lqr",
                                   discrete ? "Discrete LQR state feedback u = -K x" : "LQR state feedback u = -K x");
    sub->add_option("--plant", o->plant, "state-space file (A, B, C, D, Ts)");
    sub->add_option("--model", o->model, "QBall-X4 parameter file for the built-in default");
    if (discrete)
      sub->add_option("--Ts", o->ts,
                      "discretize a continuous plant by ZOH with this period, s (default 0.005 "
                      "for the built-in plant)")
          ->check(positive_number());
    add_weight_options(sub, o->weights);
    sub->add_option("--out", o->out, "write the gain as a controller file (Dk = -K)");
    sub->add_flag("--json", o->json, "print one JSON object");
    auto rules = std::make_shared<OptionRules>(sub);
    rules->excludes("--model", "--plant", "--model sets the built-in default plant, which --plant replaces");
    sub->callback(checked(rules, [sub, o, discrete] { run_lqr(*sub, *o, discrete); }));
  }
  for (bool discrete : {false, true}) {
    auto o = std::make_shared<LqeCli>();
    auto* sub = app.add_subcommand(
        discrete ? "dlqe" : "lqe",
        discrete ? "Discrete Kalman filter (predictor L and current-estimator M)" : "Continuous Kalman filter gain");
    sub->add_option("--plant", o->plant, "state-space file (A, B, C, D, Ts)");
    sub->add_option("--model", o->model, "QBall-X4 parameter file for the built-in default");
    if (discrete)
      sub->add_option("--Ts", o->ts,
                      "discretize a continuous plant by ZOH with this period, s (default 0.005 "
                      "for the built-in plant)")
          ->check(positive_number());
    add_noise_options(sub, o->noise);
    sub->add_flag("--json", o->json, "print one JSON object");
    auto rules = std::make_shared<OptionRules>(sub);
    rules->excludes("--model", "--plant", "--model sets the built-in default plant, which --plant replaces");
    sub->callback(checked(rules, [o, discrete] { run_lqe(*o, discrete); }));
  }
  {
    auto o = std::make_shared<H2Cli>();
    auto* sub = app.add_subcommand("h2", "H2-optimal output feedback (DGKF controller or LMIs)");
    sub->add_option("--plant", o->plant, "generalized plant file (A, B1, B2, C1, C2, D11, D12, D21, D22, Ts)");
    sub->add_option("--model", o->model, "QBall-X4 parameter file for the built-in seed plant");
    sub->add_option("--Ts", o->ts,
                    "discretize a continuous plant by ZOH with this period, s (default: none, "
                    "the plant as given)")
        ->check(positive_number());
    sub->add_option("--method", o->method, "riccati (default) or lmi")->check(CLI::IsMember({"riccati", "lmi"}));
    sub->add_option("--form", o->form,
                    "discrete: predictor (strictly proper, default) or current (u[k] uses y[k]: smaller gamma)")
        ->check(CLI::IsMember(enum_name_strings(kDiscreteH2FormNames)));
    sub->add_option("--out", o->out, "write the controller file (Ak, Bk, Ck, Dk, Ts, provenance)");
    sub->add_flag("--json", o->json, "print one JSON object");
    auto rules = std::make_shared<OptionRules>(sub);
    rules->excludes("--model", "--plant", "--model sets the built-in seed plant, which --plant replaces")
        .only_if(
            "--form",
            [o, sub] {
              return sub->get_option("--Ts")->count() > 0 ||
                     (!o->plant.empty() && load_generalized_plant(o->plant).is_discrete());
            },
            "the plant is continuous; --form chooses between discrete designs (give --Ts or a discrete plant)");
    sub->callback(checked(rules, [sub, o] { run_h2(*sub, *o); }));
  }
  for (bool hinf : {false, true}) {
    auto o = std::make_shared<NormCli>();
    auto* sub =
        app.add_subcommand(hinf ? "hinfnorm" : "h2norm", hinf ? "H-infinity norm of a system, or of a closed loop"
                                                              : "H2 norm of a system, or of a closed loop");
    sub->add_option("--plant", o->plant, "state-space file, or generalized plant file with --controller");
    sub->add_option("--controller", o->controller, "controller file to close the loop with a generalized plant");
    sub->add_option("--model", o->model, "QBall-X4 parameter file for the built-in seed plant");
    sub->add_flag("--json", o->json, "print one JSON object");
    auto rules = std::make_shared<OptionRules>(sub);
    rules->excludes("--model", "--plant", "--model sets the built-in seed plant, which --plant replaces");
    sub->callback(checked(rules, [o, hinf] { hinf ? run_hinfnorm(*o) : run_h2norm(*o); }));
  }
  for (bool discrete : {false, true}) {
    auto o = std::make_shared<LyapCli>();
    auto* sub = app.add_subcommand(
        discrete ? "dlyap" : "lyap",
        discrete ? "Discrete Lyapunov A X A' - X + Q = 0 (B: A X B - X + Q = 0, E: A X A' - E X E' + Q = 0)"
                 : "Lyapunov A X + X A' + Q = 0 (B: Sylvester A X + X B + Q = 0, E: A X E' + E X A' + Q = 0)");
    sub->add_option("--problem", o->problem, "YAML/JSON file with A, Q and optional B or E")->required();
    sub->add_flag("--json", o->json, "print one JSON object");
    sub->callback([o, discrete] { run_lyap(*o, discrete); });
  }
  {
    auto o = std::make_shared<KalmdCli>();
    auto* sub =
        app.add_subcommand("kalmd", "Discrete Kalman filter of a continuous plant sampled at Ts (MATLAB kalmd)");
    sub->add_option("--plant", o->plant, "continuous state-space file (A, B, C, D)");
    sub->add_option("--model", o->model, "QBall-X4 parameter file for the built-in default");
    sub->add_option("--Ts", o->ts, "sample period, s")->required()->check(positive_number());
    add_noise_options(sub, o->noise);
    sub->add_flag("--json", o->json, "print one JSON object");
    auto rules = std::make_shared<OptionRules>(sub);
    rules->excludes("--model", "--plant", "--model sets the built-in default plant, which --plant replaces");
    sub->callback(checked(rules, [o] { run_kalmd(*o); }));
  }
}

}  // namespace

SDTK_REGISTER_COMMANDS(add_synthesis_commands);

}  // namespace sdtk::cli
