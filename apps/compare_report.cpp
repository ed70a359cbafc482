// sdtk compare --out DIR: the CSV data, the gnuplot figures and the Markdown report.
#include "compare_report.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <stdexcept>

#include "sdtk/model/error.h"
#include "sdtk/model/gnuplot.h"

namespace sdtk::cli {
namespace {

// The lab rate in every rate figure: a labelled black dash-dot line, apart from the dotted grid.
std::string lab_rate_marker(double lab_rate_hz) {
  return fmt::format(
      "set arrow 1 from {0:g}, graph 0 to {0:g}, graph 1 nohead dt 4 lw 2 lc 'black' front\n"
      "set label 1 'lab {0:g} Hz' at {0:g}, graph 0.97 right offset -0.5, 0 tc 'black' front\n",
      lab_rate_hz);
}

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string csv(const std::optional<double>& v) { return v && std::isfinite(*v) ? fmt::format("{:.10g}", *v) : ""; }
std::string md(const std::optional<double>& v) { return v && std::isfinite(*v) ? fmt::format("{:.6g}", *v) : "-"; }
std::string dat(double v) { return std::isfinite(v) ? fmt::format("{:.10g}", v) : "nan"; }

std::ofstream open(const fs::path& path) {
  std::ofstream f(path);
  if (!f) throw InputError(fmt::format("compare --out: cannot write {}", path.string()));
  return f;
}

std::size_t rate_index(const Comparison& c, double rate) {
  const auto& r = c.options.rates_hz;
  return static_cast<std::size_t>(std::find(r.begin(), r.end(), rate) - r.begin());
}
const RateResult& at_lab(const Comparison& c, const MethodResult& r) {
  return r.method == CompareMethod::kContinuous ? r.rates[0] : r.rates[c.lab_index()];
}

const DesignSummary* summary_of(const Comparison& c, const std::string& design) {
  const auto s =
      std::find_if(c.summaries.begin(), c.summaries.end(), [&](const DesignSummary& x) { return x.design == design; });
  return s == c.summaries.end() ? nullptr : &*s;
}

// One colour per method in every figure (the design is told apart by the line's dash).
unsigned method_colour(CompareMethod m) {
  switch (m) {
    case CompareMethod::kContinuous: return 0x000000;
    case CompareMethod::kZoh: return 0x1f77b4;
    case CompareMethod::kTustin: return 0xff7f0e;
    case CompareMethod::kPrewarp: return 0x2ca02c;
    case CompareMethod::kDlqr: return 0xd62728;
    case CompareMethod::kLqrd: return 0x9467bd;
    case CompareMethod::kDh2: return 0x8c564b;
    case CompareMethod::kDh2Current: return 0xe377c2;
  }
  return 0x7f7f7f;
}
std::string colour(CompareMethod m) { return fmt::format("lc rgb '#{:06x}'", method_colour(m)); }
std::string design_style(const std::string& design) { return design == "lqr" ? "dt 1 pt 7" : "dt 2 pt 5"; }

// "flies", "diverged at 0.08 s", "saturated 1.2 s" for a report cell.
std::string outcome(const std::optional<HybridMetrics>& m) {
  if (!m) return "-";
  if (m->diverged) return fmt::format("**diverged** at {:.3g} s", m->diverged_at_s.value_or(m->simulated_s));
  if (m->saturated_s && *m->saturated_s > 0) return fmt::format("flies, saturated {:.3g} s", *m->saturated_s);
  return "flies";
}

std::string metrics_csv(const std::optional<HybridMetrics>& m) {
  if (!m) return ",,,,,,,,";
  return fmt::format("{},{},{},{},{},{},{},{},{}", csv(m->settling_time_s), csv(m->overshoot_percent), csv(m->peak_u),
                     csv(m->intersample_error_m), m->diverged, csv(m->diverged_at_s), csv(m->saturated_s),
                     csv(m->max_tilt_rad), csv(m->simulated_s));
}

constexpr const char* kMetricColumns =
    "settling_time_s,overshoot_percent,peak_u,intersample_error_m,diverged,diverged_at_s,saturated_s,max_tilt_rad,"
    "simulated_s";

// "a,b" -> "task_a,task_b".
std::string prefixed(const std::string& columns, const std::string& prefix) {
  std::string out;
  for (std::size_t a = 0; a <= columns.size();) {
    std::size_t b = columns.find(',', a);
    if (b == std::string::npos) b = columns.size();
    out += (out.empty() ? "" : ",") + prefix + columns.substr(a, b - a);
    a = b + 1;
  }
  return out;
}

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
                     x.delay_margin && x.delay_margin->outcome == MarginOutcome::kCapped, has_gain ? csv(g->lower) : "",
                     has_gain ? csv(g->upper) : "", r ? std::to_string(r->samples) : "",
                     r ? csv(r->stable_fraction) : "", r ? csv(r->cost_p50) : "", r ? csv(r->cost_p95) : "",
                     r ? csv(r->h2_norm_p50) : "", r ? csv(r->h2_norm_p95) : "");
}

void write_csv(const Comparison& c, const fs::path& dir) {
  auto rates = open(dir / "rates.csv");
  rates << fmt::format(
      "design,method,rate_hz,Ts_s,stable,spectral_radius,cost,cost_ratio,h2_norm,{},{},"
      "disturbed_settling_time_s,disturbed_peak_u,disturbed_diverged,note,{}\n",
      kMetricColumns, prefixed(kMetricColumns, "task_"), margin_csv_header());
  auto poles = open(dir / "poles.csv");
  poles << "design,method,rate_hz,re,im\n";
  auto ts_max = open(dir / "ts_max.csv");
  ts_max << "design,method,Ts_max_s,unbounded,note\n";
  auto responses = open(dir / "responses.csv");
  responses << "design,method,scenario,t_s,X_m,X_ref_m,theta_rad,u\n";
  for (const auto& r : c.results) {
    if (is_emulation(r.method))
      ts_max << fmt::format("{},{},{},{},\"{}\"\n", r.design, to_string(r.method), csv(r.Ts_max_s), r.Ts_max_unbounded,
                            r.note);
    for (const auto& x : r.rates) {
      const std::string rate = x.Ts_s > 0 ? fmt::format("{:.10g}", 1.0 / x.Ts_s) : "";
      const auto& d = x.simulation_disturbed;
      rates << fmt::format("{},{},{},{:.10g},{},{},{},{},{},{},{},{},{},{},\"{}\",{}\n", r.design, to_string(r.method),
                           rate, x.Ts_s, x.stable, csv(x.spectral_radius), csv(x.cost), csv(x.cost_ratio),
                           csv(x.h2_norm), metrics_csv(x.simulation), metrics_csv(x.simulation_task),
                           d ? csv(d->settling_time_s) : "", d ? csv(d->peak_u) : "",
                           d ? (d->diverged ? "true" : "false") : "", x.note, margin_csv(x));
      for (const auto& p : x.poles)
        poles << fmt::format("{},{},{},{:.10g},{:.10g}\n", r.design, to_string(r.method), rate, p.real(), p.imag());
      for (const auto* scenario : {&x.response, &x.response_task})
        for (const auto& p : *scenario)
          responses << fmt::format("{},{},{},{:.6g},{:.8g},{:.8g},{:.8g},{:.8g}\n", r.design, to_string(r.method),
                                   scenario == &x.response ? "offset" : "task", p.t_s, p.X_m, p.X_ref_m, p.theta_rad,
                                   p.u);
    }
  }
}

// One data block per series (gnuplot `index`), so each plot is a list of `index i` clauses.
struct Series {
  std::string title, style;
};

std::string plot_list(const fs::path& file, const std::vector<Series>& series, const std::string& using_clause,
                      const std::string& with) {
  std::vector<std::string> parts;
  for (std::size_t i = 0; i < series.size(); ++i)
    parts.push_back(fmt::format("'{}' index {} using {} with {} {} title '{}'", file.filename().string(), i,
                                using_clause, with, series[i].style, series[i].title));
  return fmt::format("{}", fmt::join(parts, ", \\\n  "));
}

// robustness.png against rate, the series (and so the colours) of the other sweep figures:
// the delay margin in periods and, with uncertainty, the stable fraction of the draws and the
// draws' median and 95th percentile of the criterion (H2 norm or cost) over the continuous
// design's.
std::string robustness_figure(const Comparison& c, const fs::path& dir, const std::vector<Series>& series) {
  const fs::path file = dir / "robustness.dat";
  auto out = open(file);
  for (const auto& r : c.results) {
    if (r.method == CompareMethod::kContinuous || r.skipped) continue;
    const DesignSummary* summary = summary_of(c, r.design);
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
      "set terminal pngcairo size 1200,{3} font 'Sans,11'\nset output 'robustness.png'\nset logscale x\n"
      "unset logscale y\nset xlabel 'sample rate [Hz]'\n{4}"
      "set multiplot layout {0},1 title 'Robustness of each sampled loop against rate{1}'\n"
      "set ylabel 'delay margin [periods]'\nset title 'Extra input delay the loop survives (unstable: not drawn; "
      "the recommendation needs >= 1 period)'\nset yrange [0:*]\nplot {2}, 1 with lines dt 2 lc 'black' "
      "title '1 period'\n",
      robust ? 3 : 1,
      robust ? fmt::format(": {} draws of {}", c.options.robust_samples, c.options.uncertainty.source) : "",
      plot_list(file, series, "1:2", "linespoints lw 2"), robust ? 1050 : 500, lab_rate_marker(c.options.lab_rate_hz));
  if (robust) {
    script += fmt::format(
        "set ylabel 'stable fraction'\nset title 'Fraction of the parameter draws with a stable loop (>= 0.99 "
        "needed)'\nset yrange [0:1.05]\nplot {}, 0.99 with lines dt 2 lc 'black' title '0.99'\n",
        plot_list(file, series, "1:3", "linespoints lw 2"));
    // p50 solid, p95 thin, each in its method's colour.
    std::vector<std::string> parts;
    for (std::size_t i = 0; i < series.size(); ++i) {
      parts.push_back(fmt::format("'robustness.dat' index {0} using 1:4 with linespoints lw 2 {1} title '{2}'", i,
                                  series[i].style, series[i].title));
      parts.push_back(
          fmt::format("'robustness.dat' index {0} using 1:5 with lines lw 1 {1} notitle", i, series[i].style));
    }
    script += fmt::format(
        "set ylabel 'over the continuous design'\nset title 'Draws: median (thick) and 95th percentile (thin) of "
        "the H2 norm (h2) or cost (lqr)'\nset yrange [*:*]\nplot {}\n",
        fmt::join(parts, ", \\\n  "));
  }
  return script +
         "unset multiplot\nunset arrow 1\nunset label 1\nunset logscale\nset yrange [*:*]\nset terminal pngcairo size 1200,800 font 'Sans,11'\n";
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Linear interpolation of X in a trajectory sorted by time; NaN outside it.
double X_at(const std::vector<TrajectoryPoint>& trace, double t) {
  if (trace.empty() || t < trace.front().t_s || t > trace.back().t_s) return kNaN;
  const auto hi =
      std::lower_bound(trace.begin(), trace.end(), t, [](const TrajectoryPoint& p, double x) { return p.t_s < x; });
  if (hi == trace.begin()) return hi->X_m;
  const auto lo = hi - 1;
  const double f = hi->t_s > lo->t_s ? (t - lo->t_s) / (hi->t_s - lo->t_s) : 0.0;
  return lo->X_m + f * (hi->X_m - lo->X_m);
}

// The response figure of one design and scenario: X (with the set-point for the task), X minus
// the continuous loop's X, and u on an axis scaled after the first 0.25 s (the t = 0 kick of
// the offset would flatten everything else), with the motor limits of u_theta at hover.
void response_figure(const Comparison& c, const qball::Parameters& vehicle, const fs::path& dir, const std::string& d,
                     bool task, std::string& script) {
  constexpr double kSkip_s = 0.25;
  const std::string stem = fmt::format("{}_{}", task ? "task" : "response", d);
  const fs::path file = dir / (stem + ".dat");
  auto out = open(file);
  std::vector<Series> series;
  std::vector<std::pair<double, const MethodResult*>> ends;
  const std::vector<TrajectoryPoint>* continuous = nullptr;
  for (const auto& r : c.results)
    if (r.design == d && r.method == CompareMethod::kContinuous)
      continuous = task ? &r.rates[0].response_task : &r.rates[0].response;
  double u_all = 0.0;
  std::vector<double> u_late, X_max;  // per series: max |u| after kSkip_s, max |X|
  for (const auto& r : c.results) {
    const RateResult& x = at_lab(c, r);
    const auto& trace = task ? x.response_task : x.response;
    const auto& metrics = task ? x.simulation_task : x.simulation;
    if (r.design != d || trace.empty()) continue;
    u_late.push_back(0.0);
    X_max.push_back(0.0);
    for (const auto& p : trace) {
      const double diff = continuous ? p.X_m - X_at(*continuous, p.t_s) : kNaN;
      out << fmt::format("{:.6g} {:.8g} {} {:.8g} {:.8g}\n", p.t_s, p.X_m, dat(diff), p.u, p.X_ref_m);
      u_all = std::max(u_all, std::abs(p.u));
      if (p.t_s >= kSkip_s) u_late.back() = std::max(u_late.back(), std::abs(p.u));
      X_max.back() = std::max({X_max.back(), std::abs(p.X_m), std::abs(p.X_ref_m)});
    }
    out << "\n\n";
    std::string title = r.method == CompareMethod::kContinuous
                            ? "continuous"
                            : fmt::format("{} at {:g} Hz", to_string(r.method), c.options.lab_rate_hz);
    if (metrics && metrics->diverged) {
      title += fmt::format(" DIVERGED at {:.3g} s", metrics->diverged_at_s.value_or(metrics->simulated_s));
      ends.emplace_back(trace.back().t_s, &r);
    }
    series.push_back({title, colour(r.method)});
  }
  if (series.empty()) return;
  // The last point of each diverged trace, marked with a cross in the method's colour.
  for (const auto& [t, r] : ends) {
    const auto& trace = task ? at_lab(c, *r).response_task : at_lab(c, *r).response;
    out << fmt::format("{:.6g} {:.8g} {} {:.8g} {}\n", t, trace.back().X_m, "nan", trace.back().u,
                       method_colour(r->method));
  }
  out << "nan nan nan nan 0\n";
  const DesignSummary* s = summary_of(c, d);
  const bool linear = s && s->simulated_plant == SimulatedPlant::kLinear;
  const double lo = vehicle.pwm_min() - vehicle.hover_command();
  const double hi = vehicle.pwm_max() - vehicle.hover_command();
  // Axes from the median series, so that one run-away trace (marked, titled) does not flatten
  // the others.
  const double u_max = 1.15 * std::max({median(u_late), linear ? 0.0 : 1.1 * std::max(-lo, hi), 1e-12});
  const double X_lim = 1.2 * std::max(median(X_max), 1e-12);
  const std::string marks =
      ends.empty()
          ? ""
          : fmt::format(
                ", \\\n  '{}' index {} using 1:{{}}:5 with points pt 2 ps 3 lw 3 lc rgb variable title 'diverged: run stopped'",
                file.filename().string(), series.size());
  const std::string limits =
      linear
          ? ""
          : fmt::format(
                ", \\\n  {} with lines dt 3 lw 1.5 lc 'black' title 'motor limit (u_theta at hover)' noenhanced, {} with lines dt 3 lw 1.5 lc 'black' notitle",
                hi, lo);
  script += fmt::format(
      "set output '{0}.png'\nset multiplot layout 3,1 title '{1}: {2}, each method at {3:g} Hz and the continuous "
      "loop' noenhanced\nunset title\nset xlabel 't [s]'\nset yrange [{17}:{18}]\nset ylabel '{4}' noenhanced\n"
      "plot {5}{6}{7}\nset yrange [*:*]\n"
      "set ylabel '{4} minus continuous' noenhanced\nplot {8}\n"
      "set ylabel '{9}' noenhanced\nset yrange [{10}:{11}]\nset title 'u axis scaled to t >= {12} s; the largest |u| is {13:.3g}' noenhanced\n"
      "plot {14}{15}{16}\nset yrange [*:*]\nunset title\nunset multiplot\n",
      stem, d,
      task     ? "the waypoint task (X set-points of the square, ramps)"
      : linear ? "linear plant from x0"
               : "nonlinear QBall-X4 from X = 0.5 m",
      c.options.lab_rate_hz, linear ? "x_1" : "X [m]", plot_list(file, series, "1:2", "lines lw 2"),
      task ? fmt::format(", \\\n  '{}' index 0 using 1:5 with lines dt 2 lw 1 lc 'gray' title 'set-point'",
                         file.filename().string())
           : "",
      fmt::format(fmt::runtime(marks), 2), plot_list(file, series, "1:3", "lines lw 2"),
      linear ? "u_1" : "u_theta [PWM] (commanded)", -u_max, u_max, kSkip_s, u_all,
      plot_list(file, series, "1:4", "steps lw 1.5"), limits, fmt::format(fmt::runtime(marks), 4), -X_lim, X_lim);
}

// The window of the pole map near z = 1: the lab-rate poles with Re z > 0.5 (the slow ones,
// which decide the response) and z = 1 itself, squared, with a margin.
struct Window {
  double x0, x1, y0, y1;
  bool contains(std::complex<double> z) const {
    return z.real() >= x0 && z.real() <= x1 && z.imag() >= y0 && z.imag() <= y1;
  }
};

Window zoom_near_one(const std::vector<std::complex<double>>& poles) {
  double xmin = 1.0, xmax = 1.0, ymax = 0.0;
  for (const auto& z : poles) {
    if (z.real() <= 0.5 || std::abs(z) > 2.0) continue;
    xmin = std::min(xmin, z.real());
    xmax = std::max(xmax, z.real());
    ymax = std::max(ymax, std::abs(z.imag()));
  }
  const double span = std::max({xmax - xmin, 2.0 * ymax, 1e-3}) * 1.2;
  const double xc = 0.5 * (xmin + xmax);
  return {xc - span / 2, xc + span / 2, -span / 2, span / 2};
}

void poles_figure(const Comparison& c, const fs::path& dir, const std::string& d, std::string& script) {
  const double slowest = *std::min_element(c.options.rates_hz.begin(), c.options.rates_hz.end());
  const fs::path file = dir / fmt::format("poles_{}.dat", d);
  auto out = open(file);
  std::vector<Series> lab, slow;
  std::vector<std::complex<double>> lab_poles;
  double extent = 1.1;
  for (double rate : {c.options.lab_rate_hz, slowest}) {
    const std::size_t idx = rate_index(c, rate);
    for (const auto& r : c.results) {
      if (r.design != d || r.method == CompareMethod::kContinuous || r.skipped) continue;
      for (const auto& p : r.rates[idx].poles) {
        out << fmt::format("{:.10g} {:.10g}\n", p.real(), p.imag());
        extent = std::max(extent, 1.05 * std::abs(p));
        if (rate == c.options.lab_rate_hz) lab_poles.push_back(p);
      }
      out << "nan nan\n\n\n";
      (rate == c.options.lab_rate_hz ? lab : slow)
          .push_back({fmt::format("{} at {:g} Hz", to_string(r.method), rate), colour(r.method)});
    }
    if (rate == slowest) break;
  }
  if (lab.empty()) return;
  const Window w = zoom_near_one(lab_poles);
  const auto outside = std::count_if(lab_poles.begin(), lab_poles.end(), [&](auto z) { return !w.contains(z); });
  std::vector<std::string> near, whole;
  for (std::size_t i = 0; i < lab.size(); ++i)
    near.push_back(fmt::format("'{}' index {} using 1:2 with points pt 7 ps 1.4 {} title '{}'",
                               file.filename().string(), i, lab[i].style, lab[i].title));
  whole = near;
  for (std::size_t i = 0; i < slow.size(); ++i)
    whole.push_back(fmt::format("'{}' index {} using 1:2 with points pt 6 ps 1 lw 1.5 {} title '{}'",
                                file.filename().string(), lab.size() + i, slow[i].style, slow[i].title));
  // The main window holds the lab rate near z = 1; the inset, below the key, the whole
  // plane with the slowest rate too, and the main window as a red box.
  script += fmt::format(
      "set output 'poles_{0}.png'\nset multiplot\nset size 0.74,1\nset origin 0,0\nset key at screen 0.99,0.97 right top\n"
      "set title '{0}: closed-loop poles at {1:g} Hz near z = 1 ({2} of {3} outside this window)' noenhanced\n"
      "set size ratio -1\nset xlabel 'Re z'\nset ylabel 'Im z'\n"
      "set xrange [{5}:{6}]\nset yrange [{7}:{8}]\nset parametric\nset trange [0:2*pi]\nset samples 2000\n"
      "plot cos(t),sin(t) with lines lc 'black' title 'unit circle', \\\n  {9}\n"
      "set origin 0.72,0.0\nset size 0.28,0.52\nunset key\nset title 'whole z-plane ({1:g} Hz filled, {4:g} Hz open)' "
      "noenhanced font ',9'\nunset xlabel\nunset ylabel\n"
      "set xrange [{10}:{11}]\nset yrange [{10}:{11}]\nset object 1 rect from {5},{7} to {6},{8} fs empty border lc 'red' front\n"
      "plot cos(t),sin(t) with lines lc 'black' notitle, \\\n  {12}\nunset object 1\nunset parametric\n"
      "unset multiplot\nset size noratio\nset size 1,1\nset origin 0,0\nset key outside right\nset xrange [*:*]\n"
      "set yrange [*:*]\nset samples 100\nset title font ''\n",
      d, c.options.lab_rate_hz, outside, lab_poles.size(), slowest, w.x0, w.x1, w.y0, w.y1,
      fmt::format("{}", fmt::join(near, ", \\\n  ")), -extent, extent, fmt::format("{}", fmt::join(whole, ", \\\n  ")));
}

// Over the rates: cost ratio, 1 - spectral radius (log: 0.99 and 0.9999 are two decades
// apart), the H2 norm over the continuous optimum.
void sweep_figures(const Comparison& c, const fs::path& dir, std::string& script) {
  const fs::path file = dir / "sweep.dat";
  auto out = open(file);
  std::vector<Series> series;
  double floor = 1.0;
  for (const auto& r : c.results)
    for (const auto& x : r.rates)
      if (x.stable && x.spectral_radius && *x.spectral_radius < 1.0) floor = std::min(floor, 1.0 - *x.spectral_radius);
  floor /= 3.0;
  std::vector<std::string> colours;
  std::vector<std::size_t> h2_series;  // the series of designs with a noise model
  for (const auto& r : c.results) {
    if (r.method == CompareMethod::kContinuous || r.skipped) continue;
    const DesignSummary* s = summary_of(c, r.design);
    for (const auto& x : r.rates) {
      const double rho = x.spectral_radius.value_or(kNaN);
      const double h2 = s && s->continuous_h2 && x.stable && x.h2_norm ? *x.h2_norm / *s->continuous_h2 : kNaN;
      out << fmt::format("{:.8g} {} {} {} {}\n", 1.0 / x.Ts_s, x.stable ? dat(x.cost_ratio.value_or(kNaN)) : "nan",
                         rho < 1.0 ? dat(1.0 - rho) : "nan", std::isfinite(rho) && rho >= 1.0 ? dat(floor) : "nan",
                         dat(h2));
    }
    out << "\n\n";
    if (s && s->continuous_h2) h2_series.push_back(series.size());
    series.push_back({fmt::format("{}-{}", r.design, to_string(r.method)),
                      fmt::format("{} {}", colour(r.method), design_style(r.design))});
    colours.push_back(colour(r.method));
  }
  if (series.empty()) return;
  const std::string lab = lab_rate_marker(c.options.lab_rate_hz);
  script += fmt::format(
      "set output 'cost_ratio.png'\nset logscale x\nunset logscale y\nset xlabel 'sample rate [Hz]'\n{}"
      "set ylabel 'J sampled / J continuous'\nset title 'Exact sampled-data cost from x0 over the continuous "
      "design''s cost (unstable: not drawn; lqr solid, h2 dashed)'\nplot {}\n",
      lab, plot_list(file, series, "1:2", "linespoints lw 2"));
  std::string marks;
  for (std::size_t i = 0; i < series.size(); ++i)
    marks += fmt::format(", \\\n  '{}' index {} using 1:4 with points pt 2 ps 2 lw 2 {} notitle",
                         file.filename().string(), i, colours[i]);
  script += fmt::format(
      "set output 'spectral_radius.png'\nset logscale y\nset format y '%.0e'\nset ylabel '1 - max |z| (log; 1e-2: "
      "radius 0.99, 1e-4: 0.9999)'\nset title 'Distance of the slowest sampled-loop pole from the unit circle "
      "(crosses at the bottom: unstable, radius >= 1)'\nplot {}{}\nset format y '%g'\nunset logscale y\n",
      plot_list(file, series, "1:3", "linespoints lw 2"), marks);
  if (!h2_series.empty()) {
    std::vector<std::string> parts;
    for (std::size_t i : h2_series)
      parts.push_back(fmt::format("'{}' index {} using 1:5 with linespoints lw 2 {} title '{}'",
                                  file.filename().string(), i, series[i].style, series[i].title));
    script += fmt::format(
        "set output 'h2_norm.png'\nset ylabel 'H2 sampled / H2 continuous'\nset title 'Hybrid H2 norm of the "
        "sampled loop over the continuous optimum (unstable: not drawn)'\nplot {}\n",
        fmt::join(parts, ", \\\n  "));
  }
  script += "unset logscale\nunset arrow 1\nunset label 1\n";
  script += robustness_figure(c, dir, series);
}

enum class Flight { kFlies, kSaturates, kEnvelope, kDiverged, kUnstable, kNone };

Flight flight_of(const Comparison& c, const RateResult& x, bool task) {
  const auto& m = task ? x.simulation_task : x.simulation;
  if (!x.stable && x.Ts_s > 0) return Flight::kUnstable;
  if (!m) return Flight::kNone;
  if (m->diverged) return Flight::kDiverged;
  if (m->max_tilt_rad && *m->max_tilt_rad > c.options.max_tilt_rad) return Flight::kEnvelope;
  if (m->saturated_s && m->simulated_s > 0 && *m->saturated_s / m->simulated_s > c.options.max_saturated_fraction)
    return Flight::kSaturates;
  return Flight::kFlies;
}

// Where each method flies: method against rate, the outcome as the marker, for the initial
// offset and the waypoint task (the QBall-X4 designs).
void flight_figure(const Comparison& c, const fs::path& dir, const std::string& d, std::string& script) {
  const DesignSummary* s = summary_of(c, d);
  if (!s || s->simulated_plant != SimulatedPlant::kVehicle) return;
  std::vector<const MethodResult*> rows;
  for (const auto& r : c.results)
    if (r.design == d && r.method != CompareMethod::kContinuous) rows.push_back(&r);
  const fs::path file = dir / fmt::format("flight_{}.dat", d);
  auto out = open(file);
  constexpr int kClasses = 5;
  for (bool task : {false, true})
    for (int k = 0; k < kClasses; ++k) {
      for (std::size_t i = 0; i < rows.size(); ++i)
        for (const auto& x : rows[i]->rates)
          if (static_cast<int>(flight_of(c, x, task)) == k)
            out << fmt::format("{:.8g} {} {}\n", 1.0 / x.Ts_s, i + 1, method_colour(rows[i]->method));
      out << "nan nan 0\n\n\n";
    }
  std::vector<std::string> tics;
  for (std::size_t i = 0; i < rows.size(); ++i)
    tics.push_back(fmt::format("'{}' {}", to_string(rows[i]->method), i + 1));
  const char* titles[kClasses] = {"flies", "saturated too long", "leaves the tilt envelope", "diverged", "unstable"};
  const char* styles[kClasses] = {"pt 7 ps 2.2", "pt 9 ps 2.4", "pt 11 ps 2.4", "pt 2 ps 2.6 lw 3", "pt 6 ps 2 lw 2"};
  std::string panels;
  for (int p = 0; p < 2; ++p) {
    std::vector<std::string> parts;
    for (int k = 0; k < kClasses; ++k)
      parts.push_back(fmt::format("'{}' index {} using 1:2:3 with points {} lc rgb variable title '{}'",
                                  file.filename().string(), p * kClasses + k, styles[k], titles[k]));
    panels += fmt::format(
        "set title '{}' noenhanced\nplot {}\n",
        p == 0 ? "initial offset X(0) = 0.5 m" : fmt::format("waypoint task ({:g} s)", c.options.task.duration_s()),
        fmt::join(parts, ", \\\n  "));
  }
  script += fmt::format(
      "set output 'flight_{0}.png'\nset multiplot layout 2,1 title '{0}: where each method flies on the nonlinear "
      "QBall-X4 (marker colour: method; envelope {1:.3g} rad, saturation limit {2:.3g} %)' noenhanced\n"
      "set logscale x\nset xrange [{3}:{4}]\nset yrange [0.5:{5}.5]\nset ytics ({6})\nset xlabel 'sample rate [Hz]'\n"
      "unset ylabel\n{7}{8}unset multiplot\n"
      "unset arrow 1\nunset label 1\nunset logscale\nset xrange [*:*]\nset yrange [*:*]\nset ytics autofreq\nunset title\n",
      d, c.options.max_tilt_rad, 100.0 * c.options.max_saturated_fraction,
      0.8 * *std::min_element(c.options.rates_hz.begin(), c.options.rates_hz.end()),
      1.25 * *std::max_element(c.options.rates_hz.begin(), c.options.rates_hz.end()), rows.size(),
      fmt::join(tics, ", "), lab_rate_marker(c.options.lab_rate_hz), panels);
}

void ts_max_figure(const Comparison& c, const fs::path& dir, std::string& script) {
  auto out = open(dir / "ts_max.dat");
  std::vector<std::string> unbounded;
  int bars = 0;
  for (const auto& r : c.results) {
    if (!is_emulation(r.method) || r.skipped) continue;
    if (r.Ts_max_s) {
      out << fmt::format("\"{}-{}\" {:.8g} {}\n", r.design, to_string(r.method), *r.Ts_max_s, method_colour(r.method));
      ++bars;
    } else {
      unbounded.push_back(
          fmt::format("{}-{}{}", r.design, to_string(r.method), r.Ts_max_unbounded ? " unbounded" : " none"));
    }
  }
  if (bars == 0) return;
  script += fmt::format(
      "set output 'ts_max.png'\nset title 'Largest stable sample period of each emulated design (lab period "
      "{:.4g} s dashed){}' noenhanced\nset xlabel ''\nset ylabel 'Ts_max [s]' noenhanced\nset style fill solid 0.6\n"
      "set boxwidth 0.6\nset yrange [0:*]\nunset key\nplot 'ts_max.dat' using 0:2:3:xtic(1) with boxes lc rgb "
      "variable, '' using 0:2:(sprintf('%.4g s', $2)) with labels offset 0,1, {:.8g} with lines dt 2 lc 'black'\n"
      "set key outside right\nset yrange [*:*]\nset xtics autofreq\n",
      1.0 / c.options.lab_rate_hz, unbounded.empty() ? "" : fmt::format("; {}", fmt::join(unbounded, ", ")),
      1.0 / c.options.lab_rate_hz);
}

void write_figures(const Comparison& c, const qball::Parameters& vehicle, const fs::path& dir) {
  std::string script = "set terminal pngcairo size 1200,800 font 'Sans,11'\nset grid\nset key outside right\n";
  std::set<std::string> designs;
  for (const auto& r : c.results) designs.insert(r.design);
  for (const auto& d : designs) {
    script += "set terminal pngcairo size 1200,1050 font 'Sans,11'\n";
    response_figure(c, vehicle, dir, d, false, script);
    response_figure(c, vehicle, dir, d, true, script);
    script += "set terminal pngcairo size 1200,800 font 'Sans,11'\n";
    flight_figure(c, dir, d, script);
    poles_figure(c, dir, d, script);
  }
  sweep_figures(c, dir, script);
  ts_max_figure(c, dir, script);
  {
    auto out = open(dir / "figures.gp");
    out << script;
  }
  run_gnuplot(dir.string(), "figures.gp", "gnuplot.log");
}

// Margins of each sampled method at the lab rate: delay margin, gain margin and, with
// uncertainty, the parameter draws' stable fraction and percentiles.
void write_margins_table(const Comparison& c, const DesignSummary& s, std::ofstream& out) {
  const bool robust = !c.options.uncertainty.empty(), h2 = s.continuous_h2.has_value();
  const char* what = h2 ? "H2 norm" : "cost";
  out << fmt::format(
      "\nMargins at {:g} Hz (delay margin: extra input delay between hold and plant the loop "
      "survives, capped at {:g} periods; gain margin: factors on the plant input){}:\n\n",
      c.options.lab_rate_hz, c.options.delay_margin.max_delay_samples,
      robust ? fmt::format("; {} parameter draws of {}", c.options.robust_samples, c.options.uncertainty.source) : "");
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

void write_recommendations(const Comparison& c, std::ofstream& out) {
  out << "## Recommendation\n\n";
  for (const auto& rec : c.recommendations) {
    out << fmt::format("- **{}: fly {}** - {}.\n", rec.design, rec.method ? to_string(*rec.method) : "nothing",
                       rec.reason);
    for (const auto& e : rec.excluded)
      out << fmt::format("  - not {} ({}): {}\n", to_string(e.method), e.check, e.reason);
  }
  out << fmt::format(
      "\nA method is recommended only when, at the lab rate, its loop is stable and in the waypoint task it does not "
      "diverge, keeps |theta| <= {:.3g} rad and has a motor at its limit for at most {:.3g} % of the run "
      "(`--max-tilt`, `--max-saturated-fraction`).\n",
      c.options.max_tilt_rad, 100.0 * c.options.max_saturated_fraction);
}

void write_design_table(const Comparison& c, const DesignSummary& s, std::ofstream& out) {
  out << fmt::format("\n## {} design\n\nContinuous cost {:.6g}", s.design, s.continuous_cost);
  if (s.continuous_h2) out << fmt::format(", continuous H2 norm {:.6g}", *s.continuous_h2);
  if (s.prewarp_rad_s) out << fmt::format(", prewarp at the loop gain crossover {:.6g} rad/s", *s.prewarp_rad_s);
  out << fmt::format(
      ".\n\nAt the lab rate ({:g} Hz; the continuous row is the reference){}:\n\n", c.options.lab_rate_hz,
      s.simulated_plant == SimulatedPlant::kNone
          ? ""
          : fmt::format("; simulation of the {}",
                        s.simulated_plant == SimulatedPlant::kVehicle ? s.vehicle : to_string(s.simulated_plant)));
  // The linear plant's first state has the file's units, not metres.
  out << fmt::format(
      "| method | Ts_max [s] | stable | spectral radius | cost | cost ratio | H2 norm | settling [s] | "
      "overshoot [%] | peak abs(u) | inter-sample error {} | offset | saturated [s] | task | task "
      "saturated [s] | task max tilt [rad] |\n",
      s.simulated_plant == SimulatedPlant::kLinear ? "(x_1)" : "[m]");
  out << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::string> notes;
  for (const auto& r : c.results) {
    if (r.design != s.design) continue;
    const RateResult& x = at_lab(c, r);
    const auto& sim = x.simulation;
    const auto& task = x.simulation_task;
    out << fmt::format(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", to_string(r.method),
        r.skipped            ? "skipped"
        : r.Ts_max_unbounded ? "inf"
                             : md(r.Ts_max_s),
        r.skipped  ? "skipped"
        : x.stable ? "yes"
                   : "no",
        md(x.spectral_radius), md(x.cost), md(x.cost_ratio), md(x.h2_norm), sim ? md(sim->settling_time_s) : "-",
        sim ? md(sim->overshoot_percent) : "-", sim ? md(sim->peak_u) : "-", sim ? md(sim->intersample_error_m) : "-",
        outcome(sim), sim ? md(sim->saturated_s) : "-", outcome(task), task ? md(task->saturated_s) : "-",
        task ? md(task->max_tilt_rad) : "-");
    if (!r.note.empty()) notes.push_back(fmt::format("- {}: {}", to_string(r.method), r.note));
  }
  if (!notes.empty()) out << fmt::format("\nNotes:\n\n{}\n", fmt::join(notes, "\n"));
  write_margins_table(c, s, out);
  if (s.simulated_plant == SimulatedPlant::kVehicle)
    out << fmt::format("\n![flight](flight_{0}.png)\n\n![task](task_{0}.png)\n", s.design);
  out << fmt::format("\n![responses](response_{0}.png)\n\n![poles](poles_{0}.png)\n", s.design);
}

void write_markdown(const Comparison& c, const fs::path& dir, const std::string& model_line) {
  auto out = open(dir / "report.md");
  out << fmt::format("# Which discrete controller to fly at {:g} Hz\n\n", c.options.lab_rate_hz);
  out << fmt::format("{}\n\n", model_line);
  out << fmt::format(
      "Rates compared: {} Hz{}. Cost: the exact continuous-time integral of the running cost of the hybrid loop "
      "from x0 (Van Loan over one period, then a discrete Lyapunov sum), divided by the continuous design's cost. "
      "H2 norm: root mean power of z(t) under unit white noise, measurement noise averaged over each period. "
      "Simulations: the initial offset (x0) for {:g} s and the waypoint task of section 5.6 on the X axis ({} "
      "waypoints held {:g} s, {:g} s ramps), commands limited per motor.\n\n",
      fmt::join(c.options.rates_hz, ", "), c.options.computation_delay ? ", with one sample of computation delay" : "",
      c.options.simulation_s, c.options.task.xy.size(), c.options.task.hold_s, c.options.task.ramp_s);
  write_recommendations(c, out);
  for (const auto& s : c.summaries) write_design_table(c, s, out);
  const bool any_h2 = std::any_of(c.summaries.begin(), c.summaries.end(),
                                  [](const DesignSummary& s) { return s.continuous_h2.has_value(); });
  out << "\n## Over the rates\n\n![cost ratio](cost_ratio.png)\n\n![spectral radius](spectral_radius.png)\n\n"
      << (any_h2 ? "![H2 norm over the continuous optimum](h2_norm.png)\n\n" : "")
      << "![Ts_max](ts_max.png)\n\n![robustness](robustness.png)\n\nData: rates.csv, ts_max.csv, poles.csv, "
         "responses.csv.\n";
}

}  // namespace

void write_compare_report(const Comparison& c, const std::string& dir, const std::string& model_line,
                          const qball::Parameters& vehicle) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("compare --out: cannot create {}: {}", dir, ec.message()));
  write_csv(c, dir);
  write_markdown(c, dir, model_line);
  write_figures(c, vehicle, dir);
}

}  // namespace sdtk::cli
