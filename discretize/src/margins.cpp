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

ParameterUncertainty uncertainty_from_fit(const std::string& path) {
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
  const auto& names = key(cov, "parameters", where + ": covariance");
  const auto& values = key(cov, "values", where + ": covariance");
  const auto& matrix = key(cov, "matrix", where + ": covariance");
  if (!names.is_array() || !values.is_array() || !matrix.is_array() || values.size() != names.size() ||
      matrix.size() != names.size())
    throw InputError(fmt::format("{}: covariance: parameters, values and matrix must be lists of one size", where));
  // Index of delta and Kf in the file's order (a parameter held fixed is not listed).
  int index[2] = {-1, -1};
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string n = names[i].is_string() ? names[i].get<std::string>() : "";
    const int which = n == "delta" ? 0 : n == "Kf" ? 1 : -1;
    if (which >= 0 && index[which] >= 0)
      throw InputError(
          fmt::format("{}: covariance.parameters lists {} twice (entries {} and {})", where, n, index[which], i));
    if (which >= 0) index[which] = static_cast<int>(i);
    else
      throw InputError(
          fmt::format("{}: covariance.parameters[{}] = {} is neither delta nor Kf", where, i, names[i].dump()));
  }
  ParameterUncertainty u;
  u.source = path;
  const char* label[2] = {"delta", "Kf"};
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      if (index[a] < 0 || index[b] < 0) continue;
      const auto& row = matrix[index[a]];
      const auto& entry = row.is_array() && row.size() == names.size() ? row[index[b]] : nlohmann::json();
      if (!entry.is_number())
        throw InputError(
            fmt::format("{}: covariance.matrix[{}][{}] (of {} and {}) is {}: no standard error (not "
                        "identifiable); give the uncertainty with --vary instead",
                        where, index[a], index[b], label[a], label[b], entry.dump()));
      const double va = values[index[a]].is_number() ? values[index[a]].get<double>() : 0.0;
      const double vb = values[index[b]].is_number() ? values[index[b]].get<double>() : 0.0;
      if (!(va > 0.0) || !(vb > 0.0) || !std::isfinite(va) || !std::isfinite(vb))
        throw InputError(
            fmt::format("{}: covariance.values: {} and {} must be positive and finite", where, label[a], label[b]));
      u.relative_covariance(a, b) = entry.get<double>() / (va * vb);
    }
  }
  if (index[0] < 0 && index[1] < 0) throw InputError(fmt::format("{}: covariance lists neither delta nor Kf", where));
  // The eigen-solvers here and in draw_parameters read one triangle only: an asymmetric matrix
  // would lose its other off-diagonal entry silently.
  const Eigen::Matrix2d& c = u.relative_covariance;
  if (std::abs(c(0, 1) - c(1, 0)) > 1e-9 * c.cwiseAbs().maxCoeff())
    throw InputError(fmt::format("{}: covariance.matrix is not symmetric (the delta-Kf entries differ: {} and {})",
                                 where, matrix[index[0]][index[1]].dump(), matrix[index[1]][index[0]].dump()));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(u.relative_covariance);
  if (!u.relative_covariance.allFinite() ||
      eig.eigenvalues().minCoeff() < -1e-12 * eig.eigenvalues().cwiseAbs().maxCoeff())
    throw InputError(
        fmt::format("{}: covariance.matrix is not a covariance (not symmetric positive semidefinite)", where));
  return u;
}

ParameterUncertainty uncertainty_from_vary(const std::string& spec) {
  ParameterUncertainty u;
  u.source = spec;
  bool seen[2] = {false, false};
  // getline drops a last empty entry: "delta=5%," would pass for "delta=5%".
  if (!spec.empty() && spec.back() == ',') throw InputError(fmt::format("--vary: '{}' ends with an empty entry", spec));
  std::stringstream items(spec);
  std::string item;
  while (std::getline(items, item, ',')) {
    const auto eq = item.find('=');
    const std::string name = item.substr(0, eq);
    const int i = name == "delta" ? 0 : name == "Kf" ? 1 : -1;
    if (eq == std::string::npos || i < 0)
      throw InputError(fmt::format("--vary: '{}' is not NAME=PERCENT% with NAME delta or Kf", item));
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
  if (!seen[0] && !seen[1]) throw InputError("--vary: give delta=P% and/or Kf=P%");
  return u;
}

std::vector<qball::Parameters> draw_parameters(const qball::Parameters& nominal, const ParameterUncertainty& u,
                                               int samples, std::uint64_t seed) {
  if (samples < 1) throw InputError(fmt::format("robustness: {} samples; at least 1", samples));
  nominal.validate("robustness: nominal parameters");
  // A symmetric root (semidefinite allowed: a parameter held fixed has no variance).
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(u.relative_covariance);
  const Eigen::Matrix2d root =
      eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<qball::Parameters> out;
  out.reserve(samples);
  for (int s = 0; s < samples; ++s) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == 10000)
        throw InputError(
            fmt::format("robustness ({}): the uncertainty is so large that almost no draw has delta and "
                        "Kf positive",
                        u.source));
      const Eigen::Vector2d z(normal(rng), normal(rng));
      const Eigen::Vector2d e = root * z;
      qball::Parameters p = nominal;
      p.delta = nominal.delta * (1.0 + e(0));
      p.Kf = nominal.Kf * (1.0 + e(1));
      if (p.delta > 0.0 && p.Kf > 0.0) {
        out.push_back(p);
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
