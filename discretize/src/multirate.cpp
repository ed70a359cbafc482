#include "sdtk/discretize/multirate.h"

#include <boost/numeric/odeint.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>

#include "sdtk/discretize/van_loan.h"
#include "sdtk/synthesis/lyapunov.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSameInstant = 1e-9;  // events closer than this times Ti are simultaneous

MatrixXd symmetric(const MatrixXd& M) { return 0.5 * (M + M.transpose()); }

void require_size(const MatrixXd& M, Eigen::Index rows, Eigen::Index cols, const char* what, const char* name) {
  if (M.rows() != rows || M.cols() != cols)
    throw InputError(fmt::format("{}: {} is {}x{}, expected {}x{}", what, name, M.rows(), M.cols(), rows, cols));
  if (!all_finite(M)) throw InputError(fmt::format("{}: {} has a non-finite entry", what, name));
}

void require_cost(const QuadraticCost& c, int n, int m, const char* what) {
  require_size(c.Q, n, n, what, "Q");
  require_size(c.R, m, m, what, "R");
  if (c.N.size() != 0) require_size(c.N, n, m, what, "N");
}

void require_delays(const LoopDelays& d, const char* what) {
  if (!std::isfinite(d.inner_s) || d.inner_s < 0.0 || !std::isfinite(d.outer_s) || d.outer_s < 0.0)
    throw InputError(
        fmt::format("{}: delays (inner {} s, outer {} s) must be finite and >= 0", what, d.inner_s, d.outer_s));
}

void require_discrete(const MultirateLoop& loop, const char* what) {
  loop.validate(what);
  if (!loop.inner.is_discrete() || !loop.outer.is_discrete())
    throw InputError(fmt::format("{}: both controllers must be discrete (Ts > 0)", what));
  loop.ratio();
}

// A delay as whole periods plus a fraction in [0, T); within 1e-9 of a whole number of
// periods it is that number (as zoh_with_input_delay does).
struct DelaySplit {
  int whole = 0;
  double fraction_s = 0.0;
  bool none() const { return whole == 0 && fraction_s == 0.0; }
};

DelaySplit split(double delay_s, double T) {
  double periods = delay_s / T;
  if (std::abs(periods - std::round(periods)) <= 1e-9 * std::max(1.0, periods)) periods = std::round(periods);
  const int whole = static_cast<int>(std::floor(periods));
  return {whole, (periods - whole) * T};
}

// Offsets of the blocks of the working state; the lifted state keeps the live ones.
struct Layout {
  int n, m, ni, no, nv, nyi, nyo;
  int x, xi, xo, v, u, uq, yq, size;
  int uq_capacity, yq_capacity;  // blocks
  int uq_live, yq_live;          // blocks outstanding at a period start
  bool u_live;                   // the held input is read before it is written
};

Layout layout(const MultirateLoop& loop, const DelaySplit& di, const DelaySplit& d_o) {
  Layout l{};
  l.n = loop.states();
  l.m = loop.inputs();
  l.ni = loop.inner.states();
  l.no = loop.outer.states();
  l.nv = loop.outer.outputs();
  l.nyi = static_cast<int>(loop.C_inner.rows());
  l.nyo = static_cast<int>(loop.C_outer.rows());
  // Inner inputs: u[k] applied at k Ti + d; at a period start u[-1..-whole] are pending.
  l.uq_live = di.none() ? 0 : di.whole;
  l.uq_capacity = di.none() ? 0 : di.whole + (di.fraction_s > 0.0 ? 1 : 0);
  l.u_live = di.fraction_s > 0.0;
  // Outer samples: the one used at j To was taken at j To - d.
  l.yq_live = d_o.none() ? 0 : d_o.whole + (d_o.fraction_s > 0.0 ? 1 : 0);
  l.yq_capacity = l.yq_live;
  l.x = 0;
  l.xi = l.x + l.n;
  l.xo = l.xi + l.ni;
  l.v = l.xo + l.no;
  l.u = l.v + l.nv;
  l.uq = l.u + l.m;
  l.yq = l.uq + l.uq_capacity * l.m;
  l.size = l.yq + l.yq_capacity * l.nyo;
  return l;
}

// What happens at an instant, in the order it happens when several coincide: the delayed
// input reaches the plant, the outer controller steps (its set-point is then fresh for the
// inner one), the outer measurement is taken, the inner controller steps.
enum class Event { kInputArrives, kOuterStep, kOuterMeasurement, kInnerStep };

// Builds T, the map from the working state at a period start to the state at the current
// instant, event by event, and the period's cost as a quadratic form in the start state.
class Lifter {
 public:
  Lifter(const MultirateLoop& loop, const Layout& l, const QuadraticCost& cost)
      : loop_(loop),
        l_(l),
        cost_weights_(cost),
        T_(MatrixXd::Identity(l.size, l.size)),
        cost_(MatrixXd::Zero(l.size, l.size)),
        uq_count_(l.uq_live),
        yq_count_(l.yq_live) {}

  void apply(Event e) {
    switch (e) {
      case Event::kInputArrives: pop(l_.uq, l_.m, uq_count_, l_.u); break;
      case Event::kOuterStep: outer_step(); break;
      case Event::kOuterMeasurement: push(l_.yq, l_.nyo, yq_count_, loop_.C_outer * rows(l_.x, l_.n)); break;
      case Event::kInnerStep: inner_step(); break;
    }
  }

  // The plant over h s with the held input: x <- Ad x + Bd u, and the cost of the interval.
  void flow(double h) {
    if (!(h > 0.0)) return;
    const SampledCost& c = exponentials(h);
    MatrixXd Z(l_.n + l_.m, l_.size);
    Z << rows(l_.x, l_.n), rows(l_.u, l_.m);
    MatrixXd Wd(l_.n + l_.m, l_.n + l_.m);
    Wd << c.Qd, c.Nd, c.Nd.transpose(), c.Rd;
    cost_ += Z.transpose() * Wd * Z;
    rows(l_.x, l_.n) = c.Ad * Z.topRows(l_.n) + c.Bd * Z.bottomRows(l_.m);
  }

  // Phi and the cost on the live blocks (the others are written before they are read).
  MultirateLifting finish(const std::vector<int>& live) const {
    MultirateLifting r;
    const auto k = static_cast<Eigen::Index>(live.size());
    r.Phi.resize(k, k);
    r.cost.resize(k, k);
    for (Eigen::Index i = 0; i < k; ++i)
      for (Eigen::Index j = 0; j < k; ++j) {
        r.Phi(i, j) = T_(live[i], live[j]);
        r.cost(i, j) = cost_(live[i], live[j]);
      }
    r.cost = symmetric(r.cost);
    return r;
  }

 private:
  Eigen::Block<MatrixXd> rows(int offset, int count) { return T_.middleRows(offset, count); }

  void inner_step() {
    const int nr = static_cast<int>(loop_.reference.rows());
    MatrixXd in(l_.nyi + nr, l_.size);
    in << loop_.C_inner * rows(l_.x, l_.n), loop_.reference * rows(l_.v, l_.nv);
    const MatrixXd u_new = loop_.inner.C * rows(l_.xi, l_.ni) + loop_.inner.D * in;
    const MatrixXd xi_next = loop_.inner.A * rows(l_.xi, l_.ni) + loop_.inner.B * in;
    rows(l_.xi, l_.ni) = xi_next;
    if (l_.uq_capacity == 0) rows(l_.u, l_.m) = u_new;
    else push(l_.uq, l_.m, uq_count_, u_new);
  }

  void outer_step() {
    const MatrixXd y =
        l_.yq_capacity == 0 ? MatrixXd(loop_.C_outer * rows(l_.x, l_.n)) : pop_block(l_.yq, l_.nyo, yq_count_);
    const MatrixXd v = loop_.outer.C * rows(l_.xo, l_.no) + loop_.outer.D * y;
    const MatrixXd xo_next = loop_.outer.A * rows(l_.xo, l_.no) + loop_.outer.B * y;
    rows(l_.v, l_.nv) = v;
    rows(l_.xo, l_.no) = xo_next;
  }

  // A FIFO of `count` blocks of `width` rows at `offset`, oldest first.
  void push(int offset, int width, int& count, const MatrixXd& value) {
    rows(offset + count * width, width) = value;
    ++count;
  }
  MatrixXd pop_block(int offset, int width, int& count) {
    MatrixXd front = rows(offset, width);
    for (int b = 0; b + 1 < count; ++b) rows(offset + b * width, width) = rows(offset + (b + 1) * width, width);
    rows(offset + (count - 1) * width, width).setZero();
    --count;
    return front;
  }
  void pop(int offset, int width, int& count, int target) { rows(target, width) = pop_block(offset, width, count); }

  const SampledCost& exponentials(double h) {
    for (const auto& [length, c] : cache_)
      if (std::abs(length - h) <= 1e-15 * h) return c;
    cache_.emplace_back(h, van_loan_cost(loop_.A, loop_.B, cost_weights_.Q, cost_weights_.R, cost_weights_.N, h));
    return cache_.back().second;
  }

  const MultirateLoop& loop_;
  const Layout& l_;
  const QuadraticCost& cost_weights_;
  MatrixXd T_, cost_;
  int uq_count_, yq_count_;
  std::deque<std::pair<double, SampledCost>> cache_;  // deque: references stay valid
};

// The events of one outer period [0, To), sorted by time and then by Event order.
std::vector<std::pair<double, Event>> period_events(int N, double Ti, const DelaySplit& di, const DelaySplit& d_o) {
  std::vector<std::pair<double, Event>> events;
  const double To = N * Ti;
  events.emplace_back(0.0, Event::kOuterStep);
  if (!d_o.none()) events.emplace_back(d_o.fraction_s > 0.0 ? To - d_o.fraction_s : 0.0, Event::kOuterMeasurement);
  for (int k = 0; k < N; ++k) {
    events.emplace_back(k * Ti, Event::kInnerStep);
    if (!di.none()) events.emplace_back(k * Ti + di.fraction_s, Event::kInputArrives);
  }
  // Snap instants that coincide up to rounding (To - fraction on an inner instant, ...).
  for (auto& [t, e] : events) {
    const double nearest = std::round(t / Ti) * Ti;
    if (std::abs(t - nearest) <= kSameInstant * Ti) t = nearest;
  }
  std::sort(events.begin(), events.end(), [](const auto& a, const auto& b) {
    return a.first < b.first || (a.first == b.first && a.second < b.second);
  });
  return events;
}

std::vector<int> live_blocks(const Layout& l) {
  std::vector<int> live;
  const auto add = [&](int offset, int count) {
    for (int i = 0; i < count; ++i) live.push_back(offset + i);
  };
  add(l.x, l.n);
  add(l.xi, l.ni);
  add(l.xo, l.no);
  if (l.u_live) add(l.u, l.m);
  add(l.uq, l.uq_live * l.m);
  add(l.yq, l.yq_live * l.nyo);
  return live;
}

}  // namespace

void MultirateLoop::validate(const char* what) const {
  const auto n = A.rows(), m = B.cols();
  require_size(A, n, n, what, "A");
  require_size(B, n, m, what, "B");
  require_size(C_inner, C_inner.rows(), n, what, "C_inner");
  require_size(C_outer, C_outer.rows(), n, what, "C_outer");
  inner.validate(fmt::format("{}: inner controller", what));
  outer.validate(fmt::format("{}: outer controller", what));
  require_size(reference, reference.rows(), outer.outputs(), what, "reference (M)");
  if (inner.inputs() != C_inner.rows() + reference.rows() || inner.outputs() != m)
    throw InputError(
        fmt::format("{}: the inner controller has {} inputs and {} outputs; expected {} (C_inner rows) + "
                    "{} (M rows) and {} (plant inputs)",
                    what, inner.inputs(), inner.outputs(), C_inner.rows(), reference.rows(), m));
  if (outer.inputs() != C_outer.rows())
    throw InputError(fmt::format("{}: the outer controller has {} inputs; C_outer has {} rows", what, outer.inputs(),
                                 C_outer.rows()));
}

int MultirateLoop::ratio() const {
  const double Ti = inner.Ts, To = outer.Ts;
  if (!(Ti > 0.0) || !(To > 0.0) || !std::isfinite(Ti) || !std::isfinite(To))
    throw RateRatioError(fmt::format("multirate loop: periods Ti = {} s, To = {} s must be positive", Ti, To));
  const double N = To / Ti;
  if (N < 1.0 - 1e-9 || std::abs(N - std::round(N)) > 1e-9 * N)
    throw RateRatioError(
        fmt::format("multirate loop: the outer period {} s is not an integer multiple of the inner "
                    "period {} s (ratio {:.9g}); the lifting needs To = N Ti",
                    To, Ti, N));
  return static_cast<int>(std::round(N));
}

MultirateLifting lift_multirate(const MultirateLoop& loop, const LoopDelays& delays,
                                const std::optional<QuadraticCost>& cost) {
  const char* what = "lift_multirate";
  require_discrete(loop, what);
  require_delays(delays, what);
  const int N = loop.ratio(), n = loop.states(), m = loop.inputs();
  const double Ti = loop.inner.Ts, To = N * Ti;
  const QuadraticCost weights =
      cost ? *cost : QuadraticCost{MatrixXd::Zero(n, n), MatrixXd::Zero(m, m), MatrixXd::Zero(n, m)};
  require_cost(weights, n, m, what);
  const DelaySplit di = split(delays.inner_s, Ti), d_o = split(delays.outer_s, To);
  const Layout l = layout(loop, di, d_o);
  Lifter lifter(loop, l, weights);
  double t = 0.0;
  for (const auto& [at, event] : period_events(N, Ti, di, d_o)) {
    lifter.flow(at - t);
    t = std::max(t, at);
    lifter.apply(event);
  }
  lifter.flow(To - t);
  MultirateLifting r = lifter.finish(live_blocks(l));
  r.Ti_s = Ti;
  r.To_s = To;
  r.ratio = N;
  r.plant_states = n;
  return r;
}

Eigen::VectorXcd multirate_poles(const MultirateLifting& lifting) { return lifting.Phi.eigenvalues(); }

double spectral_radius(const MultirateLifting& lifting) {
  return lifting.Phi.size() == 0 ? 0.0 : multirate_poles(lifting).cwiseAbs().maxCoeff();
}

namespace {
VectorXd initial_lifted_state(const MultirateLifting& lifting, const Eigen::Ref<const VectorXd>& x0) {
  if (x0.size() != lifting.plant_states)
    throw InputError(
        fmt::format("multirate_cost: x0 has {} entries, the plant {} states", x0.size(), lifting.plant_states));
  VectorXd s = VectorXd::Zero(lifting.lifted_states());
  s.head(lifting.plant_states) = x0;
  return s;
}
}  // namespace

double multirate_cost(const MultirateLifting& lifting, const Eigen::Ref<const VectorXd>& x0) {
  const VectorXd s = initial_lifted_state(lifting, x0);
  if (spectral_radius(lifting) >= 1.0) return kInf;
  const MatrixXd P = discrete_lyapunov(lifting.Phi.transpose(), lifting.cost);
  return s.dot(P * s);
}

double multirate_cost(const MultirateLifting& lifting, const Eigen::Ref<const VectorXd>& x0, long periods) {
  VectorXd s = initial_lifted_state(lifting, x0);
  double J = 0.0;
  for (long j = 0; j < periods; ++j) {
    J += s.dot(lifting.cost * s);
    s = lifting.Phi * s;
  }
  return J;
}

double continuous_cascade_cost(const MultirateLoop& loop, const QuadraticCost& cost,
                               const Eigen::Ref<const VectorXd>& x0) {
  const char* what = "continuous_cascade_cost";
  loop.validate(what);
  if (loop.inner.is_discrete() || loop.outer.is_discrete())
    throw InputError(fmt::format("{}: both controllers must be continuous (Ts = 0)", what));
  const int n = loop.states(), m = loop.inputs(), ni = loop.inner.states(), no = loop.outer.states();
  require_cost(cost, n, m, what);
  if (x0.size() != n) throw InputError(fmt::format("{}: x0 has {} entries, the plant {} states", what, x0.size(), n));
  const int S = n + ni + no, nyi = static_cast<int>(loop.C_inner.rows()), nr = static_cast<int>(loop.reference.rows());
  // v, the inner controller's input and u as rows over s = [x; xi; xo].
  MatrixXd V = MatrixXd::Zero(loop.outer.outputs(), S), In = MatrixXd::Zero(nyi + nr, S), U;
  V.leftCols(n) = loop.outer.D * loop.C_outer;
  V.rightCols(no) = loop.outer.C;
  In.topLeftCorner(nyi, n) = loop.C_inner;
  In.bottomRows(nr) = loop.reference * V;
  U = loop.inner.D * In;
  U.middleCols(n, ni) += loop.inner.C;
  MatrixXd Acl = MatrixXd::Zero(S, S);
  Acl.topRows(n) = loop.B * U;
  Acl.topLeftCorner(n, n) += loop.A;
  Acl.middleRows(n, ni) = loop.inner.B * In;
  Acl.block(n, n, ni, ni) += loop.inner.A;
  Acl.bottomLeftCorner(no, n) = loop.outer.B * loop.C_outer;
  Acl.bottomRightCorner(no, no) += loop.outer.A;
  if (S > 0 && Acl.eigenvalues().real().maxCoeff() >= 0.0) return kInf;
  MatrixXd Tz(n + m, S), W(n + m, n + m);
  Tz << MatrixXd::Identity(n, S), U;
  const MatrixXd N = cost.N.size() != 0 ? cost.N : MatrixXd::Zero(n, m);
  W << cost.Q, N, N.transpose(), cost.R;
  const MatrixXd P = lyapunov(Acl.transpose(), symmetric(Tz.transpose() * symmetric(W) * Tz));
  VectorXd s = VectorXd::Zero(S);
  s.head(n) = x0;
  return s.dot(P * s);
}

void DelayMarginSearch::validate() const {
  if (steps_per_period < 1) throw InputError("delay margin search: steps_per_period must be >= 1");
  if (linear_periods < 1) throw InputError("delay margin search: linear_periods must be >= 1");
  if (!(geometric_ratio > 1.0) || !std::isfinite(geometric_ratio))
    throw InputError("delay margin search: geometric_ratio must be > 1");
  if (!(max_delay_s > 0.0) || !std::isfinite(max_delay_s))
    throw InputError("delay margin search: max_delay_s must be positive");
  if (!(absolute_tolerance_s > 0.0)) throw InputError("delay margin search: absolute_tolerance_s must be positive");
}

namespace {

LoopDelayMargin margin_of(const MultirateLoop& loop, bool inner, double period, const DelayMarginSearch& s) {
  const auto stable = [&](double d) {
    const LoopDelays delays = inner ? LoopDelays{d, 0.0} : LoopDelays{0.0, d};
    return spectral_radius(lift_multirate(loop, delays)) < 1.0;
  };
  LoopDelayMargin r;
  if (!stable(0.0)) return r;
  const double step = period / s.steps_per_period;
  double a = 0.0, b = 0.0;
  for (int i = 1;; ++i) {
    b = i <= s.steps_per_period * s.linear_periods ? i * step : a * s.geometric_ratio;
    b = std::min(b, s.max_delay_s);
    if (!stable(b)) break;
    if (b >= s.max_delay_s) {
      r.unbounded = true;
      return r;
    }
    a = b;
  }
  while (b - a > s.absolute_tolerance_s) {
    const double mid = 0.5 * (a + b);
    (stable(mid) ? a : b) = mid;
  }
  r.delay_s = a;
  return r;
}

}  // namespace

MultirateDelayMargins multirate_delay_margins(const MultirateLoop& loop, const DelayMarginSearch& search) {
  require_discrete(loop, "multirate_delay_margins");
  search.validate();
  return {margin_of(loop, true, loop.inner.Ts, search), margin_of(loop, false, loop.ratio() * loop.inner.Ts, search)};
}

MultirateSimulation simulate_multirate_linear(const MultirateLoop& loop, const MultirateSimulationSetup& s) {
  namespace odeint = boost::numeric::odeint;
  const char* what = "simulate_multirate_linear";
  require_discrete(loop, what);
  require_delays(s.delays, what);
  const int n = loop.states(), m = loop.inputs(), N = loop.ratio();
  if (s.x0.size() != n || !all_finite(s.x0) || s.x0.cwiseAbs().maxCoeff() == 0.0)
    throw InputError(fmt::format("{}: x0 must have {} finite entries, not all 0", what, n));
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s))
    throw InputError(fmt::format("{}: duration {} s must be positive", what, s.duration_s));
  if (s.cost) require_cost(*s.cost, n, m, what);
  const double Ti = loop.inner.Ts, To = N * Ti, eps = kSameInstant * Ti;
  const double blowup = 1e6 * s.x0.cwiseAbs().maxCoeff();
  const MatrixXd Q = s.cost ? s.cost->Q : MatrixXd::Zero(n, n), R = s.cost ? s.cost->R : MatrixXd::Zero(m, m);
  const MatrixXd Nc = s.cost && s.cost->N.size() != 0 ? s.cost->N : MatrixXd::Zero(n, m);

  using Vector = std::vector<double>;
  Vector z(n + 1, 0.0);  // [x; accumulated cost]
  for (int i = 0; i < n; ++i) z[i] = s.x0(i);
  VectorXd xi = VectorXd::Zero(loop.inner.states()), xo = VectorXd::Zero(loop.outer.states());
  VectorXd v = VectorXd::Zero(loop.outer.outputs()), u = VectorXd::Zero(m);
  std::deque<std::pair<double, VectorXd>> commands;  // (time it reaches the plant, u)
  std::map<long, VectorXd> samples;                  // outer step j -> y_o taken at j To - delay
  long k = 0, j_measure = static_cast<long>(std::ceil(s.delays.outer_s / To - 1e-9));
  const auto x = [&] { return Eigen::Map<const VectorXd>(z.data(), n); };
  const auto rhs = [&](const Vector& w, Vector& dw, double) {
    const Eigen::Map<const VectorXd> xs(w.data(), n);
    Eigen::Map<VectorXd>(dw.data(), n) = loop.A * xs + loop.B * u;
    dw[n] = xs.dot(Q * xs) + 2.0 * xs.dot(Nc * u) + u.dot(R * u);
  };
  MultirateSimulation result;
  double t = 0.0;
  while (true) {
    const double t_inner = k * Ti, t_measure = j_measure * To - s.delays.outer_s;
    const double t_command = commands.empty() ? kInf : commands.front().first;
    const double t_next = std::min({t_inner, t_measure, t_command});
    if (t_next > s.duration_s) {
      if (s.duration_s > t)
        odeint::integrate_adaptive(
            odeint::make_controlled<odeint::runge_kutta_dopri5<Vector>>(s.absolute_tolerance, s.relative_tolerance),
            rhs, z, t, s.duration_s, std::min(Ti, s.duration_s - t));
      break;
    }
    if (t_next > t + eps) {
      odeint::integrate_adaptive(
          odeint::make_controlled<odeint::runge_kutta_dopri5<Vector>>(s.absolute_tolerance, s.relative_tolerance), rhs,
          z, t, t_next, std::min(Ti, t_next - t));
      t = t_next;
    }
    const double peak = x().cwiseAbs().maxCoeff();
    result.peak_state = std::max(result.peak_state, peak);
    if (!(peak <= blowup)) {
      result.diverged = true;
      break;
    }
    // Everything due now, in the order of the lifting's Event (the order only matters for
    // the outer step before the inner one: the rest reads the continuous x).
    while (!commands.empty() && commands.front().first <= t + eps) {
      u = commands.front().second;
      commands.pop_front();
    }
    if (t_measure <= t + eps) samples[j_measure++] = loop.C_outer * x();
    if (t_inner <= t + eps) {
      if (k % N == 0) {
        const auto found = samples.find(k / N);
        const VectorXd y = found != samples.end() ? found->second : VectorXd::Zero(loop.C_outer.rows());
        if (found != samples.end()) samples.erase(found);
        v = loop.outer.C * xo + loop.outer.D * y;
        xo = loop.outer.A * xo + loop.outer.B * y;
      }
      VectorXd in(loop.inner.inputs());
      in << loop.C_inner * x(), loop.reference * v;
      commands.emplace_back(k * Ti + s.delays.inner_s, loop.inner.C * xi + loop.inner.D * in);
      xi = loop.inner.A * xi + loop.inner.B * in;
      ++k;
    }
  }
  result.cost = z[n];
  result.x_end = x();
  return result;
}

}  // namespace sdtk
