#include "sdtk/discretize/sampled_data.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/discretize/van_loan.h"
#include "sdtk/synthesis/lyapunov.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;
constexpr double kInf = std::numeric_limits<double>::infinity();

MatrixXd symmetric(const MatrixXd& M) { return 0.5 * (M + M.transpose()); }

// [[Q N],[N' R]], the weight of [x; u] in the running cost.
MatrixXd cost_weight(const QuadraticCost& c, Eigen::Index n, Eigen::Index m) {
  if (c.Q.rows() != n || c.Q.cols() != n || c.R.rows() != m || c.R.cols() != m ||
      (c.N.size() != 0 && (c.N.rows() != n || c.N.cols() != m)))
    throw InputError(fmt::format("cost weights: Q is {}x{}, R {}x{}, N {}x{}; the plant has {} states and {} inputs",
                                 c.Q.rows(), c.Q.cols(), c.R.rows(), c.R.cols(), c.N.rows(), c.N.cols(), n, m));
  MatrixXd W = MatrixXd::Zero(n + m, n + m);
  W.topLeftCorner(n, n) = c.Q;
  W.bottomRightCorner(m, m) = c.R;
  if (c.N.size() != 0) {
    W.topRightCorner(n, m) = c.N;
    W.bottomLeftCorner(m, n) = c.N.transpose();
  }
  return W;
}

// The Van Loan cost of [x; held u] over one period as one (n + m) square matrix.
MatrixXd period_cost(const SampledLoop& loop, const MatrixXd& W) {
  const auto n = loop.A.rows(), m = loop.B.cols();
  const SampledCost c = van_loan_cost(loop.A, loop.B, W.topLeftCorner(n, n), W.bottomRightCorner(m, m),
                                      W.topRightCorner(n, m), loop.Ts);
  MatrixXd Wd(n + m, n + m);
  Wd << c.Qd, c.Nd, c.Nd.transpose(), c.Rd;
  return Wd;
}

void require_continuous_plant(const GeneralizedPlant& plant, const char* what) {
  plant.validate(what);
  if (plant.is_discrete()) throw InputError(fmt::format("{}: the plant must be continuous (Ts = 0)", what));
  if (plant.D22.size() != 0 && plant.D22.cwiseAbs().maxCoeff() != 0.0)
    throw InputError(fmt::format("{}: D22 must be 0 (the controller output would feed back directly)", what));
}

void require_controller(const GeneralizedPlant& plant, const StateSpace& k, const char* what) {
  k.validate(fmt::format("{}: controller", what));
  if (k.inputs() != plant.measurements() || k.outputs() != plant.controls())
    throw InputError(fmt::format("{}: the controller has {} inputs and {} outputs; the plant has {} measurements "
                                 "and {} controls",
                                 what, k.inputs(), k.outputs(), plant.measurements(), plant.controls()));
}

bool is_zero(const MatrixXd& M) { return M.size() == 0 || M.cwiseAbs().maxCoeff() == 0.0; }

}  // namespace

SampledLoop sample_loop(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay) {
  require_continuous_plant(plant, "sample_loop");
  require_controller(plant, k, "sample_loop");
  if (!k.is_discrete()) throw InputError("sample_loop: the controller must be discrete (Ts > 0)");
  const int n = plant.states(), nk = k.states(), m = plant.controls();
  const auto [Ad, Bd] = zoh_matrices(plant.A, plant.B2, k.Ts);
  const MatrixXd DkC2 = k.D * plant.C2, BkC2 = k.B * plant.C2;
  SampledLoop loop;
  loop.A = plant.A;
  loop.B = plant.B2;
  loop.Ts = k.Ts;
  loop.computation_delay = computation_delay;
  const int size = n + nk + (computation_delay ? m : 0);
  loop.Phi = MatrixXd::Zero(size, size);
  loop.hold = MatrixXd::Zero(n + m, size);
  loop.hold.topLeftCorner(n, n).setIdentity();
  loop.Phi.block(n, 0, nk, n) = BkC2;
  loop.Phi.block(n, n, nk, nk) = k.A;
  if (computation_delay) {
    // u[k] is stored and held over the next period; the one held now is u[k-1].
    loop.Phi.block(0, 0, n, n) = Ad;
    loop.Phi.block(0, n + nk, n, m) = Bd;
    loop.Phi.block(n + nk, 0, m, n) = DkC2;
    loop.Phi.block(n + nk, n, m, nk) = k.C;
    loop.hold.block(n, n + nk, m, m).setIdentity();
  } else {
    loop.Phi.block(0, 0, n, n) = Ad + Bd * DkC2;
    loop.Phi.block(0, n, n, nk) = Bd * k.C;
    loop.hold.block(n, 0, m, n) = DkC2;
    loop.hold.block(n, n, m, nk) = k.C;
  }
  return loop;
}

Eigen::VectorXcd loop_poles(const SampledLoop& loop) { return loop.Phi.eigenvalues(); }

double spectral_radius(const SampledLoop& loop) {
  return loop.Phi.size() == 0 ? 0.0 : loop_poles(loop).cwiseAbs().maxCoeff();
}

double sampled_data_cost(const SampledLoop& loop, const QuadraticCost& cost,
                         const Eigen::Ref<const Eigen::VectorXd>& x0) {
  const auto n = loop.A.rows();
  if (x0.size() != n)
    throw InputError(fmt::format("sampled_data_cost: x0 has {} entries, the plant {} states", x0.size(), n));
  const MatrixXd W = cost_weight(cost, n, loop.B.cols());
  if (spectral_radius(loop) >= 1.0) return kInf;
  const MatrixXd per_period = loop.hold.transpose() * period_cost(loop, W) * loop.hold;
  // Sum over k of xi[k]' per_period xi[k] with xi[k] = Phi^k xi[0].
  const MatrixXd P = discrete_lyapunov(loop.Phi.transpose(), symmetric(per_period));
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(loop.loop_states());
  xi.head(n) = x0;
  return xi.dot(P * xi);
}

double continuous_loop_cost(const GeneralizedPlant& plant, const StateSpace& k, const QuadraticCost& cost,
                            const Eigen::Ref<const Eigen::VectorXd>& x0) {
  require_continuous_plant(plant, "continuous_loop_cost");
  require_controller(plant, k, "continuous_loop_cost");
  if (k.is_discrete()) throw InputError("continuous_loop_cost: the controller must be continuous (Ts = 0)");
  const int n = plant.states(), nk = k.states(), m = plant.controls();
  if (x0.size() != n)
    throw InputError(fmt::format("continuous_loop_cost: x0 has {} entries, the plant {} states", x0.size(), n));
  const MatrixXd W = cost_weight(cost, n, m);
  MatrixXd Acl(n + nk, n + nk), T = MatrixXd::Zero(n + m, n + nk);
  Acl.topLeftCorner(n, n) = plant.A + plant.B2 * k.D * plant.C2;
  Acl.topRightCorner(n, nk) = plant.B2 * k.C;
  Acl.bottomLeftCorner(nk, n) = k.B * plant.C2;
  Acl.bottomRightCorner(nk, nk) = k.A;
  if (Acl.eigenvalues().real().maxCoeff() >= 0.0) return kInf;
  T.topLeftCorner(n, n).setIdentity();
  T.bottomLeftCorner(m, n) = k.D * plant.C2;
  T.bottomRightCorner(m, nk) = k.C;
  const MatrixXd P = lyapunov(Acl.transpose(), symmetric(T.transpose() * W * T));
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(n + nk);
  xi.head(n) = x0;
  return xi.dot(P * xi);
}

double intersample_noise_power(const GeneralizedPlant& plant, double Ts) {
  require_continuous_plant(plant, "intersample_noise_power");
  if (!(Ts > 0.0) || !std::isfinite(Ts))
    throw InputError(fmt::format("intersample_noise_power: Ts = {} s must be positive and finite", Ts));
  // vec(W)' = (I (x) A + A (x) I) vec(W) + vec(B1 B1'); integrate W once more with a second
  // block row: exp([[0 I 0],[0 L b],[0 0 0]] Ts) carries [0; 0; 1] to [int W; W(Ts); 1].
  const int n = plant.states(), n2 = n * n;
  const MatrixXd I = MatrixXd::Identity(n, n);
  MatrixXd L = MatrixXd::Zero(n2, n2);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) L.block(i * n, j * n, n, n) = I(i, j) * plant.A + plant.A(i, j) * I;
  const MatrixXd BB = plant.B1 * plant.B1.transpose();
  MatrixXd E = MatrixXd::Zero(2 * n2 + 1, 2 * n2 + 1);
  E.block(0, n2, n2, n2).setIdentity();
  E.block(n2, n2, n2, n2) = L;
  E.block(n2, 2 * n2, n2, 1) = Eigen::Map<const Eigen::VectorXd>(BB.data(), n2);
  const MatrixXd expE = matrix_exponential(E * Ts);
  const Eigen::VectorXd integral = expE.col(2 * n2).head(n2);
  const MatrixXd Wint = Eigen::Map<const MatrixXd>(integral.data(), n, n);
  return (plant.C1 * Wint * plant.C1.transpose()).trace() / Ts;
}

double sampled_data_h2_norm(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay) {
  require_continuous_plant(plant, "sampled_data_h2_norm");
  if (!is_zero(plant.B1 * plant.D21.transpose()))
    throw InputError("sampled_data_h2_norm: B1 D21' != 0; process and measurement noise must be independent");
  if (!is_zero(plant.D11)) return kInf;
  const SampledLoop loop = sample_loop(plant, k, computation_delay);
  if (spectral_radius(loop) >= 1.0) return kInf;
  const int n = plant.states(), nk = k.states(), m = plant.controls(), ny = plant.measurements();
  const double Ts = k.Ts;
  const MatrixXd V = plant.D21 * plant.D21.transpose() / Ts;  // averaged measurement noise
  const MatrixXd Wd = van_loan_noise(plant.A, plant.B1, MatrixXd::Identity(plant.disturbances(), plant.disturbances()), Ts).Qd;
  // Where the measurement noise of y[k] enters the loop state and the held input.
  MatrixXd noise_to_loop = MatrixXd::Zero(loop.loop_states(), ny), noise_to_hold = MatrixXd::Zero(n + m, ny);
  noise_to_loop.block(n, 0, nk, ny) = k.B;
  if (computation_delay) {
    noise_to_loop.block(n + nk, 0, m, ny) = k.D;
  } else {
    noise_to_loop.topRows(n) = zoh_matrices(plant.A, plant.B2, Ts).Bd * k.D;
    noise_to_hold.bottomRows(m) = k.D;
  }
  MatrixXd excitation = noise_to_loop * V * noise_to_loop.transpose();
  excitation.topLeftCorner(n, n) += Wd;
  const MatrixXd Sigma = discrete_lyapunov(loop.Phi, symmetric(excitation));
  const MatrixXd hold_covariance =
      loop.hold * Sigma * loop.hold.transpose() + noise_to_hold * V * noise_to_hold.transpose();
  MatrixXd Cz(plant.performance_outputs(), n + m);
  Cz << plant.C1, plant.D12;
  const double power = (period_cost(loop, Cz.transpose() * Cz) * hold_covariance).trace() / Ts +
                       intersample_noise_power(plant, Ts);
  return std::sqrt(std::max(power, 0.0));
}

GeneralizedPlant sampled_h2_plant(const GeneralizedPlant& plant, double Ts) {
  require_continuous_plant(plant, "sampled_h2_plant");
  if (!(Ts > 0.0) || !std::isfinite(Ts))
    throw InputError(fmt::format("sampled_h2_plant: Ts = {} s must be positive and finite", Ts));
  if (!is_zero(plant.B1 * plant.D21.transpose()))
    throw InputError("sampled_h2_plant: B1 D21' != 0; process and measurement noise must be independent");
  const int n = plant.states(), m = plant.controls(), nw = plant.disturbances(), ny = plant.measurements();
  const SampledNoise noise = van_loan_noise(plant.A, plant.B1, MatrixXd::Identity(nw, nw), Ts);
  MatrixXd Cz(plant.performance_outputs(), n + m);
  Cz << plant.C1, plant.D12;
  const SampledCost cost = van_loan_cost(plant.A, plant.B2, plant.C1.transpose() * plant.C1,
                                         plant.D12.transpose() * plant.D12, plant.C1.transpose() * plant.D12, Ts);
  MatrixXd Wz(n + m, n + m);
  Wz << cost.Qd, cost.Nd, cost.Nd.transpose(), cost.Rd;
  // Symmetric square roots: B1d B1d' = Wd and [C1d D12d]'[C1d D12d] = Wz / Ts.
  const auto root = [](const MatrixXd& S) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(symmetric(S));
    return MatrixXd(eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() *
                    eig.eigenvectors().transpose());
  };
  const MatrixXd process_root = root(noise.Qd), cost_root = root(Wz / Ts);
  GeneralizedPlant d;
  d.A = noise.Ad;
  d.B2 = cost.Bd;
  d.B1 = MatrixXd::Zero(n, n + nw);
  d.B1.leftCols(n) = process_root;
  d.C1 = cost_root.leftCols(n);
  d.D12 = cost_root.rightCols(m);
  d.D11 = MatrixXd::Zero(n + m, n + nw);
  d.C2 = plant.C2;
  d.D21 = MatrixXd::Zero(ny, n + nw);
  d.D21.rightCols(nw) = plant.D21 / std::sqrt(Ts);
  d.D22 = MatrixXd::Zero(ny, m);
  d.Ts = Ts;
  return d;
}

std::optional<double> largest_stable_period(const std::function<SampledLoop(double)>& loop_at,
                                            const StabilityLimitSearch& s) {
  if (!(s.Ts_min_s > 0.0) || !(s.Ts_max_s > s.Ts_min_s) || !(s.scan_ratio > 1.0) || !(s.relative_tolerance > 0.0))
    throw InputError("largest_stable_period: needs 0 < Ts_min_s < Ts_max_s, scan_ratio > 1, tolerance > 0");
  const auto stable = [&](double Ts) {
    try {
      return spectral_radius(loop_at(Ts)) < 1.0;
    } catch (const NumericalError&) {
      return false;  // the discretization does not exist at this period
    }
  };
  if (!stable(s.Ts_min_s))
    throw NumericalError(fmt::format("largest_stable_period: the loop is already unstable at Ts = {} s", s.Ts_min_s));
  double a = s.Ts_min_s, b = a;
  while (true) {
    b = std::min(a * s.scan_ratio, s.Ts_max_s);
    if (!stable(b)) break;
    if (b >= s.Ts_max_s) return std::nullopt;
    a = b;
  }
  while ((b - a) > s.relative_tolerance * a) {
    const double mid = 0.5 * (a + b);
    (stable(mid) ? a : b) = mid;
  }
  return a;
}

}  // namespace sdtk
