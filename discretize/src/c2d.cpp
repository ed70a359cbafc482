#include "sdtk/discretize/c2d.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/model/enum_names.h"

namespace sdtk {

namespace {

using Eigen::MatrixXd;

void require_continuous(const StateSpace& sys, double Ts, const char* what) {
  sys.validate(what);
  if (sys.is_discrete())
    throw InputError(fmt::format("{}: already discrete (Ts = {} s); c2d needs a continuous system", what, sys.Ts));
  if (!std::isfinite(Ts) || Ts <= 0.0)
    throw InputError(fmt::format("{}: sample period Ts = {} s must be positive and finite", what, Ts));
}

/// The bilinear map s = alpha (z - 1)/(z + 1): alpha = 2/T, or w/tan(wT/2) when prewarped.
double bilinear_alpha(double Ts, C2dMethod method, const C2dOptions& options) {
  if (method != C2dMethod::kPrewarp) return 2.0 / Ts;
  const double w = options.prewarp_rad_s;
  if (!std::isfinite(w) || w <= 0.0 || w * Ts / 2.0 >= std::numbers::pi / 2.0)
    throw InputError(
        fmt::format("prewarp frequency {} rad/s must be positive and below the Nyquist frequency pi/Ts = {} rad/s", w,
                    std::numbers::pi / Ts));
  return w / std::tan(w * Ts / 2.0);
}

/// LU of a matrix that must be invertible for the map; `why` names the condition.
Eigen::PartialPivLU<MatrixXd> invertible(const MatrixXd& M, const std::string& why) {
  Eigen::PartialPivLU<MatrixXd> lu(M);
  const double scale = std::max(1.0, M.cwiseAbs().maxCoeff());
  const double rcond = M.rows() == 0 ? 1.0 : lu.rcond();
  if (!(rcond > 1e3 * std::numeric_limits<double>::epsilon()) || !std::isfinite(scale))
    throw DiscretizeError(fmt::format("{} (reciprocal condition {:.3g})", why, rcond));
  return lu;
}

/// s = alpha (z-1)/(z+1) with the balanced realization
///   Ad = (aI - A)^-1 (aI + A), Bd = sqrt(2a) (aI - A)^-1 B, Cd = sqrt(2a) C (aI - A)^-1,
///   Dd = D + C (aI - A)^-1 B.
StateSpace bilinear(const StateSpace& sys, double alpha, double Ts) {
  const auto n = sys.states();
  const MatrixXd I = MatrixXd::Identity(n, n);
  const auto lu = invertible(
      alpha * I - sys.A, fmt::format("bilinear map: alpha I - A is singular (A has an eigenvalue at {} 1/s)", alpha));
  const MatrixXd M = lu.solve(I);
  const MatrixXd MB = M * sys.B;
  const double root = std::sqrt(2.0 * alpha);
  return {M * (alpha * I + sys.A), root * MB, root * sys.C * M, sys.D + sys.C * MB, Ts};
}

StateSpace inverse_bilinear(const StateSpace& sys, double alpha) {
  const auto n = sys.states();
  const MatrixXd I = MatrixXd::Identity(n, n);
  const auto lu = invertible(sys.A + I, "inverse bilinear map: Ad + I is singular (Ad has an eigenvalue at -1)");
  const MatrixXd P = lu.solve(I);
  const MatrixXd PB = P * sys.B;
  const double root = std::sqrt(2.0 * alpha);
  return {alpha * (sys.A - I) * P, root * PB, root * sys.C * P, sys.D - sys.C * PB, 0.0};
}

StateSpace triangle_hold(const StateSpace& sys, double Ts) {
  const auto n = sys.states(), m = sys.inputs();
  MatrixXd M = MatrixXd::Zero(n + 2 * m, n + 2 * m);
  M.topLeftCorner(n, n) = sys.A * Ts;
  M.block(0, n, n, m) = sys.B * Ts;
  M.block(n, n + m, m, m).setIdentity();
  const MatrixXd E = matrix_exponential(M);
  const MatrixXd Phi = E.topLeftCorner(n, n);
  const MatrixXd G1 = E.block(0, n, n, m);
  const MatrixXd G2 = E.block(0, n + m, n, m);
  return {Phi, G1 + (Phi - MatrixXd::Identity(n, n)) * G2, sys.C, sys.D + sys.C * G2, Ts};
}

StateSpace impulse_invariant(const StateSpace& sys, double Ts) {
  if (sys.D.cwiseAbs().maxCoeff() > 0.0)
    throw InputError("impulse invariant discretization needs D = 0 (the impulse response of D is a Dirac)");
  const MatrixXd Phi = matrix_exponential(sys.A * Ts);
  return {Phi, Ts * Phi * sys.B, sys.C, Ts * sys.C * sys.B, Ts};
}

/// s = (z - 1)/(T z): Ad = M, Bd = T M B, Cd = C M, Dd = D + T C M B with M = (I - A T)^-1.
StateSpace backward_euler(const StateSpace& sys, double Ts) {
  const auto n = sys.states();
  const MatrixXd I = MatrixXd::Identity(n, n);
  const auto lu =
      invertible(I - Ts * sys.A,
                 fmt::format("backward Euler: I - A Ts is singular (A has an eigenvalue at 1/Ts = {} 1/s)", 1.0 / Ts));
  const MatrixXd M = lu.solve(I);
  return {M, Ts * M * sys.B, sys.C * M, sys.D + Ts * sys.C * M * sys.B, Ts};
}

/// Relative degree of a SISO system: 0 when D != 0, else the first k with C A^(k-1) B
/// nonzero relative to |C| |A|^(k-1) |B|; n + 1 when every Markov parameter vanishes.
int relative_degree(const StateSpace& sys) {
  if (std::abs(sys.D(0, 0)) > 0.0) return 0;
  const double normA = std::max(sys.A.norm(), 1e-300), scale = sys.C.norm() * sys.B.norm();
  MatrixXd v = sys.B;
  double power = 1.0;
  for (int k = 1; k <= sys.states(); ++k) {
    if (std::abs((sys.C * v)(0, 0)) > 1e-11 * scale * power) return k;
    v = sys.A * v;
    power *= normA;
  }
  return sys.states() + 1;
}

/// Roots as (complex pairs, reals): a root with |im| <= 1e-10 |root| counts as real.
struct SplitRoots {
  std::vector<std::complex<double>> pairs;  ///< one member (im > 0) per pair
  std::vector<double> reals;
};
SplitRoots split_roots(const std::vector<std::complex<double>>& roots) {
  SplitRoots r;
  for (const auto& x : roots) {
    if (std::abs(x.imag()) <= 1e-10 * std::max(1.0, std::abs(x))) r.reals.push_back(x.real());
    else if (x.imag() > 0.0) r.pairs.push_back(x);
  }
  return r;
}

/// Series connection of real sections prod (z - zeros)/(z - poles) times gain, in block
/// lower-triangular form: the poles stay on the diagonal blocks, so they are as accurate
/// as the mapped values. Needs as many zeros as poles, or one fewer (strictly proper).
StateSpace cascade(const std::vector<std::complex<double>>& pole_list,
                   const std::vector<std::complex<double>>& zero_list, double gain, double Ts) {
  auto p = split_roots(pole_list), z = split_roots(zero_list);
  struct Section {
    MatrixXd A, b, c;
    double d;
  };
  std::vector<Section> sections;
  // A 2x2 section with den(z) = det(zI - A), numerator n2 z^2 + n1 z + n0 (n2 = 0 or 1),
  // b = [0; 1]: H = n2 + (c1 A12 + c2 (z - A11))/den.
  auto second_order = [&](const MatrixXd& A, double n2, double n1, double n0) {
    const double a1 = -A.trace(), a0 = A.determinant();
    const double beta1 = n1 - n2 * a1, beta0 = n0 - n2 * a0;
    MatrixXd c(1, 2);
    c << (beta0 + beta1 * A(0, 0)) / A(0, 1), beta1;
    sections.push_back({A, (MatrixXd(2, 1) << 0, 1).finished(), c, n2});
  };
  auto take_zero_pair = [&](double& n1, double& n0) {
    if (!z.pairs.empty()) {
      const auto q = z.pairs.back();
      z.pairs.pop_back();
      n1 = -2.0 * q.real();
      n0 = std::norm(q);
    } else {
      const double q1 = z.reals.back();
      z.reals.pop_back();
      const double q2 = z.reals.back();
      z.reals.pop_back();
      n1 = -(q1 + q2);
      n0 = q1 * q2;
    }
  };
  auto rotation = [](std::complex<double> q) {
    return (MatrixXd(2, 2) << q.real(), q.imag(), -q.imag(), q.real()).finished();
  };
  // One zero fewer than poles: one strictly proper section, 1/(z - a) for a real pole a,
  // else (z - q)/((z - p)(z - conj p)) with a real zero q (there is one: n - 1 is odd).
  if (zero_list.size() + 1 == pole_list.size()) {
    if (!p.reals.empty()) {
      sections.push_back({MatrixXd::Constant(1, 1, p.reals.back()), MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1), 0.0});
      p.reals.pop_back();
    } else {
      second_order(rotation(p.pairs.back()), 0.0, 1.0, -z.reals.back());
      p.pairs.pop_back();
      z.reals.pop_back();
    }
  }
  for (const auto& q : p.pairs) {
    double n1, n0;
    take_zero_pair(n1, n0);
    second_order(rotation(q), 1.0, n1, n0);
  }
  // Real poles take real zeros one by one; a remaining complex zero pair goes with two.
  while (!p.reals.empty()) {
    if (!z.reals.empty()) {
      const double a = p.reals.back(), q = z.reals.back();
      p.reals.pop_back();
      z.reals.pop_back();
      sections.push_back({MatrixXd::Constant(1, 1, a), MatrixXd::Ones(1, 1), MatrixXd::Constant(1, 1, a - q), 1.0});
    } else {
      const double a1 = p.reals.back();
      p.reals.pop_back();
      const double a2 = p.reals.back();
      p.reals.pop_back();
      double n1, n0;
      take_zero_pair(n1, n0);
      second_order((MatrixXd(2, 2) << a1, 1.0, 0.0, a2).finished(), 1.0, n1, n0);
    }
  }
  int n = 0;
  for (const auto& s : sections) n += static_cast<int>(s.A.rows());
  StateSpace out{MatrixXd::Zero(n, n), MatrixXd::Zero(n, 1), MatrixXd::Zero(1, n), MatrixXd::Constant(1, 1, gain), Ts};
  // Signal flow u -> section 1 -> ... -> y: each section's input is the previous output.
  MatrixXd c_prev = MatrixXd::Zero(1, 0);  // previous output = c_prev x + d_prev u
  double d_prev = 1.0;
  int offset = 0;
  for (const auto& s : sections) {
    const auto k = s.A.rows();
    out.A.block(offset, offset, k, k) = s.A;
    out.A.block(offset, 0, k, offset) = s.b * c_prev;
    out.B.middleRows(offset, k) = s.b * d_prev;
    MatrixXd c_next = MatrixXd::Zero(1, offset + k);
    c_next.leftCols(offset) = s.d * c_prev;
    c_next.rightCols(k) = s.c;
    c_prev = c_next;
    d_prev *= s.d;
    offset += static_cast<int>(k);
  }
  out.C = gain * c_prev;
  out.D(0, 0) = gain * d_prev;
  return out;
}

StateSpace matched_zero_pole(const StateSpace& sys, double Ts) {
  if (sys.inputs() != 1 || sys.outputs() != 1)
    throw InputError(
        fmt::format("c2d matched: pole-zero matching is SISO only; the system has {} inputs and {} outputs",
                    sys.inputs(), sys.outputs()));
  const auto n = sys.states();
  const Eigen::VectorXcd p = poles(sys), z = siso_zeros(sys);
  const int r = static_cast<int>(n - z.size());
  const double tiny = 1e-9 * std::max(1.0, sys.A.cwiseAbs().maxCoeff());
  // Low-frequency asymptote H(s) ~ k0 s^-k with k = (#poles at 0) - (#zeros at 0).
  auto at_zero = [&](const Eigen::VectorXcd& v) {
    return static_cast<int>(std::count_if(v.begin(), v.end(), [&](auto x) { return std::abs(x) <= tiny; }));
  };
  const int k = at_zero(p) - at_zero(z);
  // k0 from one evaluation at a point away from every pole and zero.
  double radius = 1.0;
  for (const auto& x : p) radius = std::max(radius, 2.0 * std::abs(x));
  for (const auto& x : z) radius = std::max(radius, 2.0 * std::abs(x));
  const std::complex<double> s0(0.0, radius);
  std::complex<double> high = transfer_at(sys, s0)(0, 0);  // = g prod(s0 - z)/prod(s0 - p)
  for (const auto& x : p) high *= (s0 - x);
  for (const auto& x : z) high /= (s0 - x);
  const double g = high.real();
  if (std::abs(g) == 0.0) throw DiscretizeError("c2d matched: the transfer function is identically zero");
  std::complex<double> k0 = g, kd = 1.0;  // kd: the discrete asymptote for unit gain
  std::vector<std::complex<double>> pd, zd;
  for (const auto& x : p) {
    pd.push_back(std::exp(x * Ts));
    if (std::abs(x) > tiny) k0 /= -x, kd /= (1.0 - pd.back());
  }
  for (const auto& x : z) {
    zd.push_back(std::exp(x * Ts));
    if (std::abs(x) > tiny) k0 *= -x, kd *= (1.0 - zd.back());
  }
  for (int i = 0; i + 1 < r; ++i) zd.emplace_back(-1.0, 0.0), kd *= 2.0;
  // Discrete asymptote ((z - 1)/T)^k H_d(z) -> gd kd T^-k as z -> 1.
  kd *= std::pow(Ts, -k);
  if (!(std::abs(kd) > 0.0) || !std::isfinite(std::abs(kd)))
    throw DiscretizeError("c2d matched: a mapped zero at z = 1 makes the discrete DC gain zero");
  return cascade(pd, zd, (k0 / kd).real(), Ts);
}

}  // namespace

namespace {

constexpr EnumNames<C2dMethod, 8> kC2dMethodNames{{{C2dMethod::kZoh, "zoh"},
                                                   {C2dMethod::kFoh, "foh"},
                                                   {C2dMethod::kTustin, "tustin"},
                                                   {C2dMethod::kPrewarp, "prewarp"},
                                                   {C2dMethod::kMatched, "matched"},
                                                   {C2dMethod::kImpulse, "impulse"},
                                                   {C2dMethod::kEuler, "euler"},
                                                   {C2dMethod::kBackwardEuler, "backward-euler"}}};

}  // namespace

const char* to_string(C2dMethod method) { return enum_name(kC2dMethodNames, method); }

const std::vector<C2dMethod>& all_c2d_methods() {
  static const std::vector<C2dMethod> all = [] {
    std::vector<C2dMethod> v;
    for (const auto& e : kC2dMethodNames) v.push_back(e.value);
    return v;
  }();
  return all;
}

C2dMethod c2d_method_from_string(const std::string& name) {
  return parse_enum(kC2dMethodNames, name, "discretization method");
}

ZohMatrices zoh_matrices(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B, double Ts) {
  if (A.rows() != A.cols() || B.rows() != A.rows())
    throw InputError(fmt::format("zoh: A is {}x{} and B {}x{}; A must be square with B's rows", A.rows(), A.cols(),
                                 B.rows(), B.cols()));
  if (!std::isfinite(Ts) || Ts < 0.0) throw InputError(fmt::format("zoh: Ts = {} s must be finite and >= 0", Ts));
  const auto n = A.rows(), m = B.cols();
  MatrixXd M = MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * Ts;
  M.topRightCorner(n, m) = B * Ts;
  const MatrixXd E = matrix_exponential(M);
  if (!E.allFinite())
    throw DiscretizeError(
        fmt::format("zoh: the matrix exponential exp([A B; 0 0] Ts) at Ts = {} s overflowed "
                    "(largest |A| entry {:.3g}): no finite discrete system",
                    Ts, A.size() ? A.cwiseAbs().maxCoeff() : 0.0));
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

namespace {

/// Every map's result is checked here, so that no command writes a NaN or Inf system.
StateSpace finite_result(StateSpace s, const char* command, C2dMethod method) {
  for (const auto& [name, m] : {std::pair{"A", &s.A}, std::pair{"B", &s.B}, std::pair{"C", &s.C}, std::pair{"D", &s.D}})
    if (!m->allFinite())
      throw DiscretizeError(fmt::format("{} {}: the {} matrix of the result is not finite (the map overflowed)",
                                        command, to_string(method), name));
  return s;
}

StateSpace c2d_any(const StateSpace& sys, double Ts, C2dMethod method, const C2dOptions& options);
StateSpace d2c_any(const StateSpace& sys, C2dMethod method, const C2dOptions& options);

}  // namespace

StateSpace c2d(const StateSpace& sys, double Ts, C2dMethod method, const C2dOptions& options) {
  return finite_result(c2d_any(sys, Ts, method, options), "c2d", method);
}

StateSpace d2c(const StateSpace& sys, C2dMethod method, const C2dOptions& options) {
  return finite_result(d2c_any(sys, method, options), "d2c", method);
}

namespace {

StateSpace c2d_any(const StateSpace& sys, double Ts, C2dMethod method, const C2dOptions& options) {
  require_continuous(sys, Ts, "c2d");
  const auto n = sys.states();
  switch (method) {
    case C2dMethod::kZoh: {
      auto [Ad, Bd] = zoh_matrices(sys.A, sys.B, Ts);
      return {std::move(Ad), std::move(Bd), sys.C, sys.D, Ts};
    }
    case C2dMethod::kFoh: return triangle_hold(sys, Ts);
    case C2dMethod::kTustin:
    case C2dMethod::kPrewarp: return bilinear(sys, bilinear_alpha(Ts, method, options), Ts);
    case C2dMethod::kMatched: return matched_zero_pole(sys, Ts);
    case C2dMethod::kImpulse: return impulse_invariant(sys, Ts);
    case C2dMethod::kEuler: return {MatrixXd::Identity(n, n) + Ts * sys.A, Ts * sys.B, sys.C, sys.D, Ts};
    case C2dMethod::kBackwardEuler: return backward_euler(sys, Ts);
  }
  throw InputError("c2d: unknown method");
}

StateSpace d2c_any(const StateSpace& sys, C2dMethod method, const C2dOptions& options) {
  sys.validate("d2c");
  if (!sys.is_discrete()) throw InputError("d2c: the system is continuous (Ts = 0); d2c needs Ts > 0");
  const double Ts = sys.Ts;
  switch (method) {
    case C2dMethod::kZoh: {
      const auto n = sys.states(), m = sys.inputs();
      for (const auto& lambda : poles(sys)) {
        if (std::abs(lambda) < 1e-12 || (lambda.real() < 0.0 && std::abs(lambda.imag()) <= 1e-12 * std::abs(lambda)))
          throw DiscretizeError(fmt::format(
              "d2c zoh: Ad has the eigenvalue {:.6g}{:+.6g}i at 0 or on the negative real axis, which has no real "
              "logarithm (no continuous system has this ZOH equivalent)",
              lambda.real(), lambda.imag()));
      }
      MatrixXd E = MatrixXd::Identity(n + m, n + m);
      E.topLeftCorner(n, n) = sys.A;
      E.topRightCorner(n, m) = sys.B;
      const MatrixXd L = matrix_logarithm(E) / Ts;
      if (!L.allFinite())
        throw DiscretizeError(
            fmt::format("d2c zoh: the matrix logarithm log([Ad Bd; 0 I]) / Ts at Ts = {} s is "
                        "not finite (it overflowed)",
                        Ts));
      return {L.topLeftCorner(n, n), L.topRightCorner(n, m), sys.C, sys.D, 0.0};
    }
    case C2dMethod::kTustin:
    case C2dMethod::kPrewarp: return inverse_bilinear(sys, bilinear_alpha(Ts, method, options));
    default:
      throw InputError(
          fmt::format("d2c: method '{}' is not invertible; use zoh, tustin or prewarp", to_string(method)));
  }
}

}  // namespace

Eigen::MatrixXcd transfer_at(const StateSpace& sys, std::complex<double> p) {
  const auto n = sys.states();
  const Eigen::MatrixXcd M = p * Eigen::MatrixXcd::Identity(n, n) - sys.A.cast<std::complex<double>>();
  if (n == 0) return sys.D.cast<std::complex<double>>();
  // Near a multiple pole (the QBall's four integrators) rcond is tiny while the solve is
  // still accurate, so only an exactly singular M is refused.
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(M);
  const Eigen::MatrixXcd H = sys.C.cast<std::complex<double>>() * lu.solve(sys.B.cast<std::complex<double>>()) +
                             sys.D.cast<std::complex<double>>();
  if (!(lu.rcond() > 0.0) || !H.allFinite())
    throw DiscretizeError(fmt::format("transfer_at: {:.6g}{:+.6g}i is a pole of the system", p.real(), p.imag()));
  return H;
}

std::optional<Eigen::MatrixXd> dc_gain(const StateSpace& sys) {
  const auto n = sys.states();
  const double at = sys.is_discrete() ? 1.0 : 0.0;
  // A pole at s = 0 / z = 1 computed with rounding leaves M merely near singular.
  const MatrixXd M = at * MatrixXd::Identity(n, n) - sys.A;
  if (n > 0 && !(Eigen::PartialPivLU<MatrixXd>(M).rcond() > 1e-12)) return std::nullopt;
  try {
    return transfer_at(sys, at).real();
  } catch (const DiscretizeError&) {
    return std::nullopt;
  }
}

Eigen::VectorXcd poles(const StateSpace& sys) {
  if (sys.states() == 0) return Eigen::VectorXcd(0);
  return Eigen::EigenSolver<MatrixXd>(sys.A, false).eigenvalues();
}

Eigen::VectorXcd siso_zeros(const StateSpace& sys) {
  if (sys.inputs() != 1 || sys.outputs() != 1)
    throw InputError(
        fmt::format("zeros: SISO only; the system has {} inputs and {} outputs", sys.inputs(), sys.outputs()));
  const auto n = sys.states();
  const int finite = std::max(0, static_cast<int>(n) - relative_degree(sys));
  if (finite == 0) return Eigen::VectorXcd(0);
  MatrixXd M(n + 1, n + 1), N = MatrixXd::Zero(n + 1, n + 1);
  M << sys.A, sys.B, sys.C, sys.D;
  N.topLeftCorner(n, n).setIdentity();
  Eigen::GeneralizedEigenSolver<MatrixXd> qz(M, N, false);
  const Eigen::VectorXcd alpha = qz.alphas();
  const Eigen::VectorXd beta = qz.betas();
  // The pencil has n + 1 - finite infinite eigenvalues (beta ~ 0); keep the most finite.
  std::vector<int> order(n + 1);
  for (int i = 0; i <= n; ++i) order[i] = i;
  auto finiteness = [&](int i) { return std::abs(beta(i)) / std::hypot(std::abs(alpha(i)), beta(i)); };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return finiteness(a) > finiteness(b); });
  Eigen::VectorXcd z(finite);
  for (int i = 0; i < finite; ++i) z(i) = alpha(order[i]) / beta(order[i]);
  return z;
}

StateSpace discretize_controller(const StateSpace& controller, double Ts, C2dMethod method, const C2dOptions& options) {
  require_continuous(controller, Ts, "controller");
  if (controller.states() == 0) {
    StateSpace gain = controller;
    gain.Ts = Ts;
    return gain;
  }
  return c2d(controller, Ts, method, options);
}

ControllerFile discretize_controller_file(const ControllerFile& file, double Ts, C2dMethod method,
                                          const C2dOptions& options, const std::string& what) {
  if (file.controller.is_discrete())
    throw InputError(fmt::format("{}: Ts = {} s is already discrete; emulation needs a continuous controller (Ts: 0)",
                                 what, file.controller.Ts));
  ControllerFile out{discretize_controller(file.controller, Ts, method, options), file.provenance};
  out.provenance["discretized_by"] = to_string(method);
  out.provenance["Ts"] = fmt::format("{}", Ts);
  if (method == C2dMethod::kPrewarp) out.provenance["prewarp_rad_s"] = fmt::format("{}", options.prewarp_rad_s);
  return out;
}

}  // namespace sdtk
