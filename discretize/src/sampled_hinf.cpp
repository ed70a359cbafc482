// The sampled-data loop's L2-induced norm by lifting, and its fast-sampling lower bound
// (sampled_hinf.h).
#include "sdtk/discretize/sampled_hinf.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <optional>

#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/discretize/van_loan.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;
constexpr double kInf = std::numeric_limits<double>::infinity();

MatrixXd symmetric(const MatrixXd& M) { return 0.5 * (M + M.transpose()); }

// The symmetric positive semidefinite square root (negative rounding clipped to 0).
MatrixXd psd_root(const MatrixXd& S) {
  if (S.size() == 0) return S;
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(symmetric(S));
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
}

// The averaging anti-alias filter is a state only when the measurement sees the noise.
int filter_states(const GeneralizedPlant& p) {
  const bool noisy = p.D21.size() != 0 && p.D21.cwiseAbs().maxCoeff() != 0.0;
  return noisy ? p.measurements() : 0;
}

// The discrete part of the loop. xi[k] = [x(t_k); xc[k]; u[k-1] (delay); a[k] (filter)] with
// a[k] = D21 (1/Ts) int over the previous period of w, so y[k] = C2 x(t_k) + a[k]. Then
//   xi[k+1] = R xi[k] + Sx x(t_{k+1}) + Sa a[k+1],  x(t_k) = Jx xi[k],  held u = Ju xi[k].
struct LoopMaps {
  MatrixXd R, Sx, Sa, Jx, Ju;
};

LoopMaps loop_maps(const GeneralizedPlant& p, const StateSpace& k, bool delay) {
  const int n = p.states(), nk = k.states(), m = p.controls(), ny = p.measurements(), na = filter_states(p);
  const int iu = n + nk, ia = iu + (delay ? m : 0), size = ia + na;
  LoopMaps L;
  L.R = MatrixXd::Zero(size, size);
  L.Sx = MatrixXd::Zero(size, n);
  L.Sx.topRows(n).setIdentity();
  L.Sa = MatrixXd::Zero(size, na);
  L.Sa.bottomRows(na).setIdentity();
  L.Jx = MatrixXd::Zero(n, size);
  L.Jx.leftCols(n).setIdentity();
  MatrixXd Y = MatrixXd::Zero(ny, size);  // y[k] = Y xi[k]
  Y.leftCols(n) = p.C2;
  Y.middleCols(ia, na).setIdentity();
  L.R.middleRows(n, nk) = k.B * Y;
  L.R.block(n, n, nk, nk) += k.A;
  MatrixXd U = k.D * Y;  // u[k] = U xi[k]
  U.middleCols(n, nk) += k.C;
  if (delay) {
    L.R.middleRows(iu, m) = U;
    L.Ju = MatrixXd::Zero(m, size);
    L.Ju.middleCols(iu, m).setIdentity();
  } else {
    L.Ju = U;
  }
  return L;
}

// The plant inside one period with the held u and the filter's integrator s' = D21 w as
// states: xt = [x; u; s], xt' = F xt + G w, z = H xt (D11 = 0).
struct PeriodSystem {
  MatrixXd F, G, H;
};

PeriodSystem period_system(const GeneralizedPlant& p) {
  const int n = p.states(), m = p.controls(), na = filter_states(p), size = n + m + na;
  PeriodSystem s;
  s.F = MatrixXd::Zero(size, size);
  s.F.topLeftCorner(n, n) = p.A;
  s.F.block(0, n, n, m) = p.B2;
  s.G = MatrixXd::Zero(size, p.disturbances());
  s.G.topRows(n) = p.B1;
  if (na > 0) s.G.bottomRows(na) = p.D21;
  s.H = MatrixXd::Zero(p.performance_outputs(), size);
  s.H.leftCols(n) = p.C1;
  s.H.middleCols(n, m) = p.D12;
  return s;
}

// The scattering form of the Hamiltonian flow over an interval h: with the costate q,
// x(h) = E x(0) + G q(h) and q(0) = H x(0) + E' q(h). G = Bop (g^2 - Dop* Dop)^-1 Bop* and
// H = g^2 Cop* (g^2 - Dop Dop*)^-1 Cop (both >= 0), E = e^{F h} + Bop Dop*(g^2 - Dop Dop*)^-1 Cop.
struct Scattering {
  MatrixXd E, G, H;
};

// Over [0, 2h] from [0, h] twice: the Redheffer star product. gamma > ||Dop|| on [0, 2h] iff it
// holds on [0, h] and rho(G H) < 1 (the Schur complement of g^2 - Dop* Dop); nullopt otherwise.
std::optional<Scattering> doubled(const Scattering& s) {
  const MatrixXd GH = s.G * s.H;
  if (GH.size() > 0 && Eigen::EigenSolver<MatrixXd>(GH, false).eigenvalues().cwiseAbs().maxCoeff() >= 1.0)
    return std::nullopt;
  const Eigen::PartialPivLU<MatrixXd> lu(MatrixXd::Identity(GH.rows(), GH.cols()) - GH);
  Scattering d;
  d.E = s.E * lu.solve(s.E);
  d.G = symmetric(s.G + s.E * lu.solve(s.G) * s.E.transpose());
  d.H = symmetric(s.H + s.E.transpose() * s.H * lu.solve(s.E));
  return d;
}

// The scattering form over Ts at gamma, or nullopt when gamma <= ||Dop|| (then ||T_zw|| >= gamma).
// The base step h = Ts / 2^k has ||Hamiltonian||_1 h <= 1 and the bound
// ||Dop_h|| <= h ||C1|| ||B1|| e^{||A|| h} below gamma, so the base step is safe to start from.
std::optional<Scattering> period_scattering(const GeneralizedPlant& p, const PeriodSystem& s, double Ts, double gamma,
                                            int& doublings) {
  const auto size = s.F.rows();
  MatrixXd Ham(2 * size, 2 * size);
  Ham << s.F, s.G * s.G.transpose() / (gamma * gamma), -s.H.transpose() * s.H, -s.F.transpose();
  const double ham_norm = Ham.cwiseAbs().colwise().sum().maxCoeff();
  const double a = p.A.norm(), bc = p.B1.norm() * p.C1.norm();
  double h = Ts;
  doublings = 0;
  while ((ham_norm * h > 1.0 || h * bc * std::exp(a * h) >= gamma) && doublings < 60) {
    h *= 0.5;
    ++doublings;
  }
  if (h * bc * std::exp(a * h) >= gamma) return std::nullopt;
  const MatrixXd X = matrix_exponential(Ham * h);
  if (!X.allFinite()) throw NumericalError("sampled_data_hinf_norm: the Hamiltonian exponential is not finite");
  const Eigen::PartialPivLU<MatrixXd> g22(X.bottomRightCorner(size, size));
  Scattering sc;
  sc.G = symmetric(X.topRightCorner(size, size) * g22.inverse());
  sc.H = symmetric(-g22.solve(X.bottomLeftCorner(size, size)));
  sc.E = X.topLeftCorner(size, size) - X.topRightCorner(size, size) * g22.solve(X.bottomLeftCorner(size, size));
  for (int i = 0; i < doublings; ++i) {
    std::optional<Scattering> d = doubled(sc);
    if (!d) return std::nullopt;
    sc = std::move(*d);
  }
  if (!sc.E.allFinite() || !sc.G.allFinite() || !sc.H.allFinite())
    throw NumericalError("sampled_data_hinf_norm: a doubling of the scattering form is singular");
  return sc;
}

// ||T_zw|| < gamma? The equivalent discrete system of the file comment, checked by hinf_norm.
bool below(const GeneralizedPlant& p, const PeriodSystem& s, const LoopMaps& L, double Ts, double gamma,
           int& doublings) {
  const std::optional<Scattering> sc = period_scattering(p, s, Ts, gamma, doublings);
  if (!sc) return false;
  const int n = p.states(), m = p.controls(), na = filter_states(p);
  const auto size = L.R.rows();
  MatrixXd J = MatrixXd::Zero(n + m + na, size), S = MatrixXd::Zero(size, n + m + na);
  J.topRows(n) = L.Jx;
  J.middleRows(n, m) = L.Ju;
  S.leftCols(n) = L.Sx;
  S.rightCols(na) = L.Sa / Ts;  // a = s(Ts) / Ts
  const MatrixXd B = psd_root(S * sc->G * S.transpose()), C = psd_root(J.transpose() * sc->H * J);
  const StateSpace equivalent{L.R + S * sc->E * J, B, C, MatrixXd::Zero(size, size), Ts};
  const HinfNorm h = hinf_norm(equivalent, {1e-10});
  return h.outcome == HinfOutcome::kFinite && h.norm < 1.0;
}

}  // namespace

HinfNorm fast_sampled_hinf_lower_bound(const GeneralizedPlant& plant, const StateSpace& k, int substeps,
                                       bool computation_delay) {
  const SampledLoop loop = sample_loop(plant, k, computation_delay);
  if (substeps < 1 || substeps > 4096)
    throw InputError(fmt::format("fast_sampled_hinf_lower_bound: {} substeps; 1 to 4096", substeps));
  HinfNorm unstable;
  if (const double rho = spectral_radius(loop); rho >= 1.0) {
    unstable.outcome = HinfOutcome::kUnstable;
    unstable.norm = unstable.peak_frequency_rad_s = kInf;
    unstable.reason = fmt::format("the sampled loop is unstable (spectral radius {:.6g})", rho);
    return unstable;
  }
  const int n = plant.states(), m = plant.controls(), nw = plant.disturbances(), N = substeps;
  const double h = k.Ts / N, scale = 1.0 / std::sqrt(h);  // w_i = scale * (the l2 input's entry)
  MatrixXd Bu(n, m + nw), Dz(plant.performance_outputs(), m + nw);
  Bu << plant.B2, plant.B1;
  Dz << plant.D12, plant.D11;
  const SampledCost c =
      van_loan_cost(plant.A, Bu, plant.C1.transpose() * plant.C1, Dz.transpose() * Dz, plant.C1.transpose() * Dz, h);
  MatrixXd W(n + m + nw, n + m + nw);
  W << c.Qd, c.Nd, c.Nd.transpose(), c.Rd;
  const MatrixXd Lz = psd_root(W);  // ||z||^2 over a substep = |Lz [x_i; u; w_i]|^2
  const int r = static_cast<int>(Lz.rows());
  const LoopMaps L = loop_maps(plant, k, computation_delay);
  const auto size = L.R.rows();
  MatrixXd X = L.Jx, XW = MatrixXd::Zero(n, N * nw);  // x_i = X xi + XW w
  MatrixXd Cl(N * r, size), Dl = MatrixXd::Zero(N * r, N * nw), Bl = MatrixXd::Zero(size, N * nw);
  for (int i = 0; i < N; ++i) {
    Cl.middleRows(i * r, r) = Lz.leftCols(n) * X + Lz.middleCols(n, m) * L.Ju;
    Dl.middleRows(i * r, r) = Lz.leftCols(n) * XW;
    Dl.block(i * r, i * nw, r, nw) += scale * Lz.rightCols(nw);
    X = c.Ad * X + c.Bd.leftCols(m) * L.Ju;
    XW = c.Ad * XW;
    XW.middleCols(i * nw, nw) += scale * c.Bd.rightCols(nw);
    if (L.Sa.cols() > 0) Bl.middleCols(i * nw, nw) = L.Sa * plant.D21 * (scale / N);  // a = D21 mean(w_i)
  }
  Bl += L.Sx * XW;
  return hinf_norm(StateSpace{L.R + L.Sx * X, Bl, Cl, Dl, k.Ts}, {1e-10});
}

SampledHinfNorm sampled_data_hinf_norm(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay,
                                       const SampledHinfOptions& options) {
  const SampledLoop loop = sample_loop(plant, k, computation_delay);
  if (plant.D11.size() != 0 && plant.D11.cwiseAbs().maxCoeff() != 0.0)
    throw InputError("sampled_data_hinf_norm: D11 != 0 (a direct w -> z term) is not handled by the lifting");
  const double tol = options.relative_tolerance;
  if (!(tol >= 1e-12 && tol <= 1e-1))
    throw InputError(fmt::format("sampled_data_hinf_norm: relative_tolerance {} is outside [1e-12, 1e-1]", tol));
  SampledHinfNorm r;
  // The lower bound of w held over each period; 0 there means z = 0 for every w (density).
  const HinfNorm start = fast_sampled_hinf_lower_bound(plant, k, 1, computation_delay);
  if (start.outcome == HinfOutcome::kUnstable) {
    r.outcome = HinfOutcome::kUnstable;
    r.norm = r.lower = kInf;
    r.reason = start.reason;
    return r;
  }
  if (start.norm == 0.0) return r;
  const PeriodSystem s = period_system(plant);
  const LoopMaps L = loop_maps(plant, k, computation_delay);
  const auto passes = [&](double gamma) {
    ++r.gamma_tests;
    return below(plant, s, L, k.Ts, gamma, r.doublings);
  };
  // Bracket: the first gamma above the lower bound that passes, in steps growing from the
  // tolerance (the bound of w held over a period is often that close already: one test).
  double lo = start.norm, step = tol, hi = lo * (1.0 + step);
  while (!passes(hi)) {
    lo = hi;
    step *= 10.0;
    hi = lo * (1.0 + step);
    if (!std::isfinite(hi)) throw NumericalError("sampled_data_hinf_norm: no gamma passes (the bracket overflowed)");
  }
  while (hi - lo > tol * hi) {
    const double mid = std::sqrt(lo * hi);
    (passes(mid) ? hi : lo) = mid;
  }
  r.norm = hi;
  r.lower = lo;
  return r;
}

}  // namespace sdtk
