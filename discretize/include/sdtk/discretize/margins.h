#pragma once
// Robustness margins of a sampled-data loop (sampled_data.h): a continuous generalized plant
// behind a zero-order hold, a discrete controller at Ts, optionally one sample of
// computation delay. All three are computed on the exact discretization of the linear loop,
// without simulation:
//
//  - delay margin: the largest extra input delay tau (between the hold and the plant) such
//    that the loop is stable for every delay in [0, tau]. With tau = d Ts + f Ts, 0 <= f < 1,
//    the held input switches inside each period, and the plant is sampled exactly by the
//    modified z-transform (delay.h: two ZOH exponentials split at f Ts, d + 1 stored inputs).
//  - gain margin: the interval [lower, upper] of factors k on the plant input (u_plant = k u)
//    that contains 1 and over which the loop stays stable.
//  - robust statistics: stability, cost and hybrid H2 norm of the nominal controller on
//    plants rebuilt from parameter draws: named parameters of the design's parameter model
//    (CompareDesign::plant_of; delta and Kf for the lab part's QBall-X4 designs)
//    scaled by factors drawn from the relative covariance of an identification
//    (`identify --out` fit.json) or from given percentages.
//
// Works cited (docs/references.md): [AstromWittenmark1997, sec. 2.3] (sampling a plant with a
// time delay, the modified z-transform); [VanLoan1978].
#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/discretize/sampled_data.h"

namespace sdtk {

/// How a margin search ended.
enum class MarginOutcome {
  kFound,     ///< a limit inside the search range
  kCapped,    ///< stable over the whole search range: the margin is at least the cap
  kUnstable,  ///< the nominal loop (no extra delay, k = 1) is not stable: no margin
};
/// "found", "capped", "unstable".
const char* to_string(MarginOutcome outcome);

struct DelayMarginOptions {
  double max_delay_samples = 100.0;   ///< the search cap, in sample periods
  double scan_step_samples = 0.25;    ///< step of the scan for the first crossing, in periods
  double relative_tolerance = 1e-10;  ///< of the bracket on the crossing
  /// Throws InputError naming the field unless 0 < scan_step_samples <= max_delay_samples
  /// and 0 < relative_tolerance < 1, all finite.
  void validate() const;
};

struct DelayMargin {
  MarginOutcome outcome = MarginOutcome::kUnstable;
  std::optional<double> delay_s;  ///< the margin (kFound), s
  double cap_s = 0.0;             ///< the search cap, s (max_delay_samples Ts)
  int evaluations = 0;            ///< loop eigenvalue problems solved
};

/// The sampled loop's transition matrix with an extra input delay of delay_s (s) between
/// the hold and the plant (on top of the one-sample computation delay when
/// computation_delay): loop state [x(t_k); xk[k]; the stored inputs still in the pipeline]
/// built from zoh_with_input_delay (delay.h). delay_s = 0 has the eigenvalues of
/// sample_loop(plant, controller, computation_delay) (plus zeros for an empty pipeline).
/// Throws InputError as sample_loop, and for a negative or non-finite delay.
Eigen::MatrixXd delayed_loop_matrix(const GeneralizedPlant& plant, const StateSpace& controller, bool computation_delay,
                                    double delay_s);

/// The delay margin (see the top of this file): a scan in steps of scan_step_samples Ts
/// finds the first delay with spectral radius >= 1, then the crossing is bracketed to
/// relative_tolerance by regula falsi (Illinois) on the spectral radius minus 1.
/// kUnstable (delay_s empty) when the loop without extra delay is not stable; kCapped when it
/// stays stable up to max_delay_samples Ts. Throws InputError as delayed_loop_matrix and
/// DelayMarginOptions::validate.
DelayMargin delay_margin(const GeneralizedPlant& plant, const StateSpace& controller, bool computation_delay,
                         const DelayMarginOptions& options = {});

struct GainMarginOptions {
  double min_gain = 1e-4;             ///< search floor of the lower margin
  double max_gain = 1e4;              ///< search ceiling of the upper margin
  double scan_ratio = 1.05;           ///< geometric step of the scans from k = 1
  double relative_tolerance = 1e-10;  ///< of the bracket on each limit
  /// Throws InputError naming the field unless 0 < min_gain < 1 < max_gain, scan_ratio > 1,
  /// 0 < relative_tolerance < 1, all finite.
  void validate() const;
};

struct GainMargin {
  MarginOutcome outcome = MarginOutcome::kUnstable;  ///< kUnstable: not stable at k = 1
  /// The largest k < 1 at which the loop is unstable (stable on (lower, 1]); 0 when it is
  /// stable down to min_gain (no lower limit found).
  double lower = 0.0;
  /// The smallest k > 1 at which it is unstable; nullopt when stable up to max_gain.
  std::optional<double> upper;
  bool lower_capped = false, upper_capped = false;  ///< the side reached its search limit
  int evaluations = 0;
};

/// The gain margin (see the top of this file): the loop matrix is affine in k,
/// Phi(k) = Phi(0) + k (Phi(1) - Phi(0)); geometric scans from k = 1 up and down find the
/// first k with spectral radius >= 1 on each side, then each limit is bracketed as in
/// delay_margin. Throws InputError as sample_loop and GainMarginOptions::validate.
GainMargin gain_margin(const GeneralizedPlant& plant, const StateSpace& controller, bool computation_delay,
                       const GainMarginOptions& options = {});

/// Uncertainty of n named parameters p_1 .. p_n of a parameter model: the relative deviations
/// e_i = p_i / p_i0 - 1 from the nominal values are drawn jointly Gaussian with mean 0 and
/// this covariance, and the model is evaluated at the scales 1 + e_i (a draw with some
/// 1 + e_i <= 0 is redrawn: truncated to positive parameters). Relative, so that it applies to
/// the nominal model of the design whatever units the identification had (a flight log's Kf
/// is specific force per command unit).
struct ParameterUncertainty {
  std::vector<std::string> names;       ///< the parameters, in the order of the scales ({"delta", "Kf"})
  Eigen::MatrixXd relative_covariance;  ///< n x n (names.size()), of e, symmetric positive semidefinite
  std::string source;                   ///< "FILE" (fit.json) or "delta=10%,Kf=5%"
  bool empty() const { return source.empty(); }
};

/// From the `covariance` of `sdtk identify --out DIR` fit.json (relative to the fitted
/// values, docs/identify.md), for the parameters `names` (non-empty, distinct, none empty;
/// InputError otherwise): every parameter the file lists must be one of them. Throws
/// InputError naming the file and key when it cannot be read, has no covariance, lists a
/// parameter twice or none of `names`, or a parameter is not identifiable (no standard
/// error), or the matrix is not symmetric positive semidefinite; a parameter of `names` not
/// estimated (held fixed, not listed) gets no variance.
ParameterUncertainty uncertainty_from_fit(const std::string& path, const std::vector<std::string>& names);

/// From "delta=10%,Kf=5%": independent relative standard deviations (the percentages are
/// 1 sigma) of the parameters `names` (non-empty, distinct, none empty; InputError
/// otherwise). Each entry names one of them, each at most once, values finite in [0, 100] %;
/// throws InputError naming the entry otherwise.
ParameterUncertainty uncertainty_from_vary(const std::string& spec, const std::vector<std::string>& names);

/// `samples` vectors of scales 1 + e (n = u.names.size() entries each), e drawn as documented
/// at ParameterUncertainty: e = R z with R the symmetric square root of the covariance and z
/// standard normal from a std::mt19937_64 seeded with `seed`, filled from its last entry to
/// its first (the same seed gives the same draws, on every compiler). Throws InputError for
/// samples < 1, no names, or a covariance that is not n x n and finite.
std::vector<Eigen::VectorXd> draw_scales(const ParameterUncertainty& u, int samples, std::uint64_t seed);

/// What the draws give for one controller (cost and H2 norm percentiles over all draws, an
/// unstable draw counting as +infinity, so a percentile is nullopt when it falls on one).
struct RobustStatistics {
  int samples = 0;
  double stable_fraction = 0.0;
  std::optional<double> cost_p50, cost_p95;
  std::optional<double> h2_norm_p50, h2_norm_p95;  ///< only when the plants carry the H2 terms
};

/// Evaluates `controller` (discrete, period of the plants) on each prepared plant: stable
/// when the spectral radius is < 1; the cost from x0 (the plants prepared with a cost) and
/// the hybrid H2 norm (when prepared with the H2 terms). Percentiles by linear interpolation
/// between order statistics (type 7). Throws InputError for no plants or plants of another
/// period or size.
RobustStatistics robust_statistics(const std::vector<SampledPlant>& plants, const StateSpace& controller,
                                   bool computation_delay, const Eigen::Ref<const Eigen::VectorXd>& x0);

}  // namespace sdtk
