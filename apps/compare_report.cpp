// sdtk compare --out DIR: the CSV data, the gnuplot figures and the Markdown report.
#include "compare_report.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>

#include "sdtk/model/error.h"

namespace sdtk::cli {
namespace {

namespace fs = std::filesystem;

std::string csv(const std::optional<double>& v) { return v && std::isfinite(*v) ? fmt::format("{:.10g}", *v) : ""; }
std::string md(const std::optional<double>& v) { return v && std::isfinite(*v) ? fmt::format("{:.6g}", *v) : "-"; }

std::ofstream open(const fs::path& path) {
  std::ofstream f(path);
  if (!f) throw InputError(fmt::format("compare --out: cannot write {}", path.string()));
  return f;
}

std::size_t lab_index(const Comparison& c) {
  const auto& r = c.options.rates_hz;
  return static_cast<std::size_t>(std::find(r.begin(), r.end(), c.options.lab_rate_hz) - r.begin());
}

const RateResult& at_lab(const Comparison& c, const MethodResult& r) {
  return r.method == CompareMethod::kContinuous ? r.rates[0] : r.rates[lab_index(c)];
}

std::string series_name(const MethodResult& r) { return fmt::format("{}-{}", r.design, to_string(r.method)); }

// The margins' columns of rates.csv (empty cells where a value does not exist).
const char* margin_csv_header() {
  return "delay_margin_s,delay_margin_capped,gain_margin_lower,gain_margin_upper,robust_samples,stable_fraction,"
         "cost_p50,cost_p95,h2_norm_p50,h2_norm_p95";
}

std::optional<double> delay_margin_value(const RateResult& x) {
  const auto& dm = x.delay_margin;
  if (!dm || dm->outcome == MarginOutcome::kUnstable) return std::nullopt;
  return dm->outcome == MarginOutcome::kCapped ? dm->cap_s : *dm->delay_s;
}

std::string margin_csv(const RateResult& x) {
  const auto& g = x.gain_margin;
  const bool has_gain = g && g->outcome != MarginOutcome::kUnstable;
  const auto& r = x.robust;
  return fmt::format("{},{},{},{},{},{},{},{},{},{}", csv(delay_margin_value(x)),
                     x.delay_margin && x.delay_margin->outcome == MarginOutcome::kCapped,
                     has_gain ? csv(g->lower) : "", has_gain ? csv(g->upper) : "", r ? std::to_string(r->samples) : "",
                     r ? csv(r->stable_fraction) : "", r ? csv(r->cost_p50) : "", r ? csv(r->cost_p95) : "",
                     r ? csv(r->h2_norm_p50) : "", r ? csv(r->h2_norm_p95) : "");
}

void write_csv(const Comparison& c, const fs::path& dir) {
  auto rates = open(dir / "rates.csv");
  rates << "design,method,rate_hz,Ts_s,stable,spectral_radius,cost,cost_ratio,h2_norm,settling_time_s,"
           "overshoot_percent,peak_u,intersample_error_m,disturbed_settling_time_s,disturbed_peak_u,"
        << margin_csv_header() << "\n";
  auto poles = open(dir / "poles.csv");
  poles << "design,method,rate_hz,re,im\n";
  auto ts_max = open(dir / "ts_max.csv");
  ts_max << "design,method,Ts_max_s,unbounded\n";
  auto responses = open(dir / "responses.csv");
  responses << "design,method,t_s,X_m,theta_rad,u\n";
  for (const auto& r : c.results) {
    if (is_emulation(r.method)) ts_max << fmt::format("{},{},{},{}\n", r.design, to_string(r.method), csv(r.Ts_max_s), r.Ts_max_unbounded);
    for (const auto& x : r.rates) {
      const std::string rate = x.Ts_s > 0 ? fmt::format("{:.10g}", 1.0 / x.Ts_s) : "";
      const auto& s = x.simulation;
      const auto& d = x.simulation_disturbed;
      rates << fmt::format("{},{},{},{:.10g},{},{},{},{},{},{},{},{},{},{},{}", r.design, to_string(r.method), rate,
                           x.Ts_s, x.stable, csv(x.spectral_radius), csv(x.cost), csv(x.cost_ratio), csv(x.h2_norm),
                           s ? csv(s->settling_time_s) : "", s ? csv(s->overshoot_percent) : "",
                           s ? csv(s->peak_u) : "", s ? csv(s->intersample_error_m) : "",
                           d ? csv(d->settling_time_s) : "", d ? csv(d->peak_u) : "")
           << "," << margin_csv(x) << "\n";
      for (const auto& p : x.poles) poles << fmt::format("{},{},{},{:.10g},{:.10g}\n", r.design, to_string(r.method), rate, p.real(), p.imag());
      for (const auto& p : x.response)
        responses << fmt::format("{},{},{:.6g},{:.8g},{:.8g},{:.8g}\n", r.design, to_string(r.method), p.t_s, p.X_m,
                                 p.theta_rad, p.u);
    }
  }
}

// One data block per series (gnuplot `index`), so each plot is a list of `index i` clauses.
struct DataFile {
  fs::path path;
  std::vector<std::string> titles;
};

std::string plot_list(const DataFile& f, const std::string& using_clause, const std::string& style) {
  std::vector<std::string> parts;
  for (std::size_t i = 0; i < f.titles.size(); ++i)
    parts.push_back(fmt::format("'{}' index {} using {} with {} title '{}'", f.path.filename().string(), i,
                                using_clause, style, f.titles[i]));
  return fmt::format("{}", fmt::join(parts, ", \\\n  "));
}

// robustness.png against rate, one series per sampled method in the order (and so the colours)
// of the other sweep figures: the delay margin in periods and, with uncertainty, the stable
// fraction of the draws and the draws' median and 95th percentile of the criterion (H2 norm
// or cost) over the continuous design's.
std::string robustness_figure(const Comparison& c, const fs::path& dir, const std::vector<std::string>& titles) {
  DataFile f{dir / "robustness.dat", titles};
  auto out = open(f.path);
  for (const auto& r : c.results) {
    if (r.method == CompareMethod::kContinuous) continue;
    const auto summary = std::find_if(c.summaries.begin(), c.summaries.end(),
                                      [&](const DesignSummary& s) { return s.design == r.design; });
    const bool h2 = summary->continuous_h2.has_value();
    const double reference = h2 ? *summary->continuous_h2 : summary->continuous_cost;
    for (const auto& x : r.rates) {
      const auto tau = delay_margin_value(x);
      const auto& rb = x.robust;
      const auto ratio = [&](const std::optional<double>& v) {
        return v && std::isfinite(*v) ? fmt::format("{:.10g}", *v / reference) : std::string("nan");
      };
      out << fmt::format("{:.8g} {} {} {} {}\n", 1.0 / x.Ts_s, tau ? fmt::format("{:.8g}", *tau / x.Ts_s) : "nan",
                         rb ? fmt::format("{:.6g}", rb->stable_fraction) : "nan",
                         rb ? ratio(h2 ? rb->h2_norm_p50 : rb->cost_p50) : "nan",
                         rb ? ratio(h2 ? rb->h2_norm_p95 : rb->cost_p95) : "nan");
    }
    out << "\n\n";
  }
  const bool robust = !c.options.uncertainty.empty();
  std::string script = fmt::format(
      "set terminal pngcairo size 1100,{3} font 'Sans,11'\nset output 'robustness.png'\nset logscale x\n"
      "unset logscale y\nset xlabel 'sample rate [Hz]'\n"
      "set multiplot layout {0},1 title 'Robustness of each sampled loop against rate{1}'\n"
      "set ylabel 'delay margin [periods]'\nset title 'Extra input delay the loop survives (unstable: not drawn; "
      "the recommendation needs >= 1 period)'\nset yrange [0:*]\nplot {2}, 1 with lines dt 2 lc 'black' "
      "title '1 period'\n",
      robust ? 3 : 1,
      robust ? fmt::format(": {} draws of {}", c.options.robust_samples, c.options.uncertainty.source) : "",
      plot_list(f, "1:2", "linespoints lw 2"), robust ? 1050 : 450);
  if (robust) {
    script += fmt::format(
        "set ylabel 'stable fraction'\nset title 'Fraction of the parameter draws with a stable loop (>= 0.99 "
        "needed)'\nset yrange [0:1.05]\nplot {}, 0.99 with lines dt 2 lc 'black' title '0.99'\n",
        plot_list(f, "1:3", "linespoints lw 2"));
    // p50 solid, p95 dashed, the same colour per method (linetype i + 1 of the series).
    std::vector<std::string> parts;
    for (std::size_t i = 0; i < titles.size(); ++i) {
      parts.push_back(fmt::format("'robustness.dat' index {0} using 1:4 with linespoints lw 2 lt {1} title '{2}'",
                                  i, i + 1, titles[i]));
      parts.push_back(fmt::format("'robustness.dat' index {0} using 1:5 with lines lw 1.5 dt 2 lt {1} notitle", i, i + 1));
    }
    script += fmt::format(
        "set ylabel 'over the continuous design'\nset title 'Draws: median (solid) and 95th percentile (dashed) of "
        "the H2 norm (h2) or cost (lqr)'\nset yrange [*:*]\nplot {}\n",
        fmt::join(parts, ", \\\n  "));
  }
  return script + "unset multiplot\nset yrange [*:*]\nset terminal pngcairo size 1100,700 font 'Sans,11'\n";
}

void write_figures(const Comparison& c, const fs::path& dir) {
  std::string script = "set terminal pngcairo size 1100,700 font 'Sans,11'\nset grid\nset key outside right\n";
  std::set<std::string> designs;
  for (const auto& r : c.results) designs.insert(r.design);
  // Responses at the lab rate against the continuous design.
  for (const auto& d : designs) {
    DataFile f{dir / fmt::format("response_{}.dat", d), {}};
    auto out = open(f.path);
    for (const auto& r : c.results) {
      if (r.design != d || at_lab(c, r).response.empty()) continue;
      for (const auto& p : at_lab(c, r).response) out << fmt::format("{:.6g} {:.8g} {:.8g}\n", p.t_s, p.X_m, p.u);
      out << "\n\n";
      f.titles.push_back(r.method == CompareMethod::kContinuous ? "continuous" : fmt::format("{} at {:g} Hz", to_string(r.method), c.options.lab_rate_hz));
    }
    if (f.titles.empty()) continue;
    // The QBall-X4 designs simulate the nonlinear vehicle; a --plant design its linear plant.
    const auto summary = std::find_if(c.summaries.begin(), c.summaries.end(),
                                      [&](const DesignSummary& s) { return s.design == d; });
    const bool linear = summary != c.summaries.end() && summary->simulated_plant == "linear plant";
    script += fmt::format(
        "set output 'response_{0}.png'\nset multiplot layout 2,1 title '{0}: {4}, "
        "each method at {1:g} Hz against the continuous design'\nset xlabel 't [s]'\nset ylabel '{5}' noenhanced\nplot {2}\n"
        "set ylabel '{6}' noenhanced\nplot {3}\nunset multiplot\n",
        d, c.options.lab_rate_hz, plot_list(f, "1:2", "lines lw 2"), plot_list(f, "1:3", "steps lw 1.5"),
        linear ? "linear plant from x0" : "nonlinear QBall-X4 from X = 0.5 m", linear ? "x_1" : "X [m]",
        linear ? "u_1" : "u_theta [PWM]");
  }
  // Cost ratio, spectral radius and H2 norm against rate.
  DataFile sweep{dir / "sweep.dat", {}};
  {
    auto out = open(sweep.path);
    for (const auto& r : c.results) {
      if (r.method == CompareMethod::kContinuous) continue;
      for (const auto& x : r.rates)
        out << fmt::format("{:.8g} {} {} {}\n", 1.0 / x.Ts_s, x.stable ? csv(x.cost_ratio) : "nan",
                           csv(x.spectral_radius).empty() ? "nan" : csv(x.spectral_radius),
                           x.stable && x.h2_norm ? csv(x.h2_norm) : "nan");
      out << "\n\n";
      sweep.titles.push_back(series_name(r));
    }
  }
  script += fmt::format(
      "set output 'cost_ratio.png'\nset logscale x\nunset logscale y\nset xlabel 'sample rate [Hz]'\n"
      "set ylabel 'J sampled / J continuous'\nset title 'Exact sampled-data cost from x0 over the continuous "
      "design''s cost (unstable: not drawn)'\nplot {}\n",
      plot_list(sweep, "1:2", "linespoints lw 2"));
  script += fmt::format(
      "set output 'spectral_radius.png'\nunset logscale y\nset ylabel 'max |z|'\nset title 'Spectral radius of the "
      "sampled loop (>= 1: unstable)'\nset yrange [*:*]\nplot {}, 1 with lines dt 2 lc 'black' title 'stability limit'\n",
      plot_list(sweep, "1:3", "linespoints lw 2"));
  // H2 norms of the designs with a noise model, over their continuous optimum: the methods
  // differ by fractions of a percent, which an absolute axis would hide.
  DataFile h2{dir / "h2_norm.dat", {}};
  {
    auto out = open(h2.path);
    for (const auto& r : c.results) {
      const auto summary = std::find_if(c.summaries.begin(), c.summaries.end(),
                                        [&](const DesignSummary& s) { return s.design == r.design; });
      if (r.method == CompareMethod::kContinuous || summary == c.summaries.end() || !summary->continuous_h2) continue;
      for (const auto& x : r.rates)
        out << fmt::format("{:.8g} {}\n", 1.0 / x.Ts_s,
                           x.stable && x.h2_norm ? fmt::format("{:.10g}", *x.h2_norm / *summary->continuous_h2) : "nan");
      out << "\n\n";
      h2.titles.push_back(series_name(r));
    }
  }
  if (!h2.titles.empty())
    script += fmt::format(
        "set output 'h2_norm.png'\nunset logscale y\nset ylabel 'H2 sampled / H2 continuous'\nset title 'Hybrid H2 "
        "norm of the sampled loop over the continuous optimum (unstable: not drawn)'\nset yrange [*:*]\nplot {}\n",
        plot_list(h2, "1:2", "linespoints lw 2"));
  script += robustness_figure(c, dir, sweep.titles);
  script += "unset logscale\n";
  // Ts_max per emulated method.
  {
    auto out = open(dir / "ts_max.dat");
    for (const auto& r : c.results)
      if (is_emulation(r.method) && r.Ts_max_s) out << fmt::format("\"{}\" {:.8g}\n", series_name(r), *r.Ts_max_s);
    script += fmt::format(
        "set output 'ts_max.png'\nset title 'Largest stable sample period of each emulated design (lab period "
        "{:.4g} s dashed)'\nset xlabel ''\nset ylabel 'Ts_max [s]' noenhanced\nset style fill solid 0.6\nset boxwidth 0.6\n"
        "set yrange [0:*]\nunset key\nplot 'ts_max.dat' using 0:2:xtic(1) with boxes, '' using 0:2:(sprintf('%.4g s', "
        "$2)) with labels offset 0,1, {:.8g} with lines dt 2 lc 'black'\nset key outside right\nset yrange [*:*]\n"
        "set xtics autofreq\n",
        1.0 / c.options.lab_rate_hz, 1.0 / c.options.lab_rate_hz);
  }
  // Pole maps at the lab rate and at the slowest rate, with the unit circle.
  const double slowest = *std::min_element(c.options.rates_hz.begin(), c.options.rates_hz.end());
  for (const auto& d : designs) {
    DataFile f{dir / fmt::format("poles_{}.dat", d), {}};
    auto out = open(f.path);
    for (double rate : {c.options.lab_rate_hz, slowest}) {
      const auto idx = static_cast<std::size_t>(std::find(c.options.rates_hz.begin(), c.options.rates_hz.end(), rate) - c.options.rates_hz.begin());
      for (const auto& r : c.results) {
        if (r.design != d || r.method == CompareMethod::kContinuous) continue;
        for (const auto& p : r.rates[idx].poles) out << fmt::format("{:.10g} {:.10g}\n", p.real(), p.imag());
        out << "\n\n";
        f.titles.push_back(fmt::format("{} at {:g} Hz", to_string(r.method), rate));
      }
      if (rate == slowest) break;
    }
    script += fmt::format(
        "set output 'poles_{0}.png'\nset title '{0}: closed-loop poles of the sampled loop (z-plane)'\n"
        "set size ratio -1\nset xlabel 'Re z'\nset ylabel 'Im z'\nset parametric\nset trange [0:2*pi]\n"
        "plot cos(t),sin(t) with lines lc 'black' title 'unit circle', \\\n  {1}\nunset parametric\nset size noratio\n",
        d, plot_list(f, "1:2", "points pt 7 ps 1.2"));
  }
  {
    auto out = open(dir / "figures.gp");
    out << script;
  }
  const std::string cmd = fmt::format("cd '{}' && gnuplot figures.gp 2> gnuplot.log", dir.string());
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error(fmt::format("gnuplot failed; see {}", (dir / "gnuplot.log").string()));
}

// Margins of each sampled method at the lab rate: delay margin, gain margin and, with
// uncertainty, the parameter draws' stable fraction and percentiles.
void write_margins_table(const Comparison& c, const DesignSummary& s, std::ofstream& out) {
  const bool robust = !c.options.uncertainty.empty(), h2 = s.continuous_h2.has_value();
  const char* what = h2 ? "H2 norm" : "cost";
  out << fmt::format("\nMargins at {:g} Hz (delay margin: extra input delay between hold and plant the loop "
                     "survives, capped at {:g} periods; gain margin: factors on the plant input){}:\n\n",
                     c.options.lab_rate_hz, c.options.delay_margin.max_delay_samples,
                     robust ? fmt::format("; {} parameter draws of {}", c.options.robust_samples, c.options.uncertainty.source)
                            : "");
  out << "| method | delay margin [ms] | delay margin [periods] | gain margin |";
  if (robust) out << fmt::format(" stable fraction | {0} p50 | {0} p95 |", what);
  out << (robust ? "\n|---|---|---|---|---|---|---|\n" : "\n|---|---|---|---|\n");
  for (const auto& r : c.results) {
    if (r.design != s.design || r.method == CompareMethod::kContinuous) continue;
    const RateResult& x = at_lab(c, r);
    const auto tau = delay_margin_value(x);
    const std::string capped = x.delay_margin && x.delay_margin->outcome == MarginOutcome::kCapped ? ">= " : "";
    const auto& g = x.gain_margin;
    out << fmt::format("| {} | {} | {} | {} |", to_string(r.method), tau ? capped + md(1e3 * *tau) : "-",
                       tau ? capped + md(*tau / x.Ts_s) : "-",
                       g && g->outcome != MarginOutcome::kUnstable
                           ? fmt::format("[{}, {}]", md(g->lower), g->upper ? md(g->upper) : "inf")
                           : "-");
    if (robust) {
      const auto& rb = x.robust;
      out << fmt::format(" {} | {} | {} |", rb ? md(rb->stable_fraction) : "-",
                         rb ? md(h2 ? rb->h2_norm_p50 : rb->cost_p50) : "-",
                         rb ? md(h2 ? rb->h2_norm_p95 : rb->cost_p95) : "-");
    }
    out << "\n";
  }
}

void write_markdown(const Comparison& c, const fs::path& dir) {
  auto out = open(dir / "report.md");
  out << fmt::format("# Which discrete controller to fly at {:g} Hz\n\n", c.options.lab_rate_hz);
  out << fmt::format(
      "Rates compared: {} Hz{}. Cost: the exact continuous-time integral of the running cost of the hybrid loop "
      "from x0 (Van Loan over one period, then a discrete Lyapunov sum), divided by the continuous design's cost. "
      "H2 norm: root mean power of z(t) under unit white noise, measurement noise averaged over each period.\n\n",
      fmt::join(c.options.rates_hz, ", "), c.options.computation_delay ? ", with one sample of computation delay" : "");
  out << "## Recommendation\n\n";
  for (const auto& rec : c.recommendations)
    out << fmt::format("- **{}: fly {}** - {}.\n", rec.design, rec.method ? to_string(*rec.method) : "none", rec.reason);
  for (const auto& s : c.summaries) {
    out << fmt::format("\n## {} design\n\nContinuous cost {:.6g}", s.design, s.continuous_cost);
    if (s.continuous_h2) out << fmt::format(", continuous H2 norm {:.6g}", *s.continuous_h2);
    if (s.prewarp_rad_s) out << fmt::format(", prewarp at the loop gain crossover {:.6g} rad/s", *s.prewarp_rad_s);
    out << fmt::format(".\n\nAt the lab rate ({:g} Hz; the continuous row is the reference){}:\n\n", c.options.lab_rate_hz,
                       s.simulated_plant.empty() ? "" : fmt::format("; simulation of the {}", s.simulated_plant));
    // The linear plant's first state has the file's units, not metres.
    out << fmt::format("| method | Ts_max [s] | stable | spectral radius | cost | cost ratio | H2 norm | settling [s] | "
                       "overshoot [%] | peak abs(u) | inter-sample error {} |\n",
                       s.simulated_plant == "linear plant" ? "(x_1)" : "[m]");
    out << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : c.results) {
      if (r.design != s.design) continue;
      const RateResult& x = at_lab(c, r);
      const auto& sim = x.simulation;
      out << fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", to_string(r.method),
                         r.Ts_max_unbounded ? "inf" : md(r.Ts_max_s), x.stable ? "yes" : "no", md(x.spectral_radius),
                         md(x.cost), md(x.cost_ratio), md(x.h2_norm), sim ? md(sim->settling_time_s) : "-",
                         sim ? md(sim->overshoot_percent) : "-", sim ? md(sim->peak_u) : "-",
                         sim ? md(sim->intersample_error_m) : "-");
    }
    write_margins_table(c, s, out);
    out << fmt::format("\n![responses](response_{0}.png)\n\n![poles](poles_{0}.png)\n", s.design);
  }
  const bool any_h2 = std::any_of(c.summaries.begin(), c.summaries.end(),
                                  [](const DesignSummary& s) { return s.continuous_h2.has_value(); });
  out << "\n## Over the rates\n\n![cost ratio](cost_ratio.png)\n\n![spectral radius](spectral_radius.png)\n\n"
      << (any_h2 ? "![H2 norm over the continuous optimum](h2_norm.png)\n\n" : "")
      << "![Ts_max](ts_max.png)\n\n![robustness](robustness.png)\n\nData: rates.csv, ts_max.csv, poles.csv, "
         "responses.csv.\n";
}

}  // namespace

void write_compare_report(const Comparison& c, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("compare --out: cannot create {}: {}", dir, ec.message()));
  write_csv(c, dir);
  write_markdown(c, dir);
  write_figures(c, dir);
}

}  // namespace sdtk::cli
