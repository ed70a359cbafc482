// CARE / DARE by the extended-pencil method of Van Dooren (as in SLICOT SB02OD):
// the (2n+m) pencil is compressed to 2n by a QR factorization of its B-column block, balanced,
// ordered by QZ (dgges with a stable-half select function) and the stabilizing solution is read
// from the stable deflating subspace. Newton steps on the residual (with Benner and Byers' exact
// line search for the CARE) then refine it. care / dare try the verified doubling of
// doubling_kernel.h first where it applies (solve_paths).
#include "sdtk/synthesis/riccati.h"

#include <complex>
#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <variant>

#include "doubling_kernel.h"
#include "preconditions.h"
#include "sdtk/synthesis/lyapunov.h"

namespace sdtk {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXcd;

constexpr double kEps = std::numeric_limits<double>::epsilon();
// A pencil or closed-loop eigenvalue this close to the stability boundary (relative, see
// boundary_distance) counts as on it. The test is deliberately tight: genuine problems have
// stable eigenvalues at 1e-13 relative distance (CAREX 2.8) or pencil eigenvalues split by
// 1e-7 (CAREX 2.4), while a boundary eigenvalue that the data put there exactly (an undamped
// unobservable mode) is computed within a few ulps. A defective boundary eigenvalue that
// rounding splits by ~sqrt(eps) is not caught here; the closed-loop eigenvalues then show
// a damping of that order.
constexpr double kBoundaryTolerance = 100 * kEps;
// [A - lambda E, B] (or [A - lambda E; Q]) with a smallest singular value below this, relative to
// the data's norm, has lost rank: the mode is uncontrollable (unobservable).
constexpr double kRankTolerance = 1e-9;

enum class Kind { kContinuous, kDiscrete };

/// (M + M') / 2 as a new matrix (assigning the expression to M itself would alias).
MatrixXd symmetric_part(const MatrixXd& M) { return 0.5 * (M + M.transpose()); }

const char* equation_name(Kind kind) { return kind == Kind::kContinuous ? "care" : "dare"; }

[[noreturn]] void fail(Kind kind, RiccatiFailure failure, const std::string& message) {
  riccati_preconditions::fail(equation_name(kind), failure, message);
}

/// The validated problem, with S and E made explicit and Q, R symmetrized.
struct Problem {
  Kind kind;
  Index n, m;
  MatrixXd A, B, Q, R, S, E;
  bool descriptor;  ///< E != I
};

Problem validate(Kind kind, const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                 const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R,
                 const Eigen::Ref<const MatrixXd>& S, const Eigen::Ref<const MatrixXd>& E) {
  const char* solver = equation_name(kind);
  riccati_preconditions::require_problem_shapes(solver, A, B, Q, R);
  const Index n = A.rows(), m = B.cols();
  if (S.size() > 0) riccati_preconditions::require_shape(solver, "S", S, n, m);
  if (E.size() > 0) riccati_preconditions::require_shape(solver, "E", E, n, n);

  Problem p{kind,
            n,
            m,
            A,
            B,
            Q,
            R,
            S.size() > 0 ? MatrixXd(S) : MatrixXd::Zero(n, m),
            E.size() > 0 ? MatrixXd(E) : MatrixXd::Identity(n, n),
            false};
  riccati_preconditions::require_symmetric(solver, "Q", p.Q);
  riccati_preconditions::require_symmetric(solver, "R", p.R);
  p.Q = symmetric_part(p.Q);
  p.R = symmetric_part(p.R);
  p.descriptor = !p.E.isIdentity(0.0);

  if (kind == Kind::kContinuous) {
    const Eigen::LLT<MatrixXd> llt(p.R);
    if (llt.info() != Eigen::Success || llt.rcond() <= m * kEps)
      fail(kind, RiccatiFailure::kRNotPositiveDefinite,
           "R is not positive definite (its Cholesky factorization fails or is singular)");
  }
  if (p.descriptor) {
    const Eigen::VectorXd sv = Eigen::JacobiSVD<MatrixXd>(p.E).singularValues();
    const double rcond = sv(n - 1) / sv(0);
    if (!(rcond > n * kEps))
      fail(kind, RiccatiFailure::kSingularE, fmt::format("E is singular (rcond = {:.3g})", rcond));
  }
  return p;
}

/// How far a (finite) eigenvalue is from the stability boundary, relative to its size, and
/// whether it lies on the stable side. `scale` is the magnitude of a typical eigenvalue of the
/// pencil (continuous time: the imaginary axis is judged relative to max(|lambda|, scale)).
struct BoundaryDistance {
  double distance;
  bool stable;
};
BoundaryDistance boundary_distance(Kind kind, std::complex<double> lambda, double scale) {
  if (kind == Kind::kContinuous)
    return {std::abs(lambda.real()) / std::max({std::abs(lambda), scale, std::numeric_limits<double>::min()}),
            lambda.real() < 0.0};
  const double r = std::abs(lambda);
  return {std::abs(r - 1.0) / std::max(1.0, r), r < 1.0};
}

/// The residual matrix and the sum of the norms of its terms (denominator of the relative residual).
struct Residual {
  MatrixXd F;
  double term_norms;
  double relative() const {
    const double f = F.norm();
    return term_norms > 0.0 ? f / term_norms : f;
  }
};

/// Gain and residual for a candidate X; nullopt when the gain's matrix (R, or R + B'XB) is singular.
struct Evaluation {
  MatrixXd K;
  Residual residual;
};

std::optional<Evaluation> evaluate(const Problem& p, const MatrixXd& X) {
  if (p.kind == Kind::kContinuous) {
    const MatrixXd XE = X * p.E;
    const MatrixXd N = XE.transpose() * p.B + p.S;  // E'XB + S
    const MatrixXd K = p.R.llt().solve(N.transpose());
    const MatrixXd AtXE = p.A.transpose() * XE;
    const MatrixXd NK = N * K;
    const MatrixXd F = symmetric_part(AtXE + AtXE.transpose() - NK + p.Q);
    return Evaluation{K, {F, p.Q.norm() + 2.0 * AtXE.norm() + NK.norm()}};
  }
  const MatrixXd XB = X * p.B;
  const MatrixXd N = p.A.transpose() * XB + p.S;  // A'XB + S
  const MatrixXd G = p.R + p.B.transpose() * XB;  // R + B'XB
  const Eigen::PartialPivLU<MatrixXd> lu(G);
  if (!(lu.rcond() > p.m * kEps)) return std::nullopt;
  const MatrixXd K = lu.solve(N.transpose());
  const MatrixXd AtXA = p.A.transpose() * X * p.A;
  const MatrixXd EtXE = p.E.transpose() * X * p.E;
  const MatrixXd NK = N * K;
  const MatrixXd F = symmetric_part(AtXA - EtXE - NK + p.Q);
  return Evaluation{K, {F, p.Q.norm() + AtXA.norm() + EtXE.norm() + NK.norm()}};
}

/// The Newton (Kleinman / Hewer) direction at X: the correction D of the closed-loop Lyapunov
/// equation with the residual on the right. nullopt when that equation cannot be solved.
std::optional<MatrixXd> newton_direction(const Problem& p, const Evaluation& e) {
  const MatrixXd Ac = p.A - p.B * e.K;
  // Ac' D E + E' D Ac = -F (continuous) or Ac' D Ac - E' D E = -F (discrete); with E != I both
  // reduce to the standard form in Ahat = Ac E^-1 and E^-T F E^-1.
  MatrixXd Ahat = Ac, Fhat = e.residual.F;
  if (p.descriptor) {
    const Eigen::PartialPivLU<MatrixXd> luEt(p.E.transpose());
    Ahat = luEt.solve(Ac.transpose()).transpose();
    Fhat = symmetric_part(luEt.solve(luEt.solve(e.residual.F).transpose()));
  }
  try {
    return p.kind == Kind::kContinuous ? lyapunov(Ahat.transpose(), Fhat) : discrete_lyapunov(Ahat.transpose(), Fhat);
  } catch (const Error&) {  // no unique correction (closed loop near the boundary)
    return std::nullopt;
  }
}

/// The step length along the Newton direction D. CARE: the exact line search of Benner & Byers
/// (1998): F(X + tD) = (1 - t) F(X) - t^2 V with V = E'D B R^-1 B' D E, so ||F(X + tD)||^2 is a
/// quartic in t, minimized on [0, 2] by sampling (t = 1 is the plain Newton step). DARE: 1.
double step_length(const Problem& p, const Evaluation& e, const MatrixXd& D) {
  if (p.kind != Kind::kContinuous) return 1.0;
  const MatrixXd DBE = p.E.transpose() * D * p.B;
  const MatrixXd V = DBE * p.R.llt().solve(DBE.transpose());
  const MatrixXd& F = e.residual.F;
  const double a = F.squaredNorm(), b = (F.array() * V.array()).sum(), c = V.squaredNorm();
  double best = c, t_best = 1.0;  // the value at t = 1
  for (int k = 0; k <= 400; ++k) {
    const double t = k / 200.0;
    const double f = (1 - t) * (1 - t) * a - 2 * (1 - t) * t * t * b + t * t * t * t * c;
    if (f < best) best = f, t_best = t;
  }
  return t_best;
}

/// Smallest singular value of [A - lambda E, B] (controllability) or [A - lambda E; C]
/// (observability) relative to the norm of the data.
double pbh_margin(const MatrixXd& A, const MatrixXd& E, const MatrixXd& BorC, std::complex<double> lambda,
                  bool columns) {
  const Index n = A.rows();
  const Eigen::MatrixXcd pencil = A.cast<std::complex<double>>() - lambda * E.cast<std::complex<double>>();
  Eigen::MatrixXcd M;
  if (columns) {
    M.resize(n, n + BorC.cols());
    M << pencil, BorC.cast<std::complex<double>>();
  } else {
    M.resize(n + BorC.rows(), n);
    M << pencil, BorC.cast<std::complex<double>>();
  }
  const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues();
  const double scale = std::max({A.norm(), E.norm(), BorC.norm(), std::numeric_limits<double>::min()});
  return sv(sv.size() - 1) / scale;
}

/// Eigenvalues of the pencil (A, E), E nonsingular.
VectorXcd pencil_eigenvalues(const MatrixXd& A, const MatrixXd& E, bool descriptor) {
  return Eigen::EigenSolver<MatrixXd>(descriptor ? MatrixXd(E.partialPivLu().solve(A)) : A, false).eigenvalues();
}

/// A - B R^-1 S' and Q - S R^-1 S' when R is invertible and the latter is positive
/// semidefinite (to rounding): the form in which detectability is judged and in which the
/// stabilizing X is known to be >= 0.
struct ReducedWeight {
  MatrixXd A, Q;
};
std::optional<ReducedWeight> weight_semidefinite(const Problem& p) {
  const Eigen::FullPivLU<MatrixXd> luR(p.R);
  if (!luR.isInvertible()) return std::nullopt;
  const MatrixXd RinvSt = luR.solve(p.S.transpose());
  ReducedWeight w{p.A - p.B * RinvSt, symmetric_part(p.Q - p.S * RinvSt)};
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eigQ(w.Q, Eigen::EigenvaluesOnly);
  if (eigQ.eigenvalues().minCoeff() < -1e3 * kEps * std::max(1.0, w.Q.norm())) return std::nullopt;
  return w;
}

/// Called when the Schur method did not deliver a stabilizing solution: finds the precondition that
/// fails (PBH test on the non-stable modes, then the boundary) and throws; `fallback` says what was
/// seen when no precondition can be blamed.
[[noreturn]] void diagnose(const Problem& p, bool boundary_seen, const std::string& fallback) {
  const double scale = std::max(p.A.norm(), p.E.norm());
  for (const auto& lambda : pencil_eigenvalues(p.A, p.E, p.descriptor)) {
    const auto d = boundary_distance(p.kind, lambda, scale);
    if (d.stable && d.distance > kBoundaryTolerance) continue;
    const double margin = pbh_margin(p.A, p.E, p.B, lambda, true);
    if (margin <= kRankTolerance)
      fail(p.kind, RiccatiFailure::kNotStabilizable,
           fmt::format("(A, B) is not stabilizable: the mode {:.6g}{:+.6g}i is uncontrollable "
                       "(PBH test: rank [A - lambda E, B] < n, smallest singular value {:.2g} relative, "
                       "tolerance {:.0e})",
                       lambda.real(), lambda.imag(), margin, kRankTolerance));
  }
  if (boundary_seen) {
    // With Q - S R^-1 S' >= 0, a boundary eigenvalue of the pencil is an unobservable mode of
    // (A - B R^-1 S', Q - S R^-1 S') on the boundary.
    if (const auto w = weight_semidefinite(p)) {
      for (const auto& lambda : pencil_eigenvalues(w->A, p.E, p.descriptor)) {
        if (boundary_distance(p.kind, lambda, scale).distance > kBoundaryTolerance) continue;
        if (pbh_margin(w->A, p.E, w->Q, lambda, false) <= kRankTolerance)
          fail(p.kind, RiccatiFailure::kNotDetectable,
               fmt::format("not detectable: the mode {:.6g}{:+.6g}i on the stability boundary is "
                           "unobservable from Q - S R^-1 S'",
                           lambda.real(), lambda.imag()));
      }
    }
    fail(p.kind, RiccatiFailure::kBoundaryEigenvalues,
         fmt::format("no stabilizing solution to working precision: {}", fallback));
  }
  fail(p.kind, RiccatiFailure::kNoStabilizingSolution, fallback);
}

lapack_logical select_stable_continuous(const double* alphar, const double*, const double* beta) {
  return *beta > 0.0 && *alphar < 0.0;
}
lapack_logical select_stable_discrete(const double* alphar, const double* alphai, const double* beta) {
  return std::hypot(*alphar, *alphai) < *beta;
}

/// A variant of the Schur method that did not deliver a stabilizing X: why, and whether an
/// eigenvalue was seen on (or within rounding of) the stability boundary. Which precondition
/// fails is asked (diagnose) only once every variant has missed: one variant's miss says
/// nothing about the data (CAREX 2.9, the Kalman filter CARE, misses balanced only).
struct Miss {
  bool boundary_seen = false;
  std::string why;
};

template <class T>
using Outcome = std::variant<T, Miss>;

/// Weight scaling (as SB02OD): Q, R, S divided by sigma = ||Q||_1 + ||R||_1 + ||S||_1 leave K
/// unchanged and divide X by sigma, so the weights no longer dwarf A, B, E in the pencil
/// (DAREX 2.4, CAREX 2.6 have weights of 1e6 and lose digits without it).
double weight_scale(const Problem& p) {
  const double q_norm = p.Q.cwiseAbs().colwise().sum().maxCoeff();
  const double r_norm = p.R.cwiseAbs().colwise().sum().maxCoeff();
  const double s_norm = p.S.cwiseAbs().colwise().sum().maxCoeff();
  const double sigma = q_norm + r_norm + s_norm;
  return sigma > 0.0 ? sigma : 1.0;
}

/// The 2n pencil L - lambda M whose stable deflating subspace holds X.
struct Pencil {
  MatrixXd L, M;
};

/// Builds the extended (2n + m) pencil of the weight-scaled problem and compresses it to 2n.
/// Working on the extended pencil needs no R^-1 (SB02OD's reason for it: a nearly singular R,
/// CAREX 2.2, is not inverted). On [x; y; u] with y = X E x and u = -K x:
///   continuous  L = [A 0 B; Q A' S; S' B' R],    M = [E 0 0; 0 -E' 0; 0 0 0]
///   discrete    L = [A 0 B; -Q E' -S; S' 0 R],   M = [E 0 0; 0 A' 0; 0 -B' 0]
/// With W = L(:, 2n+1:end) = Qw [Rw; 0], the last 2n rows of Qw' [L M] form a 2n pencil with
/// the same finite eigenvalues and deflating subspaces in x, y (Van Dooren 1981). A
/// rank-deficient W is a property of the data and is refused at once.
Pencil compressed_pencil(const Problem& p, double sigma) {
  const Index n = p.n, m = p.m, n2 = 2 * n, N = n2 + m;
  MatrixXd LM = MatrixXd::Zero(N, 2 * n2);  // [L(:, 1:2n)  M(:, 1:2n)]
  MatrixXd W(N, m);                         // L(:, 2n+1:end); M is zero there
  auto L = LM.leftCols(n2);
  auto M = LM.rightCols(n2);
  L.topLeftCorner(n, n) = p.A;
  M.topLeftCorner(n, n) = p.E;
  L.bottomLeftCorner(m, n) = p.S.transpose() / sigma;
  W.topRows(n) = p.B;
  W.bottomRows(m) = p.R / sigma;
  if (p.kind == Kind::kContinuous) {
    L.block(n, 0, n, n) = p.Q / sigma;
    L.block(n, n, n, n) = p.A.transpose();
    L.block(n2, n, m, n) = p.B.transpose();
    M.block(n, n, n, n) = -p.E.transpose();
    W.middleRows(n, n) = p.S / sigma;
  } else {
    L.block(n, 0, n, n) = -p.Q / sigma;
    L.block(n, n, n, n) = p.E.transpose();
    M.block(n, n, n, n) = p.A.transpose();
    M.block(n2, n, m, n) = -p.B.transpose();
    W.middleRows(n, n) = -p.S / sigma;
  }
  const Eigen::HouseholderQR<MatrixXd> qr(W);
  const double wmax = W.cwiseAbs().maxCoeff();
  for (Index k = 0; k < m; ++k) {
    if (!(std::abs(qr.matrixQR()(k, k)) > N * kEps * wmax)) {
      if (p.kind == Kind::kContinuous)
        fail(p.kind, RiccatiFailure::kRNotPositiveDefinite, "[B; S; R] is rank deficient");
      fail(p.kind, RiccatiFailure::kSingularClosedLoopR,
           "[B; -S; R] is rank deficient, so R + B'XB is singular for every X");
    }
  }
  LM.applyOnTheLeft(qr.householderQ().transpose());
  return {LM.block(m, 0, n2, n2), LM.block(m, n2, n2, n2)};
}

/// A pencil eigenvalue within 100 eps of the boundary is only noted, not refused: CAREX 2.8
/// (eps = 1e-7) has a stabilizing solution whose closed loop is 5e-15 from the axis, so its
/// Hamiltonian eigenvalues are too. The closed loop (verify_stabilizing) decides.
bool pencil_boundary_seen(const Problem& p, const Eigen::VectorXd& alphar, const Eigen::VectorXd& alphai,
                          const Eigen::VectorXd& beta, double pencil_scale) {
  for (Index k = 0; k < beta.size(); ++k) {
    if (beta(k) <= 0.0) continue;  // infinite eigenvalue: unstable side, far from the boundary
    const std::complex<double> lambda(alphar(k) / beta(k), alphai(k) / beta(k));
    if (boundary_distance(p.kind, lambda, pencil_scale).distance <= kBoundaryTolerance) return true;
  }
  return false;
}

/// An orthonormal basis U (2n x n) of the stable deflating subspace, in the coordinates of the
/// unbalanced pencil, and the note on pencil eigenvalues near the boundary (empty if none): a
/// later miss is then blamed on the boundary (CAREX 2.6 as eps -> 0).
struct StableSubspace {
  MatrixXd U;
  std::string boundary_note;
};

/// Balancing (optional, LAPACK dggbal) and ordered QZ (dgges with a stable-half select
/// function).
Outcome<StableSubspace> stable_subspace(const Problem& p, Pencil pencil, bool balance) {
  const Index n = p.n, n2 = 2 * n;
  MatrixXd& Lr = pencil.L;
  MatrixXd& Mr = pencil.M;
  const char job = balance ? 'B' : 'N';
  lapack_int ilo = 1, ihi = static_cast<lapack_int>(n2);
  Eigen::VectorXd lscale(n2), rscale(n2);
  if (LAPACKE_dggbal(LAPACK_COL_MAJOR, job, n2, Lr.data(), n2, Mr.data(), n2, &ilo, &ihi, lscale.data(),
                     rscale.data()) != 0)
    return Miss{false, "balancing the pencil (dggbal) failed"};

  const double pencil_scale = Lr.norm() / std::max(Mr.norm(), std::numeric_limits<double>::min());
  const double l_norm = Lr.norm(), m_norm = Mr.norm();
  lapack_int sdim = 0;
  Eigen::VectorXd alphar(n2), alphai(n2), beta(n2);
  MatrixXd Z(n2, n2);
  const lapack_int info = LAPACKE_dgges(
      LAPACK_COL_MAJOR, 'N', 'V', 'S', p.kind == Kind::kContinuous ? select_stable_continuous : select_stable_discrete,
      n2, Lr.data(), n2, Mr.data(), n2, &sdim, alphar.data(), alphai.data(), beta.data(), nullptr, 1, Z.data(), n2);
  if (info < 0 || (info > 0 && info <= n2))
    return Miss{false, fmt::format("the QZ algorithm failed (dgges info {})", info)};

  // A singular pencil (det(L - lambda M) = 0 for all lambda) shows as alpha = beta = 0.
  for (Index k = 0; k < n2; ++k)
    if (std::hypot(alphar(k), alphai(k)) <= 10 * n2 * kEps * l_norm && beta(k) <= 10 * n2 * kEps * m_norm)
      return Miss{false, "the extended pencil is singular: the equation has no unique solution"};
  const bool boundary = pencil_boundary_seen(p, alphar, alphai, beta, pencil_scale);
  const std::string note =
      boundary ? fmt::format("the {} pencil has eigenvalues on the {} (to a relative {:.0e}); ",
                             p.kind == Kind::kContinuous ? "Hamiltonian" : "symplectic",
                             p.kind == Kind::kContinuous ? "imaginary axis" : "unit circle", kBoundaryTolerance)
               : "";
  if (info > 0)  // n2 + 2: reordering failed; n2 + 3: roundoff moved eigenvalues across the boundary
    return Miss{boundary, note + fmt::format("reordering the generalized Schur form failed (dgges info {})", info)};
  if (sdim != n)
    return Miss{boundary, note + fmt::format("the pencil has {} stable eigenvalues, expected n = {}", sdim, n)};

  MatrixXd U = Z.leftCols(n);
  if (balance) LAPACKE_dggbak(LAPACK_COL_MAJOR, job, 'R', n2, ilo, ihi, lscale.data(), rscale.data(), n, U.data(), n2);
  // Balancing scaled Z's rows: orthonormalize again, so that rcond(U1) measures the graph.
  return StableSubspace{Eigen::HouseholderQR<MatrixXd>(U).householderQ() * MatrixXd::Identity(n2, n), note};
}

/// X from the stable basis [U1; U2]: X E U1 = U2, i.e. (E U1)' X = U2' for symmetric X, by an
/// LU solve (no inverse), symmetrized and scaled back by sigma. rcond(U1) is reported.
struct Graph {
  MatrixXd X;
  double rcond;
};
Outcome<Graph> graph_solution(const Problem& p, const MatrixXd& U, double sigma) {
  const MatrixXd U1 = U.topRows(p.n), U2 = U.bottomRows(p.n);
  const Eigen::PartialPivLU<MatrixXd> luU1(U1);
  const double rcond = luU1.rcond();
  if (!(rcond > kEps))
    return Miss{false,
                fmt::format("the stable deflating subspace is not a graph: U11 is singular (rcond = {:.3g})", rcond)};
  const MatrixXd X = p.descriptor ? MatrixXd((p.E * U1).transpose().partialPivLu().solve(U2.transpose()))
                                  : MatrixXd(luU1.transpose().solve(U2.transpose()));
  return Graph{symmetric_part(X) * sigma, rcond};
}

// Newton refinement runs only above this relative residual: below it the Schur solution is
// already at the level of SB02OD's and a step would cost as much as the solve for small n.
constexpr double kRefineAbove = 1e-14;

/// Newton (Kleinman / Hewer) refinement with the CARE's exact line search: at most `steps`
/// steps, each kept only if it lowers the true relative residual (recomputed from the data, not
/// predicted by the model), stopping at the first that does not or below kRefineAbove.
void refine(const Problem& p, MatrixXd& X, Evaluation& e, int steps) {
  for (int step = 0; step < steps && e.residual.relative() > kRefineAbove; ++step) {
    const auto D = newton_direction(p, e);
    if (!D) return;
    MatrixXd X1 = symmetric_part(X + step_length(p, e, *D) * *D);
    auto e1 = evaluate(p, X1);
    if (!e1 || !(e1->residual.relative() < e.residual.relative())) return;
    X = std::move(X1);
    e = std::move(*e1);
  }
}

/// Eigenvalues of E^-1 (A - B K) with LAPACK's error bound for each, eps ||Ac||_F / s(lambda)
/// (dgeevx, s the reciprocal condition number; LAPACK Users' Guide, section 4.8).
struct ClosedLoop {
  VectorXcd eigenvalues;
  Eigen::VectorXd error_bound;
};
ClosedLoop closed_loop(const Problem& p, const MatrixXd& K) {
  MatrixXd Ac = p.A - p.B * K;
  if (p.descriptor) Ac = p.E.partialPivLu().solve(Ac);
  const Index n = p.n;
  Eigen::VectorXd wr(n), wi(n), scale(n), rconde(n), rcondv(n);
  MatrixXd vl(n, n), vr(n, n);
  lapack_int ilo = 0, ihi = 0;
  double abnrm = 0;
  const double ac_norm = Ac.norm();
  const lapack_int info =
      LAPACKE_dgeevx(LAPACK_COL_MAJOR, 'N', 'V', 'V', 'E', n, Ac.data(), n, wr.data(), wi.data(), vl.data(), n,
                     vr.data(), n, &ilo, &ihi, scale.data(), &abnrm, rconde.data(), rcondv.data());
  ClosedLoop c{VectorXcd(n), Eigen::VectorXd(n)};
  for (Index k = 0; k < n; ++k) {
    c.eigenvalues(k) = {wr(k), wi(k)};
    c.error_bound(k) =
        info == 0 && rconde(k) > 0.0 ? kEps * ac_norm / rconde(k) : std::numeric_limits<double>::infinity();
  }
  return c;
}

/// Whether X, which solves the equation to `e`'s residual, is the stabilizing solution.
/// Two independent tests, so that a wrong X cannot be returned:
/// * every closed-loop eigenvalue is on the stable side, and not within rounding of the
///   boundary: closer than 100 eps relative (kBoundaryTolerance) counts only when the
///   eigenvalue's own error bound certifies the distance (CAREX 2.8 at eps = 1e-7 keeps a true
///   margin of 5e-15, four times its bound; a defective eigenvalue has no useful bound and the
///   flat test alone judges it);
/// * with R > 0 and Q - S R^-1 S' >= 0 the stabilizing X is >= 0 (it is the Gramian of the
///   closed loop driven by that weight), so an X with a negative eigenvalue beyond rounding is
///   another solution of the equation whose closed loop only looks stable (SB02OD's X for CAREX
///   2.8 at eps = 1e-8 has the eigenvalue -0.016 and closed-loop eigenvalues 1e-16 from the axis).
std::optional<Miss> verify_stabilizing(const Problem& p, const MatrixXd& X, const ClosedLoop& c) {
  const double scale = std::max(p.A.norm(), p.E.norm());
  for (Index k = 0; k < c.eigenvalues.size(); ++k) {
    const std::complex<double> lambda = c.eigenvalues(k);
    const auto d = boundary_distance(p.kind, lambda, scale);
    const double margin = p.kind == Kind::kContinuous ? std::abs(lambda.real()) : std::abs(1.0 - std::abs(lambda));
    if (d.distance <= kBoundaryTolerance && !(margin > c.error_bound(k)))
      return Miss{true, fmt::format("the closed-loop eigenvalue {:.6g}{:+.6g}i is within rounding of the boundary "
                                    "(distance {:.2g}, error bound {:.2g})",
                                    lambda.real(), lambda.imag(), margin, c.error_bound(k))};
    if (!d.stable)
      return Miss{false, fmt::format("the closed loop has the unstable eigenvalue {:.6g}{:+.6g}i", lambda.real(),
                                     lambda.imag())};
  }
  if (const auto w = weight_semidefinite(p); w) {
    const double x_min = Eigen::SelfAdjointEigenSolver<MatrixXd>(X, Eigen::EigenvaluesOnly).eigenvalues()(0);
    if (x_min < -std::sqrt(kEps) * std::max(X.norm(), std::numeric_limits<double>::min()))
      return Miss{true, fmt::format("X has the eigenvalue {:.3g} although Q - S R^-1 S' >= 0: it is not the "
                                    "stabilizing solution (its closed loop is stable only within rounding)",
                                    x_min)};
  }
  return std::nullopt;
}

/// One variant of the Schur method, each stage in order: weight scaling, compressed extended
/// pencil, (balanced) ordered QZ, graph X, Newton refinement, verification.
Outcome<RiccatiSolution> solve_once(const Problem& p, bool balance, int refinement_steps) {
  const double sigma = weight_scale(p);
  auto subspace = stable_subspace(p, compressed_pencil(p, sigma), balance);
  if (auto* miss = std::get_if<Miss>(&subspace)) return *miss;
  const StableSubspace& u = std::get<StableSubspace>(subspace);
  const auto blamed = [&u](Miss miss) {
    if (!u.boundary_note.empty()) miss = Miss{true, u.boundary_note + miss.why};
    return miss;
  };
  auto graph = graph_solution(p, u.U, sigma);
  if (auto* miss = std::get_if<Miss>(&graph)) return blamed(*miss);
  Graph& g = std::get<Graph>(graph);

  auto e = evaluate(p, g.X);
  if (!e) fail(p.kind, RiccatiFailure::kSingularClosedLoopR, "R + B'XB is singular at the Schur solution");
  refine(p, g.X, *e, refinement_steps);
  ClosedLoop c = closed_loop(p, e->K);
  if (auto miss = verify_stabilizing(p, g.X, c)) return blamed(*miss);

  RiccatiSolution s;
  s.closed_loop_eigenvalues = std::move(c.eigenvalues);
  s.X = std::move(g.X);
  s.K = std::move(e->K);
  s.relative_residual = e->residual.relative();
  s.rcond = g.rcond;
  s.method = RiccatiMethod::kSchur;
  return s;
}

// Above this relative residual the other balancing variant is solved too and the better result
// kept: 10 n eps, the level of a backward-stable solve of order n, and at least SB02OD's 1e-14.
// Balancing rescues CAREX 2.1 and DAREX 2.3 but leaves CAREX 2.2 (eps = 1e-8) at 2e-13 and
// CAREX 2.4 (eps = 1e-10) at 3e-14 where the plain pencil reaches 1.5e-14 and 1.1e-16; the
// n-dependence spares a second QZ on large well-solved problems (2e-14 ... 9e-14 at n = 20 ... 100).
double retry_residual(Index n) { return std::max(kRefineAbove, 10.0 * static_cast<double>(n) * kEps); }

/// The Schur method: balanced first (unless options.balance is false), then unbalanced when the
/// first misses or ends above retry_residual; the lower residual wins. When every variant
/// misses, diagnose names the failing precondition.
RiccatiSolution solve(const Problem& p, const RiccatiOptions& options) {
  std::optional<RiccatiSolution> best;
  std::optional<Miss> miss;
  for (const bool balance : {true, false}) {
    if (balance && !options.balance) continue;
    auto r = solve_once(p, balance, options.refinement_steps);
    if (auto* s = std::get_if<RiccatiSolution>(&r)) {
      if (!best || s->relative_residual < best->relative_residual) best = std::move(*s);
      if (best->relative_residual <= retry_residual(p.n)) break;
    } else if (!miss) {
      miss = std::get<Miss>(r);
    } else {
      miss->boundary_seen = miss->boundary_seen || std::get<Miss>(r).boundary_seen;
    }
  }
  if (best) return *best;
  diagnose(p, miss->boundary_seen, miss->why);
}

// The doubling result is returned without trying QZ when its relative residual is at most
// retry_residual(n), the level at which the QZ path accepts its own first variant (max(1e-14,
// 10 n eps): SB02OD's level on well-conditioned problems, and that of a backward-stable solve of
// order n). A flat 1e-14 sent the CARE at n >= 20 to QZ for nothing: its doubling result is at
// 1.6e-14 (n = 20) ... 9.5e-14 (n = 100), QZ's at 2.1e-14 ... 9.2e-14, SB02OD's at 1.5e-13 ...
// 1.3e-12 (bench_riccati). Above it QZ runs and the better one is kept.
// A verified doubling solution (strictly stable closed loop) is still returned below this
// residual when the QZ path refuses the problem.
constexpr double kDoublingFallback = 1e-10;

bool doubling_applies(const Problem& p) {
  if (p.descriptor) return false;
  const Eigen::LLT<MatrixXd> llt(p.R);
  return llt.info() == Eigen::Success && llt.rcond() > p.m * kEps;
}

/// The default path: doubling where it applies, verified; QZ otherwise or when its residual is
/// not at SB02OD's level (the better of the two is kept).
RiccatiSolution solve_paths(const Problem& p, const RiccatiOptions& options) {
  if (options.method == RiccatiMethod::kSchur) return solve(p, options);
  const bool applies = doubling_applies(p);
  if (options.method == RiccatiMethod::kDoubling && !applies)
    fail(p.kind, RiccatiFailure::kNoStabilizingSolution, "the doubling method needs E = I and R > 0");
  if (!applies) return solve(p, options);
  const auto eq = p.kind == Kind::kContinuous ? doubling::Equation::kContinuous : doubling::Equation::kDiscrete;
  doubling::Attempt a = doubling::solve_any_size(eq, p.A, p.B, p.Q, p.R, p.S);
  if (a.ok && a.solution.relative_residual <= retry_residual(p.n)) return std::move(a.solution);
  if (options.method == RiccatiMethod::kDoubling) {
    if (a.ok && a.solution.relative_residual <= kDoublingFallback) return std::move(a.solution);
    fail(p.kind, a.ok ? RiccatiFailure::kNoStabilizingSolution : a.failure,
         a.ok ? fmt::format("doubling: relative residual {:.3g}", a.solution.relative_residual) : "doubling: " + a.why);
  }
  try {
    RiccatiSolution q = solve(p, options);
    if (a.ok && a.solution.relative_residual < q.relative_residual) return std::move(a.solution);
    return q;
  } catch (const RiccatiError&) {
    if (a.ok && a.solution.relative_residual <= kDoublingFallback) return std::move(a.solution);
    throw;
  }
}

// No X with a relative residual above this is returned.
constexpr double kMaxResidual = 1e-10;

RiccatiSolution solve_auto(const Problem& p, const RiccatiOptions& options) {
  RiccatiSolution s = solve_paths(p, options);
  if (!(s.relative_residual <= kMaxResidual))
    fail(p.kind, RiccatiFailure::kIllConditioned,
         fmt::format("ill-conditioned: the stabilizing solution found has a relative residual of {:.3g} (above "
                     "{:.0e}) after refinement, rcond {:.3g}",
                     s.relative_residual, kMaxResidual, s.rcond));
  return s;
}

}  // namespace

RiccatiSolution care(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                     const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                     const RiccatiOptions& options) {
  return solve_auto(validate(Kind::kContinuous, A, B, Q, R, S, E), options);
}

RiccatiSolution dare(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                     const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                     const RiccatiOptions& options) {
  return solve_auto(validate(Kind::kDiscrete, A, B, Q, R, S, E), options);
}

namespace {
Residual residual_for(Kind kind, const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                      const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R,
                      const Eigen::Ref<const MatrixXd>& S, const Eigen::Ref<const MatrixXd>& E,
                      const Eigen::Ref<const MatrixXd>& X) {
  const Problem p = validate(kind, A, B, Q, R, S, E);
  riccati_preconditions::require_shape(equation_name(kind), "X", X, p.n, p.n);
  auto e = evaluate(p, X);
  if (!e) fail(kind, RiccatiFailure::kSingularClosedLoopR, "R + B'XB is singular at the given X");
  return std::move(e->residual);
}
}  // namespace

Eigen::MatrixXd care_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X) {
  return residual_for(Kind::kContinuous, A, B, Q, R, S, E, X).F;
}

Eigen::MatrixXd dare_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X) {
  return residual_for(Kind::kDiscrete, A, B, Q, R, S, E, X).F;
}

double care_relative_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X) {
  return residual_for(Kind::kContinuous, A, B, Q, R, S, E, X).relative();
}

double dare_relative_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X) {
  return residual_for(Kind::kDiscrete, A, B, Q, R, S, E, X).relative();
}

}  // namespace sdtk
