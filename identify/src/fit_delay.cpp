// Stage 4 of fit_motor: the delay's interval across kinks (fit_stages.h).
//
// The output is piecewise smooth in the delay: a command edge that crosses a sample instant
// switches that sample's sensitivity on or off, so the Jacobian at the estimate describes
// the cost only up to the nearest such delay. When the interval reaches past it, each end is
// found on the piecewise-linear model of the residual (the Jacobian recomputed beyond every
// kink it crosses), with the other parameters profiled out (projected away) as in the
// covariance: the end is where the projected residual change |P (r(tau) - r(tau_hat))|
// reaches the length that gives the linearized half-width at the estimate. Without this a
// true delay just past a whole number of samples was covered by 90 % of the 95 % intervals
// (PRBS, 1000 seeds, 10.3 ms at 100 Hz).
#include <ceres/crs_matrix.h>
#include <ceres/problem.h>

#include "fit_internal.h"
#include "sdtk/identify/fit_stages.h"

namespace sdtk::identify::stages {
namespace {

constexpr int kMaxCrossings = 16;

/// The residual's dependence on one log's delay, the other kept parameters projected away.
class DelayProfile {
 public:
  DelayProfile(FitProblem& problem, const Uncertainty& u, const Parameter& d, Eigen::Index q)
      : problem_(problem), u_(u), d_(d), q_(q) {
    std::vector<Eigen::Index> others;
    for (Eigen::Index c : u.kept)
      if (c != q) others.push_back(c);
    Eigen::MatrixXd X(u.J.rows(), static_cast<Eigen::Index>(others.size()));
    for (Eigen::Index c = 0; c < X.cols(); ++c) X.col(c) = u.J.col(others[c]);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qrX(X);
    Q_ = qrX.householderQ() * Eigen::MatrixXd::Identity(X.rows(), X.cols());
  }

  /// v minus its projection onto the other kept parameters' columns.
  Eigen::VectorXd project(Eigen::VectorXd v) const {
    if (Q_.cols() > 0) v -= Q_ * (Q_.transpose() * v);
    return v;
  }
  /// The projected d residual / d delay (per s) at the estimate.
  Eigen::VectorXd at_estimate() const { return project(u_.J.col(q_) * (u_.norms[q_] / d_.scale)); }
  /// The projected d residual / d delay (per s) at delay tau, from Ceres' own evaluation.
  Eigen::VectorXd at(double tau) const {
    const double saved = *d_.block;
    *d_.block = tau / d_.scale;
    ceres::Problem::EvaluateOptions evaluate;
    evaluate.parameter_blocks = u_.blocks;
    ceres::CRSMatrix jac;
    problem_.ceres().Evaluate(evaluate, nullptr, nullptr, nullptr, &jac);
    *d_.block = saved;
    Eigen::VectorXd col = Eigen::VectorXd::Zero(jac.num_rows);
    for (int r = 0; r < jac.num_rows; ++r)
      for (int k = jac.rows[r]; k < jac.rows[r + 1]; ++k)
        if (jac.cols[k] == q_) col[r] = jac.values[k] / d_.scale;
    return project(col);
  }

 private:
  FitProblem& problem_;
  const Uncertainty& u_;
  const Parameter& d_;
  Eigen::Index q_;
  Eigen::MatrixXd Q_;
};

/// The end of the interval in direction dir, walking the piecewise-linear residual model
/// from tau_hat over the kinks until the projected change reaches `target`; +-infinity
/// when nothing bounds it.
double interval_end(const MotorLog& log, const DelayProfile& profile, double tau_hat, double first_kink, double target,
                    int dir) {
  const double eps = 1e-6 * detail::mean_step(log);
  double tau = tau_hat, dist = first_kink;
  Eigen::VectorXd j = profile.at_estimate();
  Eigen::VectorXd v = Eigen::VectorXd::Zero(j.size());
  for (int crossing = 0; crossing <= kMaxCrossings; ++crossing) {
    const double jj = j.squaredNorm(), vj = v.dot(j), vv = v.squaredNorm();
    if (jj > 0.0) {
      const double b = (-vj + std::sqrt(std::max(vj * vj - jj * (vv - target * target), 0.0))) / jj;
      if (b <= dist || crossing == kMaxCrossings) return tau + dir * b;
    }
    if (!std::isfinite(dist)) break;  // no information beyond: the interval is unbounded
    v += j * dist;
    tau += dir * dist;
    j = profile.at(tau + dir * eps);
    dist = distance_to_kink(log, tau, dir);
  }
  return dir * std::numeric_limits<double>::infinity();
}

void delay_interval(FitProblem& problem, const Uncertainty& u, std::size_t i) {
  const MotorLog& log = problem.logs()[i];
  const Parameter& d = problem.delay(i);
  Estimate& e = problem.report().logs[i].parameters[2];
  const auto fq = std::find_if(u.free.begin(), u.free.end(), [&](const Parameter* p) { return p->block == d.block; });
  if (fq == u.free.end() || !e.identifiable || !(e.std > 0.0)) return;
  const double tau_hat = d.value(), half = e.ci95_high - tau_hat;
  const double dist_up = distance_to_kink(log, tau_hat, 1), dist_down = distance_to_kink(log, tau_hat, -1);
  if (!(dist_up < half) && !(dist_down < half)) return;
  const DelayProfile profile(problem, u, d, fq - u.free.begin());
  const double target = half * profile.at_estimate().norm();
  if (dist_up < half) e.ci95_high = interval_end(log, profile, tau_hat, dist_up, target, 1);
  if (dist_down < half) e.ci95_low = interval_end(log, profile, tau_hat, dist_down, target, -1);
}

}  // namespace

double distance_to_kink(const MotorLog& log, double tau, int dir) {
  const double* t = log.t.data();
  const Eigen::Index n = log.size();
  const double tol = 1e-9 * detail::mean_step(log);
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index m = 0; m + 1 < n; ++m) {
    if (log.u[m + 1] == log.u[m]) continue;  // no edge: the held command does not change
    const double p = t[m + 1] + tau;
    if (dir > 0) {
      const double* j = std::upper_bound(t, t + n, p + tol);
      if (j != t + n) best = std::min(best, *j - p);
    } else {
      const double* j = std::lower_bound(t, t + n, p - tol);
      if (j != t && tau - (p - *(j - 1)) > tol) best = std::min(best, p - *(j - 1));
    }
  }
  return best;
}

void delay_intervals(FitProblem& problem, const Uncertainty& u) {
  if (!u.covariance_ok) return;
  for (std::size_t i = 0; i < problem.logs().size(); ++i)
    if (problem.logs()[i].spec.has_input()) delay_interval(problem, u, i);
}

}  // namespace sdtk::identify::stages
