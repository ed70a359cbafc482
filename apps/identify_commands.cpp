// sdtk identify: fit the rotor model (3.18) to logs; sdtk simulate-log: make such logs.
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <map>

#include "cli_checks.h"
#include "command_registry.h"
#include "sdtk/identify/figures.h"
#include "sdtk/identify/fit.h"
#include "sdtk/identify/log.h"
#include "sdtk/identify/simulate.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_model.h"

namespace sdtk::cli {
namespace {

namespace fs = std::filesystem;
using namespace sdtk::identify;

struct IdentifyArgs {
  std::vector<std::string> logs;
  std::string config, kind = "stand", time, input, output, input_unit, output_unit;
  double time_scale = 1, input_scale = 1, input_offset = 0, output_scale = 1, output_offset = 0;
  double from = 0, to = 0;
  std::vector<double> step_command;
  std::string delay = "auto", loss = "squared", model, out;
  double max_delay = 0.1, max_relative_std = FitOptions{}.max_relative_std;
  bool json = false, verbose = false;
};

/// File stems for the figures, unique among the logs.
std::vector<std::string> unique_stems(const std::vector<std::string>& paths) {
  std::vector<std::string> stems;
  std::map<std::string, int> seen;
  for (const auto& p : paths) {
    std::string stem = fs::path(p).stem().string();
    if (seen[stem]++ > 0) stem += fmt::format("_{}", seen[stem]);
    stems.push_back(stem);
  }
  return stems;
}

void write_model(const std::string& path, const IdentifyArgs& a, const std::vector<MotorLog>& logs,
                 const FitResult& r) {
  qball::Parameters p = model_or_default(a.model);
  std::map<std::string, std::string> prov;
  prov["source"] = "sdtk identify";
  std::string files;
  for (const auto& log : logs) files += (files.empty() ? "" : ", ") + log.name + " (" + to_string(log.spec.kind) + ")";
  prov["logs"] = files;
  prov["base_model"] = a.model.empty() ? "Table 3.1" : a.model;
  p.delta = r.delta.value;
  prov["delta"] = fmt::format("fitted: {:.6g} rad/s, std {:.3g}, 95% [{:.6g}, {:.6g}]{}", r.delta.value, r.delta.std,
                              r.delta.ci95_low, r.delta.ci95_high,
                              r.delta.identifiable ? "" : "; NOT IDENTIFIABLE: " + r.delta.reason);
  // Kf enters the model only in the model's unit (N per PWM unit per rotor); another unit (a
  // flight log's specific force per command unit) is recorded, not used.
  const bool kf_fitted = r.Kf.estimated && std::isfinite(r.Kf.value);
  const bool kf_applies = kf_fitted && r.Kf.unit == kKfUnit;
  if (kf_applies) {
    p.Kf = r.Kf.value;
    prov["Kf"] = fmt::format("fitted: {:.6g} {} (std {:.3g}{})", r.Kf.value, r.Kf.unit, r.Kf.std,
                             r.Kf.identifiable ? "" : "; NOT IDENTIFIABLE: " + r.Kf.reason);
  } else if (kf_fitted) {
    prov["Kf"] = fmt::format(
        "kept from the base model ({} N per PWM unit): the fit, {:.6g} {} (std {:.3g}{}), is not in the model's {} "
        "(identify a QBall rotor logged in N against PWM: --output-unit N --input-unit 'PWM unit')",
        p.Kf, r.Kf.value, r.Kf.unit, r.Kf.std, r.Kf.identifiable ? "" : "; NOT IDENTIFIABLE: " + r.Kf.reason, kKfUnit);
  } else {
    prov["Kf"] = fmt::format("not identified ({}); kept from the base model: {} N per PWM unit", r.Kf.reason, p.Kf);
  }
  prov["fit"] = fmt::format("{} samples, fit {:.2f} %, RMS {:.4g}", r.samples, r.fit_percent, r.rms);
  // The machine-readable record: `compare --model` refuses a parameter marked not identifiable
  // (naming these logs) and a Kf in other units than the model's.
  std::vector<IdentifiedParameter> identified{
      {"delta", r.delta.value, r.delta.std, "rad/s", r.delta.identifiable, r.delta.reason, files}};
  if (kf_fitted) identified.push_back({"Kf", r.Kf.value, r.Kf.std, r.Kf.unit, r.Kf.identifiable, r.Kf.reason, files});
  save_qball_parameters(path, p, prov, identified);
}

void run_identify(const IdentifyArgs& a, CLI::App& cmd) {
  LogSpec base;
  base.kind = log_kind_from_string(a.kind, "--kind");
  if (base.kind == LogKind::kStep) {
    base.time = "1";
    base.output = "2";
  } else {
    base.time = "1";
    base.input = "2";
    base.output = "3";
  }
  if (!a.config.empty()) base = load_log_spec(a.config, base);
  auto given = [&](const char* name) { return cmd.get_option(name)->count() > 0; };
  if (given("--kind")) base.kind = log_kind_from_string(a.kind, "--kind");  // the command line wins over --config
  if (given("--time")) base.time = a.time;
  if (given("--input")) base.input = a.input;
  if (given("--output")) base.output = a.output;
  if (given("--time-scale")) base.time_scale = a.time_scale;
  if (given("--input-scale")) base.input_scale = a.input_scale;
  if (given("--input-offset")) base.input_offset = a.input_offset;
  if (given("--output-scale")) base.output_scale = a.output_scale;
  if (given("--output-offset")) base.output_offset = a.output_offset;
  if (given("--from")) base.from_s = a.from;
  if (given("--to")) base.to_s = a.to;
  if (given("--input-unit")) base.input_unit = a.input_unit;
  if (given("--output-unit")) base.output_unit = a.output_unit;
  if (!a.step_command.empty() && a.step_command.size() != 1 && a.step_command.size() != a.logs.size())
    throw InputError(fmt::format("--step-command: {} values for {} logs (give one, or one per log)",
                                 a.step_command.size(), a.logs.size()));

  std::vector<MotorLog> logs;
  for (std::size_t i = 0; i < a.logs.size(); ++i) {
    LogSpec spec = base;
    if (!a.step_command.empty()) spec.step_command = a.step_command[a.step_command.size() == 1 ? 0 : i];
    logs.push_back(read_log(a.logs[i], spec));
  }
  FitOptions options;
  options.loss = loss_from_string(a.loss);
  options.max_delay_s = a.max_delay;
  options.max_relative_std = a.max_relative_std;
  options.verbose = a.verbose;
  if (a.delay != "auto") {
    try {
      std::size_t used = 0;
      options.delay_s = std::stod(a.delay, &used);
      if (used != a.delay.size()) throw std::invalid_argument(a.delay);
    } catch (const std::logic_error&) {
      throw InputError(fmt::format("--delay '{}' is neither 'auto' nor a number of seconds", a.delay));
    }
  }
  if (!a.model.empty()) model_or_default(a.model);  // a bad --model fails before anything is written
  const FitResult r = fit_motor(logs, options);
  nlohmann::json j = to_json(r);

  if (!a.out.empty()) {
    OutputFolder folder(a.out, "");
    const std::vector<std::string> pngs = write_fit_figures(a.out, unique_stems(a.logs), logs, r);
    const std::string model_path = a.out + "/identified_model.yaml";
    write_model(model_path, a, logs, r);
    j["outputs"] = {{"model", model_path}, {"figures", pngs}, {"json", a.out + "/fit.json"}};
    write_output_file(a.out + "/fit.json", j.dump(2) + "\n");
    folder.keep();
  }
  if (a.json) {
    print_json(j);
    return;
  }
  std::cout << summary(r);
  if (!a.out.empty()) {
    std::cout << fmt::format("Wrote {} (load it with --model), {}/fit.json and figures:\n",
                             j["outputs"]["model"].get<std::string>(), a.out);
    for (const auto& p : j["outputs"]["figures"]) std::cout << "  " << p.get<std::string>() << "\n";
  }
}

struct SimulateArgs {
  SimulationSpec spec;
  std::string excitation = "prbs", model, out;
  bool json = false;
};

void run_simulate(SimulateArgs a, CLI::App& cmd) {
  const qball::Parameters p = model_or_default(a.model);
  if (cmd.get_option("--delta")->count() == 0) a.spec.delta = p.delta;
  if (cmd.get_option("--kf")->count() == 0) a.spec.Kf = p.Kf;
  a.spec.excitation = excitation_from_string(a.excitation);
  const MotorLog log = simulate_log(a.spec);
  write_log_csv(a.out, log);
  const nlohmann::json j = {{"file", a.out},
                            {"samples", log.size()},
                            {"columns", {"t", "u", "y"}},
                            {"excitation", a.excitation},
                            {"truth",
                             {{"delta", a.spec.delta},
                              {"Kf", a.spec.Kf},
                              {"delay", a.spec.delay_s},
                              {"offset", a.spec.offset},
                              {"noise_std", a.spec.noise_std}}},
                            {"seed", a.spec.seed}};
  if (a.json) {
    print_json(j);
    return;
  }
  std::cout << fmt::format(
      "Wrote {} ({} samples at {} Hz, {} excitation): delta {} rad/s, Kf {}, delay {} s, offset {}, noise std {}, "
      "seed {}\nFit it with: sdtk identify {} --time t --input u --output y\n",
      a.out, log.size(), a.spec.rate_hz, a.excitation, a.spec.delta, a.spec.Kf, a.spec.delay_s, a.spec.offset,
      a.spec.noise_std, a.spec.seed, a.out);
}

void add_identify_commands(CLI::App& app) {
  auto ia = std::make_shared<IdentifyArgs>();
  CLI::App* id = app.add_subcommand("identify", "Fit the rotor model Kf delta/(s + delta) to logs (Ceres)");
  id->add_option("logs", ia->logs, "CSV logs (fitted together: delta and Kf shared)")->required();
  id->add_option("--config", ia->config, "YAML file with the column mapping (keys as the flags, with _)");
  id->add_option("--kind", ia->kind,
                 "stand (command, thrust), step (no command column), flight (command, specific force)")
      ->capture_default_str();
  id->add_option("--time", ia->time, "time column: header name or 1-based number (default 1)");
  id->add_option("--input", ia->input, "command column (default 2; not for --kind step)");
  id->add_option("--output", ia->output, "output column (default 3, or 2 for --kind step)");
  id->add_option("--time-scale", ia->time_scale, "s per time unit (0.001 for ms)")
      ->capture_default_str()
      ->check(positive_number());
  id->add_option("--input-scale", ia->input_scale, "command = input_scale * column + input_offset")
      ->capture_default_str()
      ->check(finite_number());
  id->add_option("--input-offset", ia->input_offset, "see --input-scale")
      ->capture_default_str()
      ->check(finite_number());
  id->add_option("--output-scale", ia->output_scale, "output = output_scale * column + output_offset")
      ->capture_default_str()
      ->check(finite_number());
  id->add_option("--output-offset", ia->output_offset, "see --output-scale (e.g. -9.81 for a scale in kg)")
      ->capture_default_str()
      ->check(finite_number());
  id->add_option("--from", ia->from, "fit samples from this time on (s, after scaling; default: the first)")
      ->check(finite_number());
  id->add_option("--to", ia->to, "fit samples up to this time (s; default: the last)")->check(finite_number());
  id->add_option("--input-unit", ia->input_unit, "name of the command unit (reports, model provenance)");
  id->add_option("--output-unit", ia->output_unit, "name of the output unit (default N)");
  id->add_option("--step-command", ia->step_command,
                 "step logs: the command change of the first step (one value, or one per log); then Kf is fitted")
      ->check(finite_number());
  id->add_option("--delay", ia->delay, "input delay in s, or auto (grid over samples, then continuous)")
      ->capture_default_str();
  id->add_option("--max-delay", ia->max_delay, "search range of the estimated delay, s")
      ->capture_default_str()
      ->check(positive_number());
  id->add_option("--loss", ia->loss, "squared, huber or cauchy (robust against spikes)")->capture_default_str();
  id->add_option("--max-relative-std", ia->max_relative_std,
                 "delta, Kf or a step amplitude with std/value above this is not identifiable (default: the "
                 "95 % interval's lower end at half the value)")
      ->capture_default_str()
      ->check(positive_number());
  id->add_option("--model", ia->model, "QBall-X4 parameter file the written model starts from (default Table 3.1)");
  id->add_option("--out", ia->out, "write figures, fit.json and identified_model.yaml into this folder");
  id->add_flag("--json", ia->json, "print one JSON object");
  id->add_flag("--verbose", ia->verbose, "show Ceres' own log (iterations, warnings) on stderr");
  auto id_rules = std::make_shared<OptionRules>(id);
  const auto kind = [ia, id] {
    if (id->get_option("--kind")->count() > 0 || ia->config.empty()) return log_kind_from_string(ia->kind, "--kind");
    return load_log_spec(ia->config).kind;
  };
  for (const char* input_option : {"--input", "--input-scale", "--input-offset"})
    id_rules->only_if(
        input_option, [kind] { return kind() != LogKind::kStep; }, "a step log has no command column");
  id_rules
      ->only_if(
          "--step-command", [kind] { return kind() == LogKind::kStep; },
          "it is the command change of a step log (--kind step)")
      .only_if(
          "--max-delay", [ia] { return ia->delay == "auto"; }, "it bounds the search of --delay auto")
      .only_if(
          "--to", [ia, id] { return id->get_option("--from")->count() == 0 || ia->to > ia->from; },
          "it must be after --from (the window would be empty)");
  id->callback(checked(id_rules, [ia, id]() { run_identify(*ia, *id); }));

  auto sa = std::make_shared<SimulateArgs>();
  CLI::App* sim = app.add_subcommand("simulate-log", "Make a motor log (t,u,y CSV) from the QBall-X4 rotor model");
  sim->add_option("--out,-o", sa->out, "CSV file to write")->required();
  sim->add_option("--excitation", sa->excitation, "steps, prbs or chirp")
      ->capture_default_str()
      ->check(CLI::IsMember(enum_name_strings(kExcitationNames)));
  sim->add_option("--delta", sa->spec.delta, "motor bandwidth, rad/s (default: the model's)")->check(positive_number());
  sim->add_option("--kf", sa->spec.Kf, "thrust gain, N per PWM unit (default: the model's)")->check(positive_number());
  sim->add_option("--delay", sa->spec.delay_s, "input delay, s")->capture_default_str()->check(non_negative_number());
  sim->add_option("--offset", sa->spec.offset, "output offset, N")->capture_default_str()->check(finite_number());
  sim->add_option("--noise", sa->spec.noise_std, "output noise standard deviation, N")
      ->capture_default_str()
      ->check(non_negative_number());
  sim->add_option("--rate", sa->spec.rate_hz, "sample rate, Hz")->capture_default_str()->check(positive_number());
  sim->add_option("--duration", sa->spec.duration_s, "length, s")->capture_default_str()->check(positive_number());
  sim->add_option("--jitter", sa->spec.jitter, "time stamp jitter, fraction of the period (below 0.5)")
      ->capture_default_str()
      ->check(number_between(0.0, 0.4999));
  sim->add_option("--level", sa->spec.level, "mean command, PWM")->capture_default_str()->check(finite_number());
  sim->add_option("--amplitude", sa->spec.amplitude, "command swing, PWM")
      ->capture_default_str()
      ->check(finite_number());
  sim->add_option("--period", sa->spec.period_s, "steps: dwell; prbs: clock period, s")
      ->capture_default_str()
      ->check(positive_number());
  sim->add_option("--f0", sa->spec.chirp_f0_hz, "chirp start frequency, Hz")
      ->capture_default_str()
      ->check(positive_number());
  sim->add_option("--f1", sa->spec.chirp_f1_hz, "chirp end frequency, Hz")
      ->capture_default_str()
      ->check(positive_number());
  sim->add_option("--seed", sa->spec.seed, "noise and PRBS seed")->capture_default_str();
  sim->add_option("--model", sa->model, "QBall-X4 parameter file (delta, Kf; default Table 3.1)");
  sim->add_flag("--json", sa->json, "print one JSON object");
  auto sim_rules = std::make_shared<OptionRules>(sim);
  for (const char* chirp_option : {"--f0", "--f1"})
    sim_rules->only_if(
        chirp_option, [sa] { return sa->excitation == "chirp"; }, "it is a frequency of --excitation chirp");
  sim_rules->only_if(
      "--period", [sa] { return sa->excitation != "chirp"; },
      "a chirp has no period (its frequencies are --f0 and --f1)");
  sim->callback(checked(sim_rules, [sa, sim]() { run_simulate(*sa, *sim); }));
}

}  // namespace

SDTK_REGISTER_COMMANDS(add_identify_commands);

}  // namespace sdtk::cli
