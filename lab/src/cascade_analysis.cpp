// sdtk compare --structure cascade: the analysis (cascade_analysis.h).
#include "sdtk/lab/cascade_analysis.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/error.h"
#include "sdtk/model/qball_x4.h"

namespace sdtk::lab {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kOffset = 0.5;     // m (rad for yaw) on the axis' first state, as compare's x0
constexpr double kBetterBy = 1e-3;  // a less simple pair must be better by more than 0.1 %
// The largest motion-capture delay of the runtime's fault matrix (10, 20, 50, 100 ms late):
// a recommended outer loop must stay stable with it.
constexpr double kRequiredLatency_s = 0.1;

// One axis: its plant (qball_x4.h subsystem), its loops and where they measure (axis states).
struct AxisSpec {
  CascadeAxis axis;
  StateSpace plant;
  std::optional<CascadeLoop> inner, outer;
  std::vector<int> inner_rows, outer_rows;
};

AxisSpec axis_spec(const qball::Parameters& p, CascadeAxis a) {
  switch (a) {
    case CascadeAxis::kX: return {a, qball::x_position(p), CascadeLoop::kPitch, CascadeLoop::kX, {2, 3, 4}, {0}};
    case CascadeAxis::kY: return {a, qball::y_position(p), CascadeLoop::kRoll, CascadeLoop::kY, {2, 3, 4}, {0}};
    case CascadeAxis::kAltitude: return {a, qball::altitude(p), std::nullopt, CascadeLoop::kAltitude, {}, {0}};
    case CascadeAxis::kYaw: return {a, qball::yaw(p), CascadeLoop::kYaw, std::nullopt, {0, 1}, {}};
  }
  throw InputError("cascade: unknown axis");
}

MatrixXd rows_of_identity(int n, const std::vector<int>& rows) {
  MatrixXd C = MatrixXd::Zero(static_cast<Eigen::Index>(rows.size()), n);
  for (std::size_t i = 0; i < rows.size(); ++i) C(static_cast<Eigen::Index>(i), rows[i]) = 1.0;
  return C;
}

// The inner controller of lab/cascade.h reads e = y - [r, 0, ...]; multirate.h's reads
// [y; r]: B [y; r] = B y - B e_1 r.
StateSpace with_reference_input(const StateSpace& k) {
  StateSpace r = k;
  r.B.conservativeResize(Eigen::NoChange, k.inputs() + 1);
  r.B.rightCols(1) = -k.B.col(0);
  r.D.conservativeResize(Eigen::NoChange, k.inputs() + 1);
  r.D.rightCols(1) = -k.D.col(0);
  return r;
}

// The axis cascade with the given inner / outer controllers (discrete, or both continuous).
// Without an inner loop the on-board node passes the outer command through at Ti; without an
// outer loop the outer controller is empty.
MultirateLoop axis_loop(const AxisSpec& s, const StateSpace* inner, const StateSpace* outer, double Ti, double To) {
  const int n = s.plant.states();
  MultirateLoop l;
  l.A = s.plant.A;
  l.B = s.plant.B;
  l.C_inner = rows_of_identity(n, s.inner_rows);
  l.C_outer = rows_of_identity(n, s.outer_rows);
  l.reference = outer ? MatrixXd(MatrixXd::Identity(1, 1)) : MatrixXd(0, 0);
  if (inner) l.inner = outer ? with_reference_input(*inner) : *inner;
  else l.inner = {MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 1), MatrixXd::Zero(1, 0), MatrixXd::Identity(1, 1), Ti};
  l.outer =
      outer ? *outer
            : StateSpace{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 0), To};
  return l;
}

QuadraticCost axis_cost(const AxisSpec& s) {
  const int n = s.plant.states(), m = s.plant.inputs();
  return {MatrixXd::Identity(n, n), MatrixXd::Identity(m, m), MatrixXd::Zero(n, m)};
}

VectorXd axis_x0(const AxisSpec& s) {
  VectorXd x0 = VectorXd::Zero(s.plant.states());
  x0(0) = kOffset;
  return x0;
}

// compare's view of one loop of the design, to build its other discrete controllers.
CompareDesign compare_design(const LoopDesign& l) {
  CompareDesign d;
  d.name = to_string(l.loop);
  d.plant = l.plant;
  d.controller = l.controller;
  d.cost = {l.plant.C1.transpose() * l.plant.C1, l.plant.D12.transpose() * l.plant.D12,
            l.plant.C1.transpose() * l.plant.D12};
  d.x0 = VectorXd::Zero(l.plant.states());
  d.methods = l.controller.states() > 0
                  ? std::vector<CompareMethod>{CompareMethod::kZoh, CompareMethod::kTustin, CompareMethod::kPrewarp,
                                               CompareMethod::kDh2, CompareMethod::kDh2Current}
                  : std::vector<CompareMethod>{CompareMethod::kZoh, CompareMethod::kDlqr, CompareMethod::kLqrd};
  return d;
}

// Each candidate discrete controller of one loop (in order of simplicity), or why it is missing.
struct Candidate {
  CompareMethod method;
  std::optional<StateSpace> controller;
  std::string note;
};

std::vector<Candidate> candidates(const LoopDesign& l) {
  const CompareDesign d = compare_design(l);
  const std::optional<double> prewarp = crossover_frequency(d.plant, d.controller);
  std::vector<Candidate> out;
  for (CompareMethod m : d.methods) {
    Candidate c{m, std::nullopt, ""};
    try {
      c.controller = m == l.method ? l.discrete : discrete_controller_for(d, m, l.Ts_s, prewarp);
    } catch (const Error& e) {
      c.note = e.what();
    }
    out.push_back(std::move(c));
  }
  return out;
}

MultirateLoop pair_loop(const AxisSpec& s, const Candidate* inner, const Candidate* outer, double Ti, double To) {
  return axis_loop(s, inner ? &*inner->controller : nullptr, outer ? &*outer->controller : nullptr, Ti, To);
}

CascadePair evaluate(const AxisSpec& s, const Candidate* inner, const Candidate* outer, double Ti, double To,
                     double continuous_cost) {
  CascadePair p;
  if (inner) p.inner = inner->method;
  if (outer) p.outer = outer->method;
  for (const Candidate* c : {inner, outer})
    if (c && !c->controller) {
      p.note = c->note;
      return p;
    }
  const MultirateLoop loop = pair_loop(s, inner, outer, Ti, To);
  const MultirateLifting lifting = lift_multirate(loop, {}, axis_cost(s));
  p.spectral_radius = spectral_radius(lifting);
  p.stable = p.spectral_radius < 1.0;
  if (p.stable) {
    p.cost = multirate_cost(lifting, axis_x0(s));
    p.cost_ratio = *p.cost / continuous_cost;
  }
  return p;
}

std::string pair_name(const CascadePair& p) {
  return fmt::format("{}+{}", p.inner ? to_string(*p.inner) : "-", p.outer ? to_string(*p.outer) : "-");
}

// The vehicle's loops with a controller per loop (cascade_hybrid.h conventions) and the
// runtime's set-point limits (runtime/flight.h defaults: |theta_ref|, |phi_ref| <= the tilt
// limit, the thrust offset within one hover command), so the vehicle is the one the nodes fly.
std::vector<QballCascadeLoop> vehicle_loops(const qball::Parameters& p, const std::map<CascadeLoop, StateSpace>& k) {
  const double inf = std::numeric_limits<double>::infinity(), tilt = qball::kTiltSetpointLimitRad;
  const auto loop = [&](CascadeLoop l, std::vector<int> measured, bool inner, int input, int set_point, double limit) {
    return QballCascadeLoop{k.at(l), std::move(measured), inner, input, set_point, limit};
  };
  return {loop(CascadeLoop::kPitch, {2, 3, 4}, true, 0, -1, inf),
          loop(CascadeLoop::kRoll, {7, 8, 9}, true, 1, -1, inf),
          loop(CascadeLoop::kYaw, {13, 14}, true, 3, -1, inf),
          loop(CascadeLoop::kX, {0}, false, -1, 2, tilt),
          loop(CascadeLoop::kY, {5}, false, -1, 7, tilt),
          loop(CascadeLoop::kAltitude, {10}, false, 2, -1, p.hover_command())};
}

std::map<CascadeLoop, StateSpace> controllers_of(const CascadeDesign& d) {
  std::map<CascadeLoop, StateSpace> k;
  for (const auto& l : d.loops) k[l.loop] = l.discrete;
  return k;
}

QballCascadeSetup vehicle_setup(const CascadeAnalysisOptions& o, const std::map<CascadeLoop, StateSpace>& k) {
  QballCascadeSetup s;
  s.parameters = o.parameters;
  s.loops = vehicle_loops(o.parameters, k);
  s.Ti_s = 1.0 / o.design.inner_rate_hz;
  s.ratio = static_cast<int>(std::lround(o.design.inner_rate_hz / o.design.outer_rate_hz));
  s.duration_s = o.simulation_s;
  return s;
}

// The QBall-X4 state an axis' offset displaces.
int offset_state(CascadeAxis a) {
  switch (a) {
    case CascadeAxis::kX: return 0;
    case CascadeAxis::kY: return 5;
    case CascadeAxis::kAltitude: return 10;
    case CascadeAxis::kYaw: return 13;
  }
  return 0;
}

// The recommendation rule over the pairs (simplest first), skipping the excluded ones.
const CascadePair* best_pair(const std::vector<CascadePair>& pairs, const std::vector<std::size_t>& order,
                             const std::vector<bool>& excluded) {
  const CascadePair* best = nullptr;
  for (std::size_t i : order) {
    const CascadePair& p = pairs[i];
    if (excluded[i] || !p.stable || !p.cost_ratio) continue;
    if (!best || *p.cost_ratio < *best->cost_ratio * (1.0 - kBetterBy)) best = &p;
  }
  return best;
}

struct AxisWork {
  AxisSpec spec;
  std::vector<Candidate> inner, outer;
  std::vector<const Candidate*> pair_inner, pair_outer;  // per pair
};

// Why a pair that wins the rule is not flown: its delay margins are below what the lab's
// network and computer impose, or it diverges on the nonlinear vehicle from the axis offset
// (the other axes as recommended so far); empty when it is acceptable.
std::string rejection(const CascadeAnalysisOptions& o, const AxisWork& w, std::size_t i, double Ti, double To,
                      const std::map<CascadeLoop, StateSpace>& k, MultirateDelayMargins& margins) {
  margins = multirate_delay_margins(pair_loop(w.spec, w.pair_inner[i], w.pair_outer[i], Ti, To), o.margin_search);
  const auto below = [](const LoopDelayMargin& m, double required) {
    return !m.unbounded && (!m.delay_s || *m.delay_s < required);
  };
  if (w.spec.inner && below(margins.inner, Ti)) return "inner delay margin below one inner period";
  if (w.spec.outer && below(margins.outer, kRequiredLatency_s))
    return fmt::format("motion-capture delay margin below {:g} ms", 1e3 * kRequiredLatency_s);
  if (o.simulate) {
    QballCascadeSetup s = vehicle_setup(o, k);
    s.initial_offset(offset_state(w.spec.axis)) = kOffset;
    if (simulate_qball_cascade(s).diverged) return "diverged on the nonlinear vehicle";
  }
  return "";
}

std::string margin_text(bool has_loop, const LoopDelayMargin& m) {
  if (!has_loop) return "none (no such loop)";
  return m.unbounded ? "beyond the search" : m.delay_s ? fmt::format("{:.2f} ms", 1e3 * *m.delay_s) : "none";
}

// The recommendation: the rule over the pairs; a winner that rejection() refuses is skipped and
// the rule runs again. Returns the index of the recommended pair (none: no pair passes).
// `flown`: the controllers of every loop as flown so far (the per-loop picks, the earlier axes'
// recommendations), the vehicle of the nonlinear check; a recommended pair replaces this axis'.
std::optional<std::size_t> recommend_pair(const CascadeAnalysisOptions& o, const AxisWork& w,
                                          const std::vector<std::size_t>& order, double Ti, double To,
                                          std::map<CascadeLoop, StateSpace>& flown, CascadeAxisResult& r) {
  std::vector<bool> excluded(r.pairs.size(), false);
  std::vector<std::string> rejected;
  std::optional<std::size_t> chosen;
  while (const CascadePair* best = best_pair(r.pairs, order, excluded)) {
    const std::size_t i = static_cast<std::size_t>(best - r.pairs.data());
    std::map<CascadeLoop, StateSpace> k = flown;
    if (w.pair_inner[i]) k[*w.spec.inner] = *w.pair_inner[i]->controller;
    if (w.pair_outer[i]) k[*w.spec.outer] = *w.pair_outer[i]->controller;
    const std::string why = rejection(o, w, i, Ti, To, k, r.recommended_margins);
    if (why.empty()) {
      r.recommended = *best;
      flown = k;
      chosen = i;
      break;
    }
    rejected.push_back(fmt::format("{} ({})", pair_name(*best), why));
    excluded[i] = true;
  }
  const auto ratio = [](const CascadePair& p) {
    return p.cost_ratio ? fmt::format("{:.6g}", *p.cost_ratio) : "unstable";
  };
  const std::string rates = fmt::format("{:g}/{:g} Hz", o.design.inner_rate_hz, o.design.outer_rate_hz);
  if (!chosen)
    r.reason = fmt::format(
        "no pair of methods gives a stable {} cascade at {} that passes the checks; compare's per-loop picks {} "
        "({}) are flown",
        to_string(w.spec.axis), rates, pair_name(r.per_loop), ratio(r.per_loop));
  else
    r.reason = fmt::format(
                   "at {} {} has cost ratio {} on the two-rate loop (spectral radius {:.6g}), flown; compare's "
                   "per-loop picks {} {}",
                   rates, pair_name(r.recommended), ratio(r.recommended), r.recommended.spectral_radius,
                   pair_name(r.per_loop), ratio(r.per_loop)) +
               fmt::format("; its delay margins: {} at the rotors, {} of motion-capture latency",
                           margin_text(w.spec.inner.has_value(), r.recommended_margins.inner),
                           margin_text(w.spec.outer.has_value(), r.recommended_margins.outer));
  if (!rejected.empty()) r.reason += fmt::format("; skipped: {}", fmt::join(rejected, ", "));
  return chosen;
}

CascadeAxisResult analyze_axis(const CascadeDesign& d, const CascadeAnalysisOptions& o, CascadeAxis a,
                               std::map<CascadeLoop, StateSpace>& flown) {
  const double Ti = 1.0 / o.design.inner_rate_hz,
               To = Ti * std::lround(o.design.inner_rate_hz / o.design.outer_rate_hz);
  AxisWork w{axis_spec(o.parameters, a), {}, {}, {}, {}};
  CascadeAxisResult r;
  r.axis = a;
  r.inner_loop = w.spec.inner;
  r.outer_loop = w.spec.outer;
  const LoopDesign* inner = w.spec.inner ? &d.loop(*w.spec.inner) : nullptr;
  const LoopDesign* outer = w.spec.outer ? &d.loop(*w.spec.outer) : nullptr;
  r.continuous_cost = continuous_cascade_cost(
      axis_loop(w.spec, inner ? &inner->controller : nullptr, outer ? &outer->controller : nullptr, 0.0, 0.0),
      axis_cost(w.spec), axis_x0(w.spec));
  if (!std::isfinite(r.continuous_cost))
    throw NumericalError(fmt::format("cascade, {} axis: the continuous cascade is not stable", to_string(a)));
  if (inner) w.inner = candidates(*inner);
  if (outer) w.outer = candidates(*outer);
  const std::size_t ni = std::max<std::size_t>(1, w.inner.size()), no = std::max<std::size_t>(1, w.outer.size());
  std::vector<std::size_t> order;
  std::size_t per_loop = 0;
  for (std::size_t i = 0; i < ni; ++i)
    for (std::size_t j = 0; j < no; ++j) {
      const Candidate* ci = inner ? &w.inner[i] : nullptr;
      const Candidate* co = outer ? &w.outer[j] : nullptr;
      if ((!inner || ci->method == inner->method) && (!outer || co->method == outer->method)) per_loop = order.size();
      r.pairs.push_back(evaluate(w.spec, ci, co, Ti, To, r.continuous_cost));
      w.pair_inner.push_back(ci);
      w.pair_outer.push_back(co);
      order.push_back(order.size());
    }
  r.per_loop = r.pairs[per_loop];
  // Simplest first: by the sum of the two method positions, then the inner one.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t x, std::size_t y) { return x / no + x % no < y / no + y % no; });
  const std::optional<std::size_t> chosen = recommend_pair(o, w, order, Ti, To, flown, r);
  const std::size_t i = chosen.value_or(per_loop);
  r.flown = r.pairs[i];
  const MultirateLoop flown_loop = pair_loop(w.spec, w.pair_inner[i], w.pair_outer[i], Ti, To);
  r.poles = multirate_poles(lift_multirate(flown_loop));
  r.margins = chosen ? r.recommended_margins : multirate_delay_margins(flown_loop, o.margin_search);
  return r;
}

// The per-loop design with each axis' loops switched to its flown pair (controllers `k`); the
// loops' reason becomes the axis' and their spectral radius that of the new controller.
CascadeDesign with_flown_pairs(CascadeDesign d, const std::vector<CascadeAxisResult>& axes,
                               const std::map<CascadeLoop, StateSpace>& k) {
  for (const CascadeAxisResult& r : axes)
    for (const auto& [loop, method] :
         {std::pair{r.inner_loop, r.flown.inner}, std::pair{r.outer_loop, r.flown.outer}}) {
      if (!loop) continue;
      LoopDesign& l = d.loops[static_cast<std::size_t>(*loop)];
      l.method = *method;
      l.discrete = k.at(*loop);
      l.reason = r.reason;
      l.spectral_radius = spectral_radius(sample_loop(l.plant, l.discrete, false));
    }
  return d;
}

CascadeScenario run_scenario(const CascadeAnalysisOptions& o, const std::map<CascadeLoop, StateSpace>& k,
                             const std::string& name, const std::string& methods) {
  QballCascadeSetup s = vehicle_setup(o, k);
  s.record = true;
  if (name == "waypoints") {
    s.waypoints = thesis_waypoints(o.waypoint_hold_s);
    s.duration_s = 5 * o.waypoint_hold_s;
  } else {
    s.initial_offset(0) = kOffset;
  }
  return {name, methods, simulate_qball_cascade(s)};
}

// At each rate pair the flight's design redone (the two-rate recommendation at those rates).
void add_sweep(const CascadeAnalysisOptions& o, CascadeAnalysis& a) {
  for (double fi : o.sweep_inner_hz)
    for (double fo : o.sweep_outer_hz) {
      const double N = fi / fo;
      if (N < 1.0 - 1e-9 || std::abs(N - std::round(N)) > 1e-9 * N) continue;  // To must be a multiple of Ti
      CascadeAnalysisOptions at = o;
      at.design.inner_rate_hz = fi;
      at.design.outer_rate_hz = fo;
      at.sweep = false;
      at.scenarios = false;
      std::optional<CascadeAnalysis> sub;
      std::string note;
      try {
        sub = analyze_cascade(at);
      } catch (const NumericalError& e) {
        note = e.what();
      }
      for (CascadeAxis axis : {CascadeAxis::kX, CascadeAxis::kY, CascadeAxis::kAltitude, CascadeAxis::kYaw}) {
        CascadeSweepPoint p;
        p.inner_hz = fi;
        p.outer_hz = fo;
        p.axis = axis;
        p.note = note;
        if (sub) {
          const CascadeAxisResult& r = sub->axes[static_cast<std::size_t>(axis)];
          p.flown = r.flown;
          p.margins = r.margins;
        }
        a.sweep.push_back(p);
      }
    }
}

void validate(const CascadeAnalysisOptions& o) {
  o.design.validate();
  o.parameters.validate();
  const double N = o.design.inner_rate_hz / o.design.outer_rate_hz;
  if (std::abs(N - std::round(N)) > 1e-9 * N)
    throw RateRatioError(
        fmt::format("cascade: the inner rate {:g} Hz is not an integer multiple of the outer rate "
                    "{:g} Hz (ratio {:.6g}); the two-rate loop needs To = N Ti",
                    o.design.inner_rate_hz, o.design.outer_rate_hz, N));
  if (!(o.simulation_s > 0.0) || !std::isfinite(o.simulation_s))
    throw InputError(fmt::format("cascade: duration {} s must be positive", o.simulation_s));
  if (!(o.waypoint_hold_s > 0.0) || !std::isfinite(o.waypoint_hold_s))
    throw InputError(fmt::format("cascade: waypoint hold {} s must be positive", o.waypoint_hold_s));
  o.margin_search.validate();
}

}  // namespace

CascadeAnalysis analyze_cascade(const CascadeAnalysisOptions& o) {
  validate(o);
  CascadeAnalysis a;
  a.options = o;
  const CascadeDesign per_loop = design_cascade(o.parameters, o.design);
  std::map<CascadeLoop, StateSpace> flown = controllers_of(per_loop);
  for (CascadeAxis axis : {CascadeAxis::kX, CascadeAxis::kY, CascadeAxis::kAltitude, CascadeAxis::kYaw})
    a.axes.push_back(analyze_axis(per_loop, o, axis, flown));
  a.flown = with_flown_pairs(per_loop, a.axes, flown);
  if (o.simulate && o.scenarios)
    for (const char* scenario : {"initial_offset", "waypoints"}) {
      a.scenarios.push_back(run_scenario(o, flown, scenario, "flown"));
      a.scenarios.push_back(run_scenario(o, controllers_of(per_loop), scenario, "per_loop"));
    }
  if (o.sweep) add_sweep(o, a);
  return a;
}

CascadeDesign design_flight_cascade(const qball::Parameters& p, const CascadeOptions& options) {
  CascadeAnalysisOptions o;
  o.design = options;
  o.parameters = p;
  o.sweep = false;
  o.scenarios = false;
  return analyze_cascade(o).flown;
}

}  // namespace sdtk::lab
