#include "sdtk/discretize/margins.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "sdtk/model/enum_names.h"
#include "sdtk/discretize/delay.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;
constexpr double kInf = std::numeric_limits<double>::infinity();

double radius_of(const MatrixXd& Phi) { return Phi.size() == 0 ? 0.0 : Phi.eigenvalues().cwiseAbs().maxCoeff(); }

void require_finite(double v, const char* what) {
  if (!std::isfinite(v)) throw InputError(fmt::format("{} = {} must be finite", what, v));
}

// The crossing of rho(p) = 1 inside [a, b] with rho(a) < 1 <= rho(b) (either order of a and
// b), by regula falsi with the Illinois modification: superlinear where rho is smooth,
// never leaving the bracket. Returns the stable end once |b - a| <= tol |b|.
template <class Radius>
double crossing(const Radius& radius, double a, double ra, double b, double rb, double tol) {
  double fa = ra - 1.0, fb = rb - 1.0;
  int side = 0;
  for (int it = 0; it < 200 && std::abs(b - a) > tol * std::abs(b); ++it) {
    double c = (a * fb - b * fa) / (fb - fa);
    if (!std::isfinite(c) || (c - a) * (c - b) >= 0.0) c = 0.5 * (a + b);
    const double fc = radius(c) - 1.0;
    if (fc >= 0.0) {
      b = c;
      fb = fc;
      if (side == -1) fa *= 0.5;
      side = -1;
    } else {
      a = c;
      fa = fc;
      if (side == 1) fb *= 0.5;
      side = 1;
    }
  }
  return a;
}

StateSpace measured_plant(const GeneralizedPlant& plant) {
  return {plant.A, plant.B2, plant.C2, MatrixXd::Zero(plant.measurements(), plant.controls()), 0.0};
}

const nlohmann::json& key(const nlohmann::json& j, const char* name, const std::string& where) {
  if (!j.is_object() || !j.contains(name)) throw InputError(fmt::format("{}: key '{}' is missing", where, name));
  return j.at(name);
}

// Type-7 percentile of values sorted ascending; +inf (an unstable draw) where it touches one.
double percentile(const std::vector<double>& sorted, double q) {
  const double h = q * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const double w = h - static_cast<double>(lo);
  if (w == 0.0) return sorted[lo];
  const double next = sorted[std::min(lo + 1, sorted.size() - 1)];
  return std::isfinite(next) ? sorted[lo] + w * (next - sorted[lo]) : kInf;
}

std::optional<double> finite_or_null(double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; }

std::pair<std::optional<double>, std::optional<double>> p50_p95(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {finite_or_null(percentile(v, 0.5)), finite_or_null(percentile(v, 0.95))};
}

}  // namespace

namespace {

constexpr EnumNames<MarginOutcome, 3> kMarginOutcomeNames{
    {{MarginOutcome::kFound, "found"}, {MarginOutcome::kCapped, "capped"}, {MarginOutcome::kUnstable, "unstable"}}};

}  // namespace

const char* to_string(MarginOutcome o) { return enum_name(kMarginOutcomeNames, o); }

void DelayMarginOptions::validate() const {
  require_finite(max_delay_samples, "delay margin: max_delay_samples");
  require_finite(scan_step_samples, "delay margin: scan_step_samples");
  if (!(scan_step_samples > 0.0) || !(scan_step_samples <= max_delay_samples))
    throw InputError(fmt::format("delay margin: scan_step_samples = {} must be in (0, max_delay_samples = {}]",
                                 scan_step_samples, max_delay_samples));
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    throw InputError(fmt::format("delay margin: relative_tolerance = {} must be in (0, 1)", relative_tolerance));
}

void GainMarginOptions::validate() const {
  require_finite(min_gain, "gain margin: min_gain");
  require_finite(max_gain, "gain margin: max_gain");
  require_finite(scan_ratio, "gain margin: scan_ratio");
  if (!(min_gain > 0.0 && min_gain < 1.0))
    throw InputError(fmt::format("gain margin: min_gain = {} must be in (0, 1)", min_gain));
  if (!(max_gain > 1.0)) throw InputError(fmt::format("gain margin: max_gain = {} must be > 1", max_gain));
  if (!(scan_ratio > 1.0)) throw InputError(fmt::format("gain margin: scan_ratio = {} must be > 1", scan_ratio));
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    throw InputError(fmt::format("gain margin: relative_tolerance = {} must be in (0, 1)", relative_tolerance));
}

MatrixXd delayed_loop_matrix(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay,
                             double delay_s) {
  if (!std::isfinite(delay_s) || delay_s < 0.0)
    throw InputError(fmt::format("delayed loop: the extra delay {} s must be finite and >= 0", delay_s));
  // sample_loop checks the plant and the controller (and is the loop at delay 0).
  const SampledLoop undelayed = sample_loop(plant, k, computation_delay);
  if (delay_s == 0.0) return undelayed.Phi;
  const double total = delay_s + (computation_delay ? k.Ts : 0.0);
  const StateSpace p = zoh_with_input_delay(measured_plant(plant), k.Ts, total);
  // y[k] = Cp xp[k] (D22 = 0: no feedthrough, also not through the pipeline); u = Ck xk + Dk y.
  const int np = p.states(), nk = k.states();
  MatrixXd Phi(np + nk, np + nk);
  Phi.topLeftCorner(np, np) = p.A + p.B * k.D * p.C;
  Phi.topRightCorner(np, nk) = p.B * k.C;
  Phi.bottomLeftCorner(nk, np) = k.B * p.C;
  Phi.bottomRightCorner(nk, nk) = k.A;
  return Phi;
}

DelayMargin delay_margin(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay,
                         const DelayMarginOptions& o) {
  o.validate();
  DelayMargin m;
  const double Ts = k.Ts;
  const auto radius = [&](double samples) {
    ++m.evaluations;
    return radius_of(delayed_loop_matrix(plant, k, computation_delay, samples * Ts));
  };
  const double r0 = radius(0.0);
  m.cap_s = o.max_delay_samples * Ts;
  if (!(r0 < 1.0)) return m;
  // The first unstable delay of the scan; the loop is stable at every scan point before it.
  double a = 0.0, ra = r0;
  for (int i = 1;; ++i) {
    const double b = std::min(i * o.scan_step_samples, o.max_delay_samples), rb = radius(b);
    if (!(rb < 1.0)) {
      m.outcome = MarginOutcome::kFound;
      m.delay_s = crossing(radius, a, ra, b, rb, o.relative_tolerance) * Ts;
      return m;
    }
    if (b >= o.max_delay_samples) {
      m.outcome = MarginOutcome::kCapped;
      return m;
    }
    a = b;
    ra = rb;
  }
}

GainMargin gain_margin(const GeneralizedPlant& plant, const StateSpace& k, bool computation_delay,
                       const GainMarginOptions& o) {
  o.validate();
  GainMargin g;
  GeneralizedPlant open = plant;
  open.B2.setZero();
  const MatrixXd Phi0 = sample_loop(open, k, computation_delay).Phi;
  const MatrixXd dPhi = sample_loop(plant, k, computation_delay).Phi - Phi0;  // Bd and so Phi are linear in k
  const auto radius = [&](double gain) {
    ++g.evaluations;
    return radius_of(Phi0 + gain * dPhi);
  };
  const double r1 = radius(1.0);
  if (!(r1 < 1.0)) return g;
  g.outcome = MarginOutcome::kFound;
  // Scan from k = 1 by the ratio towards `limit`; the first unstable gain, bracketed.
  const auto side = [&](double ratio, double limit, bool& capped) -> std::optional<double> {
    double a = 1.0, ra = r1;
    for (int i = 1;; ++i) {
      const double b = ratio > 1.0 ? std::min(std::pow(ratio, i), limit) : std::max(std::pow(ratio, i), limit);
      const double rb = radius(b);
      if (!(rb < 1.0)) return crossing(radius, a, ra, b, rb, o.relative_tolerance);
      if (b == limit) {
        capped = true;
        return std::nullopt;
      }
      a = b;
      ra = rb;
    }
  };
  g.upper = side(o.scan_ratio, o.max_gain, g.upper_capped);
  g.lower = side(1.0 / o.scan_ratio, o.min_gain, g.lower_capped).value_or(0.0);
  if (g.upper_capped && g.lower_capped) g.outcome = MarginOutcome::kCapped;
  return g;
}

namespace {

// "delta or Kf", "a, b or c" (`last` joins the last two).
std::string listed(const std::vector<std::string>& names, const char* last) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i == 0 ? "" : i + 1 == names.size() ? fmt::format(" {} ", last) : ", ") + names[i];
  return s;
}

// "neither delta nor Kf" for two names, else `others` and the list ("not one of a, b or c").
std::string neither(const std::vector<std::string>& names, const char* others) {
  if (names.size() == 2) return fmt::format("neither {} nor {}", names[0], names[1]);
  return fmt::format("{} {}", others, listed(names, "or"));
}

// The readers' names: the parameter model's, so a caller's mistake, not the user's input.
void require_names(const std::vector<std::string>& names, const char* what) {
  if (names.empty()) throw InputError(fmt::format("{}: no parameter names", what));
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw InputError(fmt::format("{}: parameter name {} is empty", what, i));
    for (std::size_t j = 0; j < i; ++j)
      if (names[i] == names[j]) throw InputError(fmt::format("{}: parameter {} is named twice", what, names[i]));
  }
}

int name_index(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

// Index of each of `names` in the file's covariance order, -1 when not listed (held fixed).
std::vector<int> covariance_indices(const nlohmann::json& listed_names, const std::vector<std::string>& names,
                                    const std::string& where) {
  std::vector<int> index(names.size(), -1);
  for (std::size_t i = 0; i < listed_names.size(); ++i) {
    const std::string n = listed_names[i].is_string() ? listed_names[i].get<std::string>() : "";
    const int which = name_index(names, n);
    if (which >= 0 && index[which] >= 0)
      throw InputError(
          fmt::format("{}: covariance.parameters lists {} twice (entries {} and {})", where, n, index[which], i));
    if (which >= 0) index[which] = static_cast<int>(i);
    else
      throw InputError(fmt::format("{}: covariance.parameters[{}] = {} is {}", where, i, listed_names[i].dump(),
                                   neither(names, "not one of")));
  }
  if (std::all_of(index.begin(), index.end(), [](int i) { return i < 0; }))
    throw InputError(fmt::format("{}: covariance lists {}", where, neither(names, "none of")));
  return index;
}

// The eigen-solvers here and in draw_scales read one triangle only: an asymmetric matrix
// would lose its other off-diagonal entries silently.
void require_covariance(const MatrixXd& c, const std::vector<std::string>& names, const std::vector<int>& index,
                        const nlohmann::json& matrix, const std::string& where) {
  for (Eigen::Index a = 0; a < c.rows(); ++a)
    for (Eigen::Index b = a + 1; b < c.cols(); ++b)
      if (std::abs(c(a, b) - c(b, a)) > 1e-9 * c.cwiseAbs().maxCoeff())
        throw InputError(fmt::format("{}: covariance.matrix is not symmetric (the {}-{} entries differ: {} and {})",
                                     where, names[a], names[b], matrix[index[a]][index[b]].dump(),
                                     matrix[index[b]][index[a]].dump()));
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(c);
  if (!c.allFinite() || eig.eigenvalues().minCoeff() < -1e-12 * eig.eigenvalues().cwiseAbs().maxCoeff())
    throw InputError(
        fmt::format("{}: covariance.matrix is not a covariance (not symmetric positive semidefinite)", where));
}

}  // namespace

ParameterUncertainty uncertainty_from_fit(const std::string& path, const std::vector<std::string>& names) {
  require_names(names, "uncertainty_from_fit");
  // The readers' file rules: a missing file, a directory or an oversized file is InputError
  // naming the path (exit 2), not the option parser's exit 1.
  std::ifstream in = open_input_file(path, input_limits().max_file_bytes);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number past double's range (found by fuzz/fuzz_fit.cpp).
    throw InputError(fmt::format("{}: not JSON ({})", path, e.what()));
  }
  const std::string where = path;
  const auto& cov = key(j, "covariance", where + " (written by sdtk identify --out)");
  const auto& listed_names = key(cov, "parameters", where + ": covariance");
  const auto& values = key(cov, "values", where + ": covariance");
  const auto& matrix = key(cov, "matrix", where + ": covariance");
  if (!listed_names.is_array() || !values.is_array() || !matrix.is_array() || values.size() != listed_names.size() ||
      matrix.size() != listed_names.size())
    throw InputError(fmt::format("{}: covariance: parameters, values and matrix must be lists of one size", where));
  const std::vector<int> index = covariance_indices(listed_names, names, where);
  const Eigen::Index n = static_cast<Eigen::Index>(names.size());
  ParameterUncertainty u{names, MatrixXd::Zero(n, n), path};
  for (Eigen::Index a = 0; a < n; ++a) {
    for (Eigen::Index b = 0; b < n; ++b) {
      if (index[a] < 0 || index[b] < 0) continue;
      const auto& row = matrix[index[a]];
      const auto& entry = row.is_array() && row.size() == listed_names.size() ? row[index[b]] : nlohmann::json();
      if (!entry.is_number())
        throw InputError(
            fmt::format("{}: covariance.matrix[{}][{}] (of {} and {}) is {}: no standard error (not "
                        "identifiable); give the uncertainty with --vary instead",
                        where, index[a], index[b], names[a], names[b], entry.dump()));
      const double va = values[index[a]].is_number() ? values[index[a]].get<double>() : 0.0;
      const double vb = values[index[b]].is_number() ? values[index[b]].get<double>() : 0.0;
      if (!(va > 0.0) || !(vb > 0.0) || !std::isfinite(va) || !std::isfinite(vb))
        throw InputError(
            fmt::format("{}: covariance.values: {} and {} must be positive and finite", where, names[a], names[b]));
      u.relative_covariance(a, b) = entry.get<double>() / (va * vb);
    }
  }
  require_covariance(u.relative_covariance, names, index, matrix, where);
  return u;
}

ParameterUncertainty uncertainty_from_vary(const std::string& spec, const std::vector<std::string>& names) {
  require_names(names, "uncertainty_from_vary");
  const Eigen::Index n = static_cast<Eigen::Index>(names.size());
  ParameterUncertainty u{names, MatrixXd::Zero(n, n), spec};
  std::vector<bool> seen(names.size(), false);
  // getline drops a last empty entry: "delta=5%," would pass for "delta=5%".
  if (!spec.empty() && spec.back() == ',') throw InputError(fmt::format("--vary: '{}' ends with an empty entry", spec));
  std::stringstream items(spec);
  std::string item;
  while (std::getline(items, item, ',')) {
    const auto eq = item.find('=');
    const std::string name = item.substr(0, eq);
    const int i = name_index(names, name);
    if (eq == std::string::npos || i < 0)
      throw InputError(fmt::format("--vary: '{}' is not NAME=PERCENT% with NAME {}", item, listed(names, "or")));
    if (seen[i]) throw InputError(fmt::format("--vary: {} is given twice", name));
    seen[i] = true;
    std::string value = item.substr(eq + 1);
    if (value.empty() || value.back() != '%')
      throw InputError(fmt::format("--vary: '{}' must end in % (1 sigma)", item));
    value.pop_back();
    std::size_t used = 0;
    double percent = std::numeric_limits<double>::quiet_NaN();
    try {
      percent = std::stod(value, &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    if (used != value.size() || value.empty() || !std::isfinite(percent) || percent < 0.0 || percent > 100.0)
      throw InputError(fmt::format("--vary: '{}': the percentage must be a number in [0, 100]", item));
    u.relative_covariance(i, i) = (percent / 100.0) * (percent / 100.0);
  }
  if (std::none_of(seen.begin(), seen.end(), [](bool s) { return s; })) {
    std::vector<std::string> entries;
    for (const auto& name : names) entries.push_back(name + "=P%");
    throw InputError(fmt::format("--vary: give {}", listed(entries, "and/or")));
  }
  return u;
}

std::vector<Eigen::VectorXd> draw_scales(const ParameterUncertainty& u, int samples, std::uint64_t seed) {
  if (samples < 1) throw InputError(fmt::format("robustness: {} samples; at least 1", samples));
  const Eigen::Index n = static_cast<Eigen::Index>(u.names.size());
  if (n == 0) throw InputError(fmt::format("robustness ({}): no parameter names", u.source));
  if (u.relative_covariance.rows() != n || u.relative_covariance.cols() != n || !u.relative_covariance.allFinite())
    throw InputError(fmt::format("robustness ({}): the relative covariance ({}x{}) must be {}x{} and finite", u.source,
                                 u.relative_covariance.rows(), u.relative_covariance.cols(), n, n));
  // A symmetric root (semidefinite allowed: a parameter held fixed has no variance).
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(u.relative_covariance);
  const MatrixXd root =
      eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<Eigen::VectorXd> out;
  out.reserve(samples);
  Eigen::VectorXd z(n);
  for (int s = 0; s < samples; ++s) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == 10000)
        throw InputError(fmt::format("robustness ({}): the uncertainty is so large that almost no draw has {} positive",
                                     u.source, listed(u.names, "and")));
      // Last entry first: the order GCC gave the two-parameter Vector2d(normal(rng), normal(rng))
      // this replaced (right to left), so that a seed keeps its draws.
      for (Eigen::Index i = n - 1; i >= 0; --i) z(i) = normal(rng);
      Eigen::VectorXd scale = (root * z).array() + 1.0;
      if ((scale.array() > 0.0).all()) {
        out.push_back(std::move(scale));
        break;
      }
    }
  }
  return out;
}

RobustStatistics robust_statistics(const std::vector<SampledPlant>& plants, const StateSpace& k, bool computation_delay,
                                   const Eigen::Ref<const Eigen::VectorXd>& x0) {
  if (plants.empty()) throw InputError("robust_statistics: no plants");
  RobustStatistics s;
  s.samples = static_cast<int>(plants.size());
  const bool cost = plants.front().cost_per_period.size() > 0, h2 = plants.front().z_per_period.size() > 0;
  std::vector<double> costs, norms;
  int stable = 0;
  for (const SampledPlant& p : plants) {
    const SampledLoop loop = sample_loop(p, k, computation_delay);
    // The cost is +inf exactly when the loop is unstable: its own stability test serves.
    const double J = cost ? sampled_data_cost(p, loop, x0) : spectral_radius(loop) < 1.0 ? 0.0 : kInf;
    const bool is_stable = std::isfinite(J);
    stable += is_stable;
    if (cost) costs.push_back(J);
    if (h2) norms.push_back(is_stable ? sampled_data_h2_norm(p, loop, k) : kInf);
  }
  s.stable_fraction = static_cast<double>(stable) / s.samples;
  if (cost) std::tie(s.cost_p50, s.cost_p95) = p50_p95(costs);
  if (h2) std::tie(s.h2_norm_p50, s.h2_norm_p95) = p50_p95(norms);
  return s;
}

}  // namespace sdtk
