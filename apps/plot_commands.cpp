// sdtk plot-flight LOG... --out DIR: pictures of a flight from logs recorded earlier
// (runtime/flight_figures.h), e.g. on the vehicle, where only some logs may exist.
#include "plot_commands.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <memory>

#include "cli_checks.h"
#include "command_registry.h"
#include "sdtk/lab/demo.h"
#include "sdtk/model/error.h"
#include "sdtk/runtime/flight.h"

namespace sdtk::cli {

using namespace sdtk::runtime;

nlohmann::json write_flight_figures(const FlightLogs& logs, const FlightPictureOptions& options,
                                    const std::string& dir) {
  const FlightPictures p = write_flight_pictures(logs, options, dir);
  nlohmann::json waypoints = nlohmann::json::array();
  for (const auto& w : p.waypoints)
    waypoints.push_back({{"waypoint", {w.X_m, w.Y_m}}, {"t_s", w.t_s}, {"error_m", w.error_m}});
  return {{"dir", dir},
          {"files", p.files},
          {"missing", p.missing},
          {"waypoints", waypoints},
          {"max_tilt_rad", p.max_tilt_rad}};
}

void print_flight_figures(const nlohmann::json& f) {
  std::vector<std::string> pngs;
  for (const auto& name : f["files"])
    if (name.get<std::string>().ends_with(".png")) pngs.push_back(name);
  fmt::print("  figures: {} and report.md in {}\n", fmt::join(pngs, ", "), f["dir"].get<std::string>());
  for (const auto& m : f["missing"]) fmt::print("  not drawn: {}\n", m.get<std::string>());
}

namespace {

struct PlotArgs {
  std::vector<std::string> logs;
  std::string out_dir, waypoints = "square", flight, model, title;
  double hold_s = 0, ramp_s = 2, tilt_limit_rad = 0, max_age_s = 0;
  bool json = false;
};

FlightPictureOptions picture_options(const PlotArgs& a) {
  FlightPictureOptions o;
  o.waypoints = lab::parse_waypoints(a.waypoints);
  o.hold_s = a.hold_s;
  o.ramp_s = a.ramp_s;
  o.parameters = model_or_default(a.model);
  if (!a.flight.empty()) {
    const FlightFile f = load_flight(a.flight);
    o.tilt_limit_rad = f.tilt_limit_rad;
    o.max_age_s = f.fallback.max_age_s;
  }
  if (a.tilt_limit_rad > 0) o.tilt_limit_rad = a.tilt_limit_rad;
  if (a.max_age_s > 0) o.max_age_s = a.max_age_s;
  o.title = a.title.empty() ? "Flight from its logs" : a.title;
  o.validate();
  return o;
}

void run_plot_flight(const PlotArgs& a) {
  // Everything is read and checked before the folder exists: a bad log leaves nothing behind.
  const FlightLogs logs = read_flight_logs(a.logs);
  const FlightPictureOptions options = picture_options(a);
  OutputFolder folder(a.out_dir, "sdtk-plot-");
  const nlohmann::json f = write_flight_figures(logs, options, folder.path());
  folder.keep();
  if (a.json) {
    print_json(f);
    return;
  }
  std::vector<std::string> kinds;
  for (const auto& n : logs.nodes) kinds.push_back(fmt::format("{} ({} file(s))", to_string(n.kind), n.files.size()));
  fmt::print("plot-flight: {}\n", fmt::join(kinds, ", "));
  for (const auto& w : f["waypoints"])
    fmt::print("  waypoint ({:+.2f}, {:+.2f}) m at t = {:6.2f} s: error {:.4f} m\n", w["waypoint"][0].get<double>(),
               w["waypoint"][1].get<double>(), w["t_s"].get<double>(), w["error_m"].get<double>());
  fmt::print("  largest tilt {:.3f} rad\n", f["max_tilt_rad"].get<double>());
  print_flight_figures(f);
}

void register_plot(CLI::App& app) {
  auto a = std::make_shared<PlotArgs>();
  auto* p = app.add_subcommand(
      "plot-flight", "Pictures of a flight from its step logs (run plant|controller|attitude|position --log)");
  p->add_option("logs", a->logs,
                "the nodes' CSV step logs (any subset; a restarted node's logs are merged) and optionally the plant's "
                "summary (run plant --json > FILE.json)")
      ->required();
  p->add_option("--out", a->out_dir, "folder of the figures, their data and report.md")->required();
  p->add_option("--waypoints", a->waypoints, "the waypoints flown, 'x,y;x,y;...' in m, or 'square'")
      ->capture_default_str();
  p->add_option("--waypoint-hold", a->hold_s, "seconds per waypoint (default: the flight time over the waypoints)")
      ->check(positive_number());
  p->add_option("--waypoint-ramp", a->ramp_s, "set-point ramp between waypoints, s (set-points without a position log)")
      ->capture_default_str()
      ->check(non_negative_number());
  p->add_option("--flight", a->flight, "the cascade's flight file: its tilt limit and maximum measurement age");
  p->add_option("--tilt-limit", a->tilt_limit_rad, "tilt limit drawn on pitch and roll, rad (default 0.35)")
      ->check(number_between(1e-3, 1.5707963267948966));
  p->add_option("--max-age", a->max_age_s, "measurement age beyond which a sample is stale, s (default 0.15)")
      ->check(positive_number());
  p->add_option("--model", a->model, "QBall-X4 parameter YAML (its motor PWM limits; default Table 3.1)");
  p->add_option("--title", a->title, "first line of every figure's title");
  p->add_flag("--json", a->json, "print one JSON object");
  auto rules = std::make_shared<OptionRules>(p);
  rules->excludes("--tilt-limit", "--flight", "the flight file sets the tilt limit")
      .excludes("--max-age", "--flight", "the flight file sets the maximum age");
  p->callback(checked(rules, [a] { run_plot_flight(*a); }));
}

SDTK_REGISTER_COMMANDS(register_plot);

}  // namespace
}  // namespace sdtk::cli
