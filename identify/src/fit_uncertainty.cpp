// Stage 3 of fit_motor: rank test, covariance and identifiability (fit_stages.h).
#include <ceres/covariance.h>
#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <fmt/format.h>

#include "fit_internal.h"
#include "sdtk/identify/fit_stages.h"

namespace sdtk::identify::stages {
namespace {

using detail::kNaN;

/// The Jacobian of the weighted residuals in the free blocks (dense) and the residuals.
void evaluate(FitProblem& problem, Uncertainty& u, std::vector<double>& residuals) {
  ceres::Problem::EvaluateOptions evaluate;
  for (const auto* p : u.free) u.blocks.push_back(p->block);
  evaluate.parameter_blocks = u.blocks;
  ceres::CRSMatrix crs;
  problem.ceres().Evaluate(evaluate, nullptr, &residuals, nullptr, &crs);
  u.J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) u.J(r, crs.cols[k]) = crs.values[k];
}

/// Rank test on the column-normalized Jacobian (normalizes u.J): a zero column, or a
/// column with weight > 0.1 in a right singular vector of a singular value below
/// tolerance times the largest, is rank-deficient.
void rank_test(Uncertainty& u, double tolerance) {
  const Eigen::Index p_free = u.J.cols();
  u.rank_deficient.assign(p_free, false);
  u.norms = u.J.colwise().norm().transpose();
  if (p_free == 0) return;
  for (Eigen::Index j = 0; j < p_free; ++j) u.J.col(j) /= u.norms[j] > 0 ? u.norms[j] : 1.0;
  const Eigen::MatrixXd R =
      Eigen::HouseholderQR<Eigen::MatrixXd>(u.J).matrixQR().topRows(p_free).triangularView<Eigen::Upper>();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(R, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  for (Eigen::Index q = 0; q < p_free; ++q)
    if (u.norms[q] == 0) u.rank_deficient[q] = true;
  for (Eigen::Index j = 0; j < sv.size(); ++j) {
    if (sv[j] > tolerance * sv[0]) continue;
    for (Eigen::Index q = 0; q < p_free; ++q)
      if (std::abs(svd.matrixV()(q, j)) > 0.1) u.rank_deficient[q] = true;
  }
}

/// sigma^2 (J'J)^-1 from ceres::Covariance over `blocks`; false where Ceres refuses.
bool ceres_covariance(ceres::Problem& problem, const std::vector<const double*>& blocks, double sigma,
                      Eigen::MatrixXd& C) {
  ceres::Covariance::Options copt;
  copt.num_threads = 1;
  ceres::Covariance covariance(copt);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t a = 0; a < blocks.size(); ++a)
    for (std::size_t c = a; c < blocks.size(); ++c) pairs.emplace_back(blocks[a], blocks[c]);
  if (!covariance.Compute(pairs, &problem)) return false;
  C.resize(blocks.size(), blocks.size());
  if (!covariance.GetCovarianceMatrix(blocks, C.data())) return false;
  C *= sigma * sigma;
  return true;
}

/// The sandwich's middle: the sum over blocks of `block_length` samples of each block's
/// score J_b' r_b times its transpose.
Eigen::MatrixXd sandwich_meat(const Eigen::MatrixXd& Jk, const std::vector<double>& residuals,
                              const std::vector<MotorLog>& logs, const std::vector<int>& block_length) {
  const Eigen::Index m = Jk.cols();
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(m, m);
  const Eigen::Map<const Eigen::VectorXd> rw(residuals.data(), residuals.size());
  Eigen::Index row = 0;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const Eigen::Index n = logs[i].size(), B = block_length[i];
    for (Eigen::Index first = 0; first < n; first += B) {
      const Eigen::Index len = std::min(B, n - first);
      const Eigen::VectorXd score = Jk.middleRows(row + first, len).transpose() * rw.segment(row + first, len);
      meat.noalias() += score * score.transpose();
    }
    row += n;
  }
  return meat;
}

/// Undoes the column normalization of J on a covariance over the kept columns.
void to_block_units(Eigen::MatrixXd& C, const Uncertainty& u) {
  for (Eigen::Index c = 0; c < C.rows(); ++c)
    for (Eigen::Index d = 0; d < C.cols(); ++d) C(c, d) /= u.norms[u.kept[c]] * u.norms[u.kept[d]];
}

/// The white and colored covariances over the kept (not rank-deficient) free parameters.
void covariances(FitProblem& problem, Uncertainty& u, const std::vector<double>& residuals, const ResidualSummary& rs) {
  const double sigma = problem.report().sigma;
  std::vector<const double*> blocks;
  for (Eigen::Index q = 0; q < static_cast<Eigen::Index>(u.free.size()); ++q) {
    if (u.rank_deficient[q]) {
      problem.ceres().SetParameterBlockConstant(u.free[q]->block);
    } else {
      blocks.push_back(u.free[q]->block);
      u.kept.push_back(q);
    }
  }
  if (!blocks.empty()) {
    u.covariance_ok = ceres_covariance(problem.ceres(), blocks, sigma, u.C);
    // Colored residuals: the sandwich (J'J)^-1 M (J'J)^-1 with M summed over blocks of
    // `block_length` samples (twice the lag at which the residual decorrelates), which
    // reduces to sigma^2 (J'J)^-1 for white residuals.
    const Eigen::Index m = static_cast<Eigen::Index>(u.kept.size());
    Eigen::MatrixXd Jk(u.J.rows(), m);
    for (Eigen::Index c = 0; c < m; ++c) Jk.col(c) = u.J.col(u.kept[c]);
    const Eigen::MatrixXd Rk =
        Eigen::HouseholderQR<Eigen::MatrixXd>(Jk).matrixQR().topRows(m).triangularView<Eigen::Upper>();
    const Eigen::MatrixXd Rinv = Rk.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(m, m));
    const Eigen::MatrixXd meat = sandwich_meat(Jk, residuals, problem.logs(), rs.block_length);
    if (!u.covariance_ok) {
      // Ceres' rank test works on the unscaled Jacobian and refuses columns that are merely
      // small (a lag far faster than the sampling); the normalized QR gives the same
      // sigma^2 (J'J)^-1, and the relative-error test then flags the weak parameter.
      u.C = Rinv * Rinv.transpose() * (sigma * sigma);
      to_block_units(u.C, u);
      u.covariance_ok = true;
    }
    const double dof_correction = static_cast<double>(problem.report().samples) / rs.dof;
    u.C_colored = Rinv * Rinv.transpose() * meat * Rinv * Rinv.transpose() * dof_correction;
    to_block_units(u.C_colored, u);
  }
  for (Eigen::Index q = 0; q < static_cast<Eigen::Index>(u.free.size()); ++q)
    if (u.rank_deficient[q]) problem.ceres().SetParameterBlockVariable(u.free[q]->block);
}

/// Std, interval and identifiability of one estimated parameter with a standard error.
void report_with_std(const Parameter& p, double C, double C_colored, const FitOptions& options) {
  Estimate& e = *p.estimate;
  e.std = p.scale * std::sqrt(std::max(C, 0.0));
  e.std_colored = p.scale * std::sqrt(std::max(C_colored, 0.0));
  const double half = detail::kZ95 * std::max(e.std, e.std_colored);
  e.ci95_low = e.value - half;
  e.ci95_high = e.value + half;
  const double relative = std::max(e.std, e.std_colored) / std::abs(e.value);
  const double tol = 1e-6 * std::max(1.0, std::abs(e.value));
  if (p.positive_scale && relative > options.max_relative_std) {
    e.identifiable = false;
    e.reason = fmt::format("relative standard error {:.3g} exceeds {:.3g}", relative, options.max_relative_std);
  } else if (p.positive_scale && p.upper && e.value > *p.upper - tol) {
    e.identifiable = false;
    e.reason = "at its upper bound: the log does not resolve it";
  }
}

void report_estimate(const Parameter& p, const Uncertainty& u, const FitOptions& options) {
  Estimate& e = *p.estimate;
  if (!e.estimated) {  // absent from the problem
    e.std = e.std_colored = e.ci95_low = e.ci95_high = kNaN;
    return;
  }
  const auto free_it = std::find(u.free.begin(), u.free.end(), &p);
  if (free_it == u.free.end()) {  // held fixed
    e.estimated = false;
    e.std = e.std_colored = 0.0;
    e.ci95_low = e.ci95_high = e.value;
    return;
  }
  const Eigen::Index q = free_it - u.free.begin();
  if (u.rank_deficient[q] || !u.covariance_ok) {
    e.identifiable = false;
    e.std = e.std_colored = e.ci95_low = e.ci95_high = kNaN;
    e.reason = u.covariance_ok ? "rank-deficient Jacobian: the log does not determine it"
                               : "the covariance could not be computed (rank-deficient problem)";
    return;
  }
  const Eigen::Index j = std::find(u.kept.begin(), u.kept.end(), q) - u.kept.begin();
  report_with_std(p, u.C(j, j), u.C_colored(j, j), options);
}

/// The delta-Kf correlation of the white-residual covariance (scale-free: the blocks'
/// scales cancel); NaN unless both have a standard error.
double delta_Kf_correlation(const Uncertainty& u, const FitResult& r) {
  const auto kept_column = [&](const Estimate* e) -> std::optional<Eigen::Index> {
    for (std::size_t c = 0; c < u.kept.size(); ++c)
      if (u.free[u.kept[c]]->estimate == e) return static_cast<Eigen::Index>(c);
    return std::nullopt;
  };
  const auto jd = kept_column(&r.delta), jk = kept_column(&r.Kf);
  if (!u.covariance_ok || !jd || !jk) return kNaN;
  return u.C(*jd, *jk) / std::sqrt(u.C(*jd, *jd) * u.C(*jk, *jk));
}

}  // namespace

Uncertainty uncertainty(FitProblem& problem, const ResidualSummary& residuals, const FitOptions& options) {
  Uncertainty u;
  u.free = problem.free_parameters();
  std::vector<double> r;
  evaluate(problem, u, r);
  rank_test(u, options.rank_tolerance);
  covariances(problem, u, r, residuals);
  for (const auto& p : problem.parameters()) report_estimate(p, u, options);
  problem.report().delta_Kf_correlation = delta_Kf_correlation(u, problem.report());
  return u;
}

}  // namespace sdtk::identify::stages
