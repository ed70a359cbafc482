// sdtk compare --structure cascade: the JSON object, the terminal summary and --out DIR
// (report.md, CSV, the rate-pair sweep figure).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "cascade_report.h"
#include "sdtk/model/error.h"
#include "sdtk/model/gnuplot.h"
#include "sdtk/model/io.h"

namespace sdtk::cli {

using namespace sdtk::lab;  // the analysis and its types (lab/cascade_analysis.h)
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json number(const std::optional<double>& v) { return v && std::isfinite(*v) ? json(*v) : json(nullptr); }
json method(const std::optional<CompareMethod>& m) { return m ? json(to_string(*m)) : json(nullptr); }
std::string text(const std::optional<double>& v, const char* spec = "{:.6g}") {
  return v && std::isfinite(*v) ? fmt::format(fmt::runtime(spec), *v) : "-";
}
std::string csv(const std::optional<double>& v) { return v && std::isfinite(*v) ? fmt::format("{:.10g}", *v) : ""; }
std::string pair_text(const CascadePair& p) {
  return fmt::format("{}+{}", p.inner ? to_string(*p.inner) : "-", p.outer ? to_string(*p.outer) : "-");
}

json to_json(const CascadePair& p) {
  return {{"inner_method", method(p.inner)},
          {"outer_method", method(p.outer)},
          {"stable", p.stable},
          {"spectral_radius", p.spectral_radius},
          {"cost", number(p.cost)},
          {"cost_ratio", number(p.cost_ratio)},
          {"note", p.note}};
}

json to_json(const LoopDelayMargin& m) { return {{"delay_s", number(m.delay_s)}, {"unbounded", m.unbounded}}; }

json to_json(const QballCascadeResult& r) {
  return {{"diverged", r.diverged},
          {"settling_time_s", number(r.settling_time_s)},
          {"peak_u", r.peak_u},
          {"max_tilt_rad", r.max_tilt_rad},
          {"waypoint_error_m", r.waypoint_error_m}};
}

std::ofstream open(const fs::path& path) {
  std::ofstream f(path);
  if (!f) throw InputError(fmt::format("compare --out: cannot write {}", path.string()));
  return f;
}

const char* loop_name(const std::optional<lab::CascadeLoop>& l) { return l ? lab::to_string(*l) : "-"; }

void write_csv(const CascadeAnalysis& a, const fs::path& dir) {
  auto pairs = open(dir / "cascade_pairs.csv");
  pairs << "axis,inner_method,outer_method,stable,spectral_radius,cost,cost_ratio,flown,recommended,per_loop\n";
  for (const auto& x : a.axes)
    for (const auto& p : x.pairs)
      pairs << fmt::format("{},{},{},{},{:.10g},{},{},{},{},{}\n", to_string(x.axis),
                           p.inner ? to_string(*p.inner) : "", p.outer ? to_string(*p.outer) : "", p.stable,
                           p.spectral_radius, csv(p.cost), csv(p.cost_ratio), pair_text(p) == pair_text(x.flown),
                           x.recommended.stable && pair_text(p) == pair_text(x.recommended),
                           pair_text(p) == pair_text(x.per_loop));
  auto sweep = open(dir / "cascade_sweep.csv");
  sweep << "inner_hz,outer_hz,axis,inner_method,outer_method,stable,spectral_radius,cost_ratio,inner_margin_s,"
           "outer_margin_s,note\n";
  for (const auto& p : a.sweep)
    sweep << fmt::format("{:g},{:g},{},{},{},{},{:.10g},{},{},{},\"{}\"\n", p.inner_hz, p.outer_hz, to_string(p.axis),
                         p.flown.inner ? to_string(*p.flown.inner) : "", p.flown.outer ? to_string(*p.flown.outer) : "",
                         p.flown.stable, p.flown.spectral_radius, csv(p.flown.cost_ratio), csv(p.margins.inner.delay_s),
                         csv(p.margins.outer.delay_s), p.note);
  auto traj = open(dir / "cascade_trajectories.csv");
  traj << "scenario,methods,t_s,X_m,Y_m,Z_m,theta_rad,phi_rad,u_theta,u_phi\n";
  for (const auto& s : a.scenarios)
    for (const auto& q : s.result.trajectory)
      traj << fmt::format("{},{},{:.6g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g},{:.8g}\n", s.name, s.methods, q.t_s,
                          q.X_m, q.Y_m, q.Z_m, q.theta_rad, q.phi_rad, q.u_theta, q.u_phi);
}

// The sweep figure: the flown cascade (the two-rate recommendation redone at each pair) against the outer rate, one
// colour per inner rate (the same colour in every panel): cost ratio and the two delay margins.
std::string margin_ms(const LoopDelayMargin& m) { return m.delay_s ? fmt::format("{:.6g}", 1e3 * *m.delay_s) : "nan"; }

void write_figures(const CascadeAnalysis& a, const fs::path& dir) {
  const std::vector<std::string> colours{"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::string script =
      "set terminal pngcairo size 1800,900 font 'Sans,10'\nset output 'cascade_sweep.png'\nset grid\n"
      "set logscale x\nset xrange [20:250]\nset xtics (25, 50, 100, 200)\nset xlabel 'outer (motion-capture) rate [Hz]'\n"
      "set key outside right top\nset multiplot layout 2,3 title 'Two-rate cascade as flown (recommended pairs), redesigned at each "
      "(inner, outer) rate pair (exact lifting over the outer period; margin missing: beyond the search or unstable)'\n";
  for (CascadeAxis axis : {CascadeAxis::kX, CascadeAxis::kAltitude, CascadeAxis::kYaw}) {
    auto out = open(dir / fmt::format("cascade_sweep_{}.dat", to_string(axis)));
    out << "# outer_hz cost_ratio spectral_radius inner_margin_ms outer_margin_ms, one block per inner rate\n";
    for (double fi : a.options.sweep_inner_hz) {
      for (const auto& p : a.sweep)
        if (p.axis == axis && p.inner_hz == fi)
          out << fmt::format("{:g} {} {:.10g} {} {}\n", p.outer_hz,
                             p.flown.cost_ratio ? fmt::format("{:.10g}", *p.flown.cost_ratio) : "nan",
                             p.flown.spectral_radius, margin_ms(p.margins.inner), margin_ms(p.margins.outer));
      out << "\n\n";
    }
  }
  const std::vector<std::tuple<CascadeAxis, int, std::string, std::string>> panels{
      {CascadeAxis::kX, 2, "X / pitch: cost ratio", "J / J continuous cascade"},
      {CascadeAxis::kX, 4, "X / pitch: attitude-loop delay margin", "extra delay at the rotors [ms]"},
      {CascadeAxis::kX, 5, "X / pitch: position-loop delay margin", "motion-capture latency [ms]"},
      {CascadeAxis::kAltitude, 2, "altitude: cost ratio", "J / J continuous cascade"},
      {CascadeAxis::kYaw, 4, "yaw: delay margin", "extra delay at the rotors [ms]"},
      {CascadeAxis::kAltitude, 5, "altitude: delay margin", "motion-capture latency [ms]"}};
  for (const auto& [axis, column, title, ylabel] : panels) {
    std::vector<std::string> plots;
    for (std::size_t i = 0; i < a.options.sweep_inner_hz.size(); ++i)
      plots.push_back(
          fmt::format("'cascade_sweep_{}.dat' index {} using 1:{} with linespoints lw 2 pt 7 lc rgb '{}' "
                      "title 'inner {:g} Hz'",
                      to_string(axis), i, column, colours[i % colours.size()], a.options.sweep_inner_hz[i]));
    script += fmt::format("set title '{}'\nset ylabel '{}'\nplot {}\n", title, ylabel, fmt::join(plots, ", \\\n  "));
  }
  script += "unset multiplot\n";
  {
    auto out = open(dir / "cascade_figures.gp");
    out << script;
  }
  run_gnuplot(dir.string(), "cascade_figures.gp", "cascade_gnuplot.log");
}

void write_markdown(const CascadeAnalysis& a, const fs::path& dir) {
  auto out = open(dir / "report.md");
  const auto& d = a.options.design;
  out << fmt::format("# The cascade at {:g} Hz (inner) / {:g} Hz (outer)\n\n", d.inner_rate_hz, d.outer_rate_hz);
  out << "Each axis is the two-rate loop of the full axis plant with the inner controller at Ti and the outer one at "
         "To = N Ti, lifted exactly over To (discretize/multirate.h). Cost: int x'x + u'u dt from the axis' first "
         "state at 0.5, over the continuous cascade's. Delay margins: inner = extra delay before the plant input, outer "
         "= age of the motion-capture sample.\n\n";
  out << "| axis | loops | flown | radius | cost ratio | inner margin [ms] | outer margin [ms] | per-loop picks | "
         "cost ratio |\n|---|---|---|---|---|---|---|---|---|\n";
  const auto margin = [](const LoopDelayMargin& m) {
    return m.unbounded ? std::string("> search") : m.delay_s ? fmt::format("{:.2f}", 1e3 * *m.delay_s) : "-";
  };
  for (const auto& x : a.axes)
    out << fmt::format("| {} | {} / {} | {} | {:.6f} | {} | {} | {} | {} | {} |\n", to_string(x.axis),
                       loop_name(x.inner_loop), loop_name(x.outer_loop), pair_text(x.flown), x.flown.spectral_radius,
                       text(x.flown.cost_ratio), x.inner_loop ? margin(x.margins.inner) : "-",
                       x.outer_loop ? margin(x.margins.outer) : "-", pair_text(x.per_loop),
                       text(x.per_loop.cost_ratio));
  out << "\n## Recommendation per loop (flown)\n\n";
  for (const auto& x : a.axes) out << fmt::format("- **{}**: {}.\n", to_string(x.axis), x.reason);
  out << "\n## Nonlinear QBall-X4, both rates\n\n| scenario | methods | diverged | settling [s] | peak u | max tilt [rad] "
         "| waypoint errors [m] |\n|---|---|---|---|---|---|---|\n";
  for (const auto& s : a.scenarios)
    out << fmt::format("| {} | {} | {} | {} | {:.4g} | {:.4g} | {} |\n", s.name, s.methods,
                       s.result.diverged ? "yes" : "no", text(s.result.settling_time_s, "{:.3f}"), s.result.peak_u,
                       s.result.max_tilt_rad, fmt::format("{:.4f}", fmt::join(s.result.waypoint_error_m, ", ")));
  if (!a.sweep.empty()) out << "\n## Over rate pairs\n\n![sweep](cascade_sweep.png)\n\nData: cascade_sweep.csv.\n";
  out << "\nAll pairs: cascade_pairs.csv; trajectories: cascade_trajectories.csv.\n";
}

}  // namespace

nlohmann::json to_json(const CascadeAnalysis& a) {
  const auto& d = a.options.design;
  json j;
  j["structure"] = "cascade";
  j["inner_rate_hz"] = d.inner_rate_hz;
  j["outer_rate_hz"] = d.outer_rate_hz;
  j["ratio"] = std::lround(d.inner_rate_hz / d.outer_rate_hz);
  j["inner_design"] = lab::to_string(d.inner_design);
  j["simulation_s"] = a.options.simulate ? json(a.options.simulation_s) : json(nullptr);
  j["axes"] = json::array();
  for (const auto& x : a.axes) {
    json pairs = json::array();
    for (const auto& p : x.pairs) pairs.push_back(to_json(p));
    j["axes"].push_back(
        {{"axis", to_string(x.axis)},
         {"inner_loop", x.inner_loop ? json(lab::to_string(*x.inner_loop)) : json(nullptr)},
         {"outer_loop", x.outer_loop ? json(lab::to_string(*x.outer_loop)) : json(nullptr)},
         {"continuous_cost", x.continuous_cost},
         {"flown", to_json(x.flown)},
         {"per_loop", to_json(x.per_loop)},
         {"poles", eigenvalues_to_json(x.poles)},
         {"delay_margin",
          {{"inner", x.inner_loop ? to_json(x.margins.inner) : json(nullptr)},
           {"outer", x.outer_loop ? to_json(x.margins.outer) : json(nullptr)}}},
         {"pairs", pairs},
         {"recommended", x.recommended.stable ? to_json(x.recommended) : json(nullptr)},
         {"recommended_delay_margin",
          x.recommended.stable ? json{{"inner", x.inner_loop ? to_json(x.recommended_margins.inner) : json(nullptr)},
                                      {"outer", x.outer_loop ? to_json(x.recommended_margins.outer) : json(nullptr)}}
                               : json(nullptr)},
         {"reason", x.reason}});
  }
  j["scenarios"] = json::array();
  for (const auto& s : a.scenarios) {
    json r = to_json(s.result);
    r["name"] = s.name;
    r["methods"] = s.methods;
    j["scenarios"].push_back(r);
  }
  j["sweep"] = json::array();
  for (const auto& p : a.sweep) {
    json r = to_json(p.flown);
    r["inner_hz"] = p.inner_hz;
    r["outer_hz"] = p.outer_hz;
    r["axis"] = to_string(p.axis);
    // The altitude axis has no inner loop, yaw no outer one (as in axes[]).
    r["delay_margin"] = {{"inner", p.axis != CascadeAxis::kAltitude ? to_json(p.margins.inner) : json(nullptr)},
                         {"outer", p.axis != CascadeAxis::kYaw ? to_json(p.margins.outer) : json(nullptr)}};
    if (!p.note.empty()) r["note"] = p.note;
    j["sweep"].push_back(r);
  }
  return j;
}

void print_cascade(const CascadeAnalysis& a) {
  const auto& d = a.options.design;
  fmt::print("sdtk compare --structure cascade: inner {:g} Hz, outer {:g} Hz (N = {}), inner design {}\n\n",
             d.inner_rate_hz, d.outer_rate_hz, std::lround(d.inner_rate_hz / d.outer_rate_hz),
             lab::to_string(d.inner_design));
  fmt::print("  {:<9} {:<15} {:<11} {:>10} {:>11} {:>12} {:>12}  {}\n", "axis", "loops", "flown", "radius",
             "cost_ratio", "inner_dm[ms]", "outer_dm[ms]", "per-loop picks (cost ratio)");
  const auto margin = [](bool has, const LoopDelayMargin& m) {
    return !has          ? std::string("-")
           : m.unbounded ? std::string(">max")
           : m.delay_s   ? fmt::format("{:.2f}", 1e3 * *m.delay_s)
                         : "-";
  };
  for (const auto& x : a.axes)
    fmt::print("  {:<9} {:<15} {:<11} {:>10.6f} {:>11} {:>12} {:>12}  {} ({})\n", to_string(x.axis),
               fmt::format("{}/{}", loop_name(x.inner_loop), loop_name(x.outer_loop)), pair_text(x.flown),
               x.flown.spectral_radius, text(x.flown.cost_ratio), margin(x.inner_loop.has_value(), x.margins.inner),
               margin(x.outer_loop.has_value(), x.margins.outer), pair_text(x.per_loop), text(x.per_loop.cost_ratio));
  fmt::print("\n");
  for (const auto& x : a.axes) fmt::print("fly ({}): {}\n", to_string(x.axis), x.reason);
  if (!a.scenarios.empty()) fmt::print("\nnonlinear QBall-X4 at both rates:\n");
  for (const auto& s : a.scenarios)
    fmt::print("  {:<15} {:<12} diverged {:<3} settling {} s, peak u {:.4g}, max tilt {:.4g} rad{}\n", s.name,
               s.methods, s.result.diverged ? "yes" : "no", text(s.result.settling_time_s, "{:.3f}"), s.result.peak_u,
               s.result.max_tilt_rad,
               s.result.waypoint_error_m.empty()
                   ? ""
                   : fmt::format(", waypoint errors {:.4f} m", fmt::join(s.result.waypoint_error_m, ", ")));
  if (!a.sweep.empty()) {
    fmt::print("\nsweep (the flown design redone at each pair), X/pitch cost ratio:\n  {:>8}", "inner\\outer");
    for (double fo : a.options.sweep_outer_hz) fmt::print(" {:>9}", fmt::format("{:g}Hz", fo));
    fmt::print("\n");
    for (double fi : a.options.sweep_inner_hz) {
      fmt::print("  {:>8}", fmt::format("{:g}Hz", fi));
      for (double fo : a.options.sweep_outer_hz) {
        std::string cell = "n/a";
        for (const auto& p : a.sweep)
          if (p.axis == CascadeAxis::kX && p.inner_hz == fi && p.outer_hz == fo)
            cell = !p.note.empty() ? "failed" : p.flown.stable ? text(p.flown.cost_ratio, "{:.5g}") : "unstable";
        fmt::print(" {:>9}", cell);
      }
      fmt::print("\n");
    }
  }
}

void write_cascade_report(const CascadeAnalysis& a, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("compare --out: cannot create {}: {}", dir, ec.message()));
  write_csv(a, dir);
  write_markdown(a, dir);
  if (!a.sweep.empty()) write_figures(a, dir);
}

}  // namespace sdtk::cli
