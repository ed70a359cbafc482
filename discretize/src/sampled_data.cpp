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
  const SampledCost c =
      van_loan_cost(loop.A, loop.B, W.topLeftCorner(n, n), W.bottomRightCorner(m, m), W.topRightCorner(n, m), loop.Ts);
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
    throw InputError(
        fmt::format("{}: the controller has {} inputs and {} outputs; the plant has {} measurements "
                    "and {} controls",
                    what, k.inputs(), k.outputs(), plant.measurements(), plant.controls()));
}

bool is_zero(const MatrixXd& M) { return M.size() == 0 || M.cwiseAbs().maxCoeff() == 0.0; }

void require_independent_noise(const GeneralizedPlant& plant, const char* what) {
  if (!is_zero(plant.B1 * plant.D21.transpose()))
    throw InputError(fmt::format("{}: B1 D21' != 0; process and measurement noise must be independent", what));
}

void require_same_plant(const SampledPlant& p, const SampledLoop& loop, const char* what) {
  if (loop.Ts != p.Ts || loop.A.rows() != p.plant.states() || loop.B.cols() != p.plant.controls())
    throw InputError(
        fmt::format("{}: the loop (Ts = {} s) is not of the sampled plant (Ts = {} s)", what, loop.Ts, p.Ts));
}

// [C1 D12]'[C1 D12]: the weight of [x; u] in z'z.
MatrixXd z_weight(const GeneralizedPlant& plant) {
  MatrixXd Cz(plant.performance_outputs(), plant.states() + plant.controls());
  Cz << plant.C1, plant.D12;
  return Cz.transpose() * Cz;
}

// The loop matrices of sample_loop from the ZOH plant (Ad, Bd); inputs checked by the caller.
SampledLoop loop_of(const GeneralizedPlant& plant, const MatrixXd& Ad, const MatrixXd& Bd, const StateSpace& k,
                    bool computation_delay) {
  const int n = plant.states(), nk = k.states(), m = plant.controls();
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

// Sum over k of xi[k]' (hold' per_period hold) xi[k], xi[k] = Phi^k [x0; 0]: one discrete
// Lyapunov equation. The loop must be stable.
double lyapunov_sum(const SampledLoop& loop, const MatrixXd& per_period, const Eigen::Ref<const Eigen::VectorXd>& x0) {
  const MatrixXd P = discrete_lyapunov(loop.Phi.transpose(), symmetric(loop.hold.transpose() * per_period * loop.hold));
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(loop.loop_states());
  xi.head(x0.size()) = x0;
  return xi.dot(P * xi);
}

// The hybrid H2 norm of a stable loop from its plant-only terms (see sampled_data_h2_norm).
double h2_kernel(const GeneralizedPlant& plant, const SampledLoop& loop, const StateSpace& k, const MatrixXd& Bd,
                 const MatrixXd& Wd, const MatrixXd& z_per_period, double intersample_power) {
  const int n = plant.states(), nk = k.states(), m = plant.controls(), ny = plant.measurements();
  const bool delayed = loop.computation_delay;
  const MatrixXd V = plant.D21 * plant.D21.transpose() / k.Ts;  // averaged measurement noise
  // Where the measurement noise of y[k] enters the loop state and the held input.
  MatrixXd noise_to_loop = MatrixXd::Zero(loop.loop_states(), ny), noise_to_hold = MatrixXd::Zero(n + m, ny);
  noise_to_loop.block(n, 0, nk, ny) = k.B;
  if (delayed) {
    noise_to_loop.block(n + nk, 0, m, ny) = k.D;
  } else {
    noise_to_loop.topRows(n) = Bd * k.D;
    noise_to_hold.bottomRows(m) = k.D;
  }
  MatrixXd excitation = noise_to_loop * V * noise_to_loop.transpose();
  excitation.topLeftCorner(n, n) += Wd;
  const MatrixXd Sigma = discrete_lyapunov(loop.Phi, symmetric(excitation));
  const MatrixXd hold_covariance =
      loop.hold * Sigma * loop.hold.transpose() + noise_to_hold * V * noise_to_hold.transpose();
  const double power = (z_per_period * hold_covariance).trace() / k.Ts + intersample_power;
  return std::sqrt(std::max(power, 0.0));
}

}  // namespace

SampledLoop sample_loop(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay) {
  require_continuous_plant(plant, "sample_loop");
  require_controller(plant, k, "sample_loop");
  if (!k.is_discrete()) throw InputError("sample_loop: the controller must be discrete (Ts > 0)");
  const auto [Ad, Bd] = zoh_matrices(plant.A, plant.B2, k.Ts);
  return loop_of(plant, Ad, Bd, k, computation_delay);
}

SampledLoop sample_loop(const SampledPlant& p, const StateSpace& k, bool computation_delay) {
  require_controller(p.plant, k, "sample_loop");
  if (k.Ts != p.Ts)
    throw InputError(
        fmt::format("sample_loop: the controller's Ts = {} s is not the sampled plant's {} s", k.Ts, p.Ts));
  return loop_of(p.plant, p.Ad, p.Bd, k, computation_delay);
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
  return lyapunov_sum(loop, period_cost(loop, W), x0);
}

double sampled_data_cost(const SampledPlant& p, const SampledLoop& loop, const Eigen::Ref<const Eigen::VectorXd>& x0) {
  require_same_plant(p, loop, "sampled_data_cost");
  if (p.cost_per_period.size() == 0)
    throw InputError("sampled_data_cost: the sampled plant was prepared without a cost");
  if (x0.size() != p.plant.states())
    throw InputError(
        fmt::format("sampled_data_cost: x0 has {} entries, the plant {} states", x0.size(), p.plant.states()));
  if (spectral_radius(loop) >= 1.0) return kInf;
  return lyapunov_sum(loop, p.cost_per_period, x0);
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
  // int_0^Ts W(t) dt = int_0^Ts (Ts - s) e^{A s} B1 B1' e^{A' s} ds from one 3n exponential
  // (Van Loan 1978, Theorem 1): exp([[-A, I, 0],[0, -A, B1 B1'],[0, 0, A']] h) has
  // e^{-A h} int_0^h W in block (1,3) and e^{-A h} W(h) in block (2,3). As in van_loan_cost,
  // h = Ts / 2^k with ||A||_1 h <= 1 keeps e^{-A h} tame; k doublings then reach Ts:
  // W(2h) = W + Phi W Phi', int_0^2h W = int_0^h W + h W + Phi (int_0^h W) Phi'.
  const int n = plant.states();
  const double norm = n == 0 ? 0.0 : plant.A.cwiseAbs().colwise().sum().maxCoeff();
  int doublings = 0;
  double h = Ts;
  while (norm * h > 1.0 && doublings < 60) {
    h *= 0.5;
    ++doublings;
  }
  MatrixXd M = MatrixXd::Zero(3 * n, 3 * n);
  M.block(0, 0, n, n) = -plant.A;
  M.block(0, n, n, n).setIdentity();
  M.block(n, n, n, n) = -plant.A;
  M.block(n, 2 * n, n, n) = plant.B1 * plant.B1.transpose();
  M.block(2 * n, 2 * n, n, n) = plant.A.transpose();
  const MatrixXd E = matrix_exponential(M * h);
  MatrixXd Phi = E.block(2 * n, 2 * n, n, n).transpose();
  MatrixXd W = symmetric(Phi * E.block(n, 2 * n, n, n));
  MatrixXd V = symmetric(Phi * E.block(0, 2 * n, n, n));
  for (int i = 0; i < doublings; ++i, h *= 2.0) {
    V = symmetric(V + h * W + Phi * V * Phi.transpose());
    W = symmetric(W + Phi * W * Phi.transpose());
    Phi = Phi * Phi;
  }
  return (plant.C1 * V * plant.C1.transpose()).trace() / Ts;
}

double sampled_data_h2_norm(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay) {
  require_continuous_plant(plant, "sampled_data_h2_norm");
  require_independent_noise(plant, "sampled_data_h2_norm");
  if (!is_zero(plant.D11)) return kInf;
  const SampledLoop loop = sample_loop(plant, k, computation_delay);
  if (spectral_radius(loop) >= 1.0) return kInf;
  const int nw = plant.disturbances();
  const MatrixXd Wd = van_loan_noise(plant.A, plant.B1, MatrixXd::Identity(nw, nw), k.Ts).Qd;
  return h2_kernel(plant, loop, k, zoh_matrices(plant.A, plant.B2, k.Ts).Bd, Wd, period_cost(loop, z_weight(plant)),
                   intersample_noise_power(plant, k.Ts));
}

double sampled_data_h2_norm(const SampledPlant& p, const SampledLoop& loop, const StateSpace& k) {
  require_same_plant(p, loop, "sampled_data_h2_norm");
  require_controller(p.plant, k, "sampled_data_h2_norm");
  if (p.z_per_period.size() == 0)
    throw InputError("sampled_data_h2_norm: the sampled plant was prepared without the H2 terms");
  if (!is_zero(p.plant.D11)) return kInf;
  if (spectral_radius(loop) >= 1.0) return kInf;
  return h2_kernel(p.plant, loop, k, p.Bd, p.process_noise, p.z_per_period, p.intersample_power);
}

SampledPlant sample_plant(const GeneralizedPlant& plant, double Ts, const QuadraticCost* cost, bool h2_terms) {
  require_continuous_plant(plant, "sample_plant");
  if (!(Ts > 0.0) || !std::isfinite(Ts))
    throw InputError(fmt::format("sample_plant: Ts = {} s must be positive and finite", Ts));
  SampledPlant p;
  p.plant = plant;
  p.Ts = Ts;
  ZohMatrices zoh = zoh_matrices(plant.A, plant.B2, Ts);
  p.Ad = std::move(zoh.Ad);
  p.Bd = std::move(zoh.Bd);
  SampledLoop shape;  // period_cost reads only A, B and Ts
  shape.A = plant.A;
  shape.B = plant.B2;
  shape.Ts = Ts;
  if (cost) p.cost_per_period = period_cost(shape, cost_weight(*cost, plant.states(), plant.controls()));
  if (h2_terms) {
    require_independent_noise(plant, "sample_plant");
    const int nw = plant.disturbances();
    p.process_noise = van_loan_noise(plant.A, plant.B1, MatrixXd::Identity(nw, nw), Ts).Qd;
    p.z_per_period = period_cost(shape, z_weight(plant));
    p.intersample_power = intersample_noise_power(plant, Ts);
  }
  return p;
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
