#pragma once
// Exact propagation of the first-order lag x' = delta (w - x) through a piecewise-constant
// input w with breakpoints between the sample instants. Templated on the scalar so that
// Ceres can differentiate it (with respect to delta, x0, the delay and step times).
#include <ceres/jet.h>
#include <cmath>

namespace sdtk::identify::detail {

inline double scalar_part(double x) { return x; }
template <typename T, int N>
double scalar_part(const ceres::Jet<T, N>& x) {
  return x.a;
}

/// x_out[k] = x(t[k]) for k = 0..n-1 with x(t[0]) = x0. The input is w_initial until the
/// first breakpoint; breakpoint i (time break_time(i), increasing) switches it to
/// break_value(i). Breakpoints at or before t[0] only set the input.
// Always inlined: it is the whole body of the fit's residuals, and once their functors had
// external linkage (stages::CommandLogResidual, declared in fit_stages.h) GCC 12 no longer
// inlined this instantiation into Ceres' Evaluate: +27 % instructions in the residual, +7 %
// per fit_motor (callgrind, bench_identify; docs/identify.md).
template <typename T, typename BreakTime, typename BreakValue, typename Out>
[[gnu::always_inline]] inline void propagate_lag(const double* t, int n, const T& delta, T x, const T& w_initial,
                                                 int n_breaks, BreakTime&& break_time, BreakValue&& break_value,
                                                 Out&& x_out) {
  using std::exp;
  T w = w_initial;
  int i = 0;
  while (i < n_breaks && scalar_part(break_time(i)) <= t[0]) w = break_value(i++);
  x_out(0, x);
  for (int k = 0; k + 1 < n; ++k) {
    T a(t[k]);
    while (i < n_breaks) {
      const T s = break_time(i);
      if (!(scalar_part(s) < t[k + 1])) break;
      // a zero-length piece keeps the derivative with respect to the breakpoint
      x = w + (x - w) * exp(-delta * (s - a));
      a = s;
      w = break_value(i++);
    }
    x = w + (x - w) * exp(-delta * (t[k + 1] - a));
    x_out(k + 1, x);
  }
}

}  // namespace sdtk::identify::detail
