// Robustness margins (margins.h): the delay margin against a loop built independently (the
// plant state and the held input propagated over a finer grid of sub-steps, a register of
// past inputs, bisection on the delay), the gain margin against the Nyquist crossings of the
// discrete loop, the robustness draws (seeded, converging), fit.json's covariance and the
// refused options.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "cli_support.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/discretize/margins.h"
#include "sdtk/discretize/van_loan.h"
#include "sdtk/synthesis/lqr.h"
#include "sdtk/lab/qball_designs.h"
#include "support.h"

namespace {

using namespace sdtk;
using Eigen::MatrixXd;
using sdtk::lab::qball_h2_design;
using sdtk::lab::qball_lqr_design;
using sdtk::lab::qball_parameter_names;

StateSpace static_gain(const MatrixXd& D, double Ts) {
  return {MatrixXd::Zero(0, 0), MatrixXd::Zero(0, D.cols()), MatrixXd::Zero(D.rows(), 0), D, Ts};
}

// The X subsystem LQR (chapter 4) sampled as it is (zoh emulation) and the dlqr design.
struct LqrCase {
  std::string name;
  StateSpace controller;
};

std::vector<LqrCase> lqr_cases(const CompareDesign& d, double Ts) {
  const LqrWeights w{d.cost.Q, d.cost.R, d.cost.N};
  return {{"lqr zoh", static_gain(d.controller.D, Ts)},
          {"dlqr", static_gain(-dlqr_zoh(d.plant.A, d.plant.B2, w, Ts).K, Ts)}};
}

// Independent loop with an input delay of `samples` periods: state [x(t_k); xk[k]; r], r the
// register of the last d + 1 controller outputs u[k-1] .. u[k-d-1]; over each period the
// applied input is u[k-d-1] on [0, f Ts) and u[k-d] after (u[k] itself when d = 0), and the
// plant state with its held input, [x; u_held], is propagated through `grid` sub-steps of
// each part by exp([[A B],[0 0]] h). The transition matrix is assembled column by column.
MatrixXd reference_loop(const GeneralizedPlant& p, const StateSpace& k, double samples, int grid = 4) {
  const int n = p.states(), m = p.controls(), nk = k.states();
  const int d = static_cast<int>(std::floor(samples));
  const double f = samples - d, Ts = k.Ts;
  MatrixXd F = MatrixXd::Zero(n + m, n + m);
  F.topLeftCorner(n, n) = p.A;
  F.topRightCorner(n, m) = p.B2;
  const auto propagate = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& u, double length) {
    Eigen::VectorXd z(n + m);
    z << x, u;
    const MatrixXd step = (F * (length / grid)).exp();
    for (int i = 0; i < grid; ++i) z = step * z;
    return Eigen::VectorXd(z.head(n));
  };
  const int size = n + nk + (d + 1) * m;
  MatrixXd Phi(size, size);
  for (int c = 0; c < size; ++c) {
    const Eigen::VectorXd s = Eigen::VectorXd::Unit(size, c);
    const Eigen::VectorXd x = s.head(n), xk = s.segment(n, nk);
    const auto stored = [&](int age) { return Eigen::VectorXd(s.segment(n + nk + (age - 1) * m, m)); };  // u[k-age]
    const Eigen::VectorXd u = k.C * xk + k.D * p.C2 * x;                                                 // u[k]
    const Eigen::VectorXd first = stored(d + 1), second = d == 0 ? u : stored(d);
    Eigen::VectorXd next(size);
    next.head(n) = propagate(f > 0 ? propagate(x, first, f * Ts) : x, second, (1.0 - f) * Ts);
    next.segment(n, nk) = k.A * xk + k.B * p.C2 * x;
    next.segment(n + nk, m) = u;  // the register shifts: u[k] becomes the newest
    for (int age = 1; age <= d; ++age) next.segment(n + nk + age * m, m) = stored(age);
    Phi.col(c) = next;
  }
  return Phi;
}

double radius(const MatrixXd& Phi) { return Phi.eigenvalues().cwiseAbs().maxCoeff(); }

// First delay (periods) with spectral radius >= 1 on a grid of `step`, then 60 bisections.
std::optional<double> reference_delay_margin(const GeneralizedPlant& p, const StateSpace& k, double step, double cap) {
  double a = 0.0;
  for (double b = step; b <= cap; b += step) {
    if (radius(reference_loop(p, k, b)) < 1.0) {
      a = b;
      continue;
    }
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (a + b);
      (radius(reference_loop(p, k, mid)) < 1.0 ? a : b) = mid;
    }
    return a;
  }
  return std::nullopt;
}

// The gain margin from the frequency response of the discrete loop broken at the plant
// input, L(z) = K(z) C2 (z I - Ad)^-1 Bd (times 1/z with the computation delay; SISO): the
// loop with the plant input scaled by k has a pole on the unit circle where k L(e^{jw}) = 1,
// so the limits are 1 / L at the frequencies where L is real, found by sign changes of
// Im L on a fine grid and bisection.
std::pair<double, std::optional<double>> nyquist_gain_margin(const GeneralizedPlant& p, const StateSpace& k,
                                                             bool delayed) {
  // Not a structured binding: the lambda captures them, which clang 14 (the sanitizer build) does not allow.
  const auto zoh = zoh_matrices(p.A, p.B2, k.Ts);
  const auto& Ad = zoh.Ad;
  const auto& Bd = zoh.Bd;
  const int n = p.states();
  const auto L = [&](double w) {
    const std::complex<double> z = std::polar(1.0, w);
    using C = std::complex<double>;
    const Eigen::MatrixXcd Pz = z * Eigen::MatrixXcd::Identity(n, n) - Ad.cast<C>();
    const Eigen::MatrixXcd P = p.C2.cast<C>() * Pz.partialPivLu().solve(Bd.cast<C>());
    Eigen::MatrixXcd K = k.D.cast<C>();
    if (k.states() > 0) {
      const Eigen::MatrixXcd Kz = z * Eigen::MatrixXcd::Identity(k.states(), k.states()) - k.A.cast<C>();
      K += k.C.cast<C>() * Kz.partialPivLu().solve(k.B.cast<C>());
    }
    return (K * P)(0, 0) / (delayed ? z : 1.0);
  };
  std::vector<double> limits;
  const int points = 200000;
  double prev_w = 1e-6, prev = L(prev_w).imag();
  for (int i = 1; i <= points; ++i) {
    const double w = i == points ? M_PI : 1e-6 * std::pow(M_PI / 1e-6, static_cast<double>(i) / points);
    const double now = L(w).imag();
    if ((prev < 0) != (now < 0) || i == points) {
      double a = prev_w, b = w;
      if (i < points)
        for (int it = 0; it < 80; ++it) {
          const double mid = 0.5 * (a + b);
          ((L(mid).imag() < 0) == (prev < 0) ? a : b) = mid;
        }
      const double re = L(i == points ? M_PI : 0.5 * (a + b)).real();
      if (re != 0.0 && 1.0 / re > 0.0) limits.push_back(1.0 / re);
    }
    prev_w = w;
    prev = now;
  }
  double lower = 0.0;
  std::optional<double> upper;
  for (double g : limits) {
    if (g < 1.0) lower = std::max(lower, g);
    if (g > 1.0 && (!upper || g < *upper)) upper = g;
  }
  return {lower, upper};
}

}  // namespace

TEST_CASE("delayed_loop_matrix: no extra delay is sample_loop, a whole period is the computation delay", "[margins]") {
  const CompareDesign d = qball_lqr_design({});
  for (const auto& c : lqr_cases(d, 0.002)) {
    INFO(c.name);
    const auto direct = [](const MatrixXd& Phi) {
      Eigen::VectorXd r = Phi.eigenvalues().cwiseAbs();
      std::sort(r.data(), r.data() + r.size());
      return r;
    };
    CHECK(radius(delayed_loop_matrix(d.plant, c.controller, false, 0.0)) ==
          Approx(spectral_radius(sample_loop(d.plant, c.controller))).epsilon(1e-12));
    const Eigen::VectorXd a = direct(delayed_loop_matrix(d.plant, c.controller, false, 0.002));
    const Eigen::VectorXd b = direct(sample_loop(d.plant, c.controller, true).Phi);
    REQUIRE(a.size() == b.size());
    CHECK((a - b).cwiseAbs().maxCoeff() < 1e-10);
    // The independent loop at fractional delays.
    for (double samples : {0.3, 1.0, 2.75}) {
      CHECK(radius(delayed_loop_matrix(d.plant, c.controller, false, samples * 0.002)) ==
            Approx(radius(reference_loop(d.plant, c.controller, samples))).epsilon(1e-9));
    }
  }
  CHECK_THROWS_AS(delayed_loop_matrix(d.plant, static_gain(d.controller.D, 0.002), false, -1e-3), InputError);
}

TEST_CASE("delay margins of the X subsystem LQR and dlqr at 500 and 100 Hz agree with an independent loop",
          "[margins]") {
  const CompareDesign d = qball_lqr_design({});
  for (double rate : {500.0, 100.0}) {
    const double Ts = 1.0 / rate;
    for (const auto& c : lqr_cases(d, Ts)) {
      INFO(c.name << " at " << rate << " Hz");
      const DelayMargin m = delay_margin(d.plant, c.controller, false);
      const bool stable = spectral_radius(sample_loop(d.plant, c.controller)) < 1.0;
      if (!stable) {  // the sampled LQR gain at 100 Hz (Ts_max 9.434 ms)
        CHECK(m.outcome == MarginOutcome::kUnstable);
        CHECK_FALSE(m.delay_s);
        continue;
      }
      REQUIRE(m.outcome == MarginOutcome::kFound);
      const auto ref = reference_delay_margin(d.plant, c.controller, 0.05, 20.0);
      REQUIRE(ref);
      CHECK(*m.delay_s / Ts == Approx(*ref).epsilon(1e-6));
      // Stable just below the margin, unstable just above (the crossing, not a tangency).
      CHECK(radius(reference_loop(d.plant, c.controller, *m.delay_s / Ts * (1 - 1e-6))) < 1.0);
      CHECK(radius(reference_loop(d.plant, c.controller, *m.delay_s / Ts * (1 + 1e-6))) > 1.0);
      // One sample of computation delay is one period of input delay.
      const DelayMargin delayed = delay_margin(d.plant, c.controller, true);
      if (*m.delay_s > Ts) {
        REQUIRE(delayed.delay_s);
        CHECK(*delayed.delay_s == Approx(*m.delay_s - Ts).epsilon(1e-8));
      } else {
        CHECK(delayed.outcome == MarginOutcome::kUnstable);
      }
    }
  }
}

TEST_CASE("delay margin: capped for a loop that tolerates any delay, validated options", "[margins]") {
  // x' = -x + u with u = -0.1 x: |loop gain| < 1 at every frequency, stable for every delay.
  GeneralizedPlant p{MatrixXd::Constant(1, 1, -1.0), MatrixXd::Zero(1, 0),
                     MatrixXd::Ones(1, 1),           MatrixXd::Zero(0, 1),
                     MatrixXd::Ones(1, 1),           MatrixXd::Zero(0, 0),
                     MatrixXd::Zero(0, 1),           MatrixXd::Zero(1, 0),
                     MatrixXd::Zero(1, 1),           0.0};
  DelayMarginOptions o;
  o.max_delay_samples = 10;
  const DelayMargin m = delay_margin(p, static_gain(MatrixXd::Constant(1, 1, -0.1), 0.01), false, o);
  CHECK(m.outcome == MarginOutcome::kCapped);
  CHECK(m.cap_s == Approx(0.1));
  // Unstable already without delay: u = +2 x.
  CHECK(delay_margin(p, static_gain(MatrixXd::Constant(1, 1, 2.0), 0.01), false).outcome == MarginOutcome::kUnstable);
  o.scan_step_samples = 0;
  CHECK_THROWS_AS(o.validate(), InputError);
  GainMarginOptions g;
  g.min_gain = 2;
  CHECK_THROWS_AS(g.validate(), InputError);
}

TEST_CASE("gain margins agree with the Nyquist crossings of the discrete loop", "[margins][heavy]") {
  const CompareDesign lqr = qball_lqr_design({});
  const CompareDesign h2 = qball_h2_design({});
  struct Case {
    std::string name;
    const GeneralizedPlant* plant;
    StateSpace k;
    bool delayed;
  };
  std::vector<Case> cases;
  for (double rate : {500.0, 100.0})
    for (const auto& c : lqr_cases(lqr, 1.0 / rate))
      for (bool delayed : {false, true})
        cases.push_back(
            {fmt::format("{} {} Hz{}", c.name, rate, delayed ? " delayed" : ""), &lqr.plant, c.controller, delayed});
  cases.push_back(
      {"h2 tustin 500 Hz", &h2.plant, discretize_controller(h2.controller, 0.002, C2dMethod::kTustin), false});
  for (const auto& c : cases) {
    INFO(c.name);
    const GainMargin g = gain_margin(*c.plant, c.k, c.delayed);
    if (spectral_radius(sample_loop(*c.plant, c.k, c.delayed)) >= 1.0) {
      CHECK(g.outcome == MarginOutcome::kUnstable);
      continue;
    }
    const auto [lower, upper] = nyquist_gain_margin(*c.plant, c.k, c.delayed);
    REQUIRE(g.upper);
    REQUIRE(upper);
    CHECK(*g.upper == Approx(*upper).epsilon(1e-6));
    CHECK(g.lower == Approx(lower).epsilon(1e-6));
    CHECK(g.lower < 1.0);
    CHECK(*g.upper > 1.0);
  }
}

TEST_CASE("vary and fit.json uncertainty: parsing, refusals, relative covariance", "[margins]") {
  const ParameterUncertainty v = uncertainty_from_vary("delta=10%,Kf=5%", qball_parameter_names());
  CHECK(v.names == qball_parameter_names());
  CHECK(v.relative_covariance(0, 0) == Approx(0.01));
  CHECK(v.relative_covariance(1, 1) == Approx(0.0025));
  CHECK(v.relative_covariance(0, 1) == 0.0);
  for (const char* bad : {"delta=10", "m=5%", "delta=10%,delta=5%", "delta=-1%", "delta=abc%", "", "Kf=200%",
                          "delta=5%,", ",delta=5%", "delta=5%,,Kf=1%"}) {
    INFO(bad);
    CHECK_THROWS_AS(uncertainty_from_vary(bad, qball_parameter_names()), InputError);
  }
  test::Scratch dir("sdtk_test_margins_fit_");
  const auto fit = dir.file("fit.json", R"({"covariance": {"parameters": ["delta", "Kf"], "values": [20.0, 100.0],
      "matrix": [[4.0, -10.0], [-10.0, 100.0]]}})");
  const ParameterUncertainty u = uncertainty_from_fit(fit, qball_parameter_names());
  CHECK(u.relative_covariance(0, 0) == Approx(0.01));
  CHECK(u.relative_covariance(0, 1) == Approx(-0.005));
  CHECK(u.relative_covariance(1, 1) == Approx(0.01));
  const auto missing = dir.file("nocov.json", R"({"parameters": {}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(missing, qball_parameter_names()), Catch::Contains("covariance"));
  const auto unidentifiable = dir.file("null.json", R"({"covariance": {"parameters": ["delta", "Kf"],
      "values": [20.0, 100.0], "matrix": [[4.0, null], [null, null]]}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(unidentifiable, qball_parameter_names()), Catch::Contains("not identifiable"));
  // One triangle would be read and the other dropped: an asymmetric matrix is refused, and so
  // is a parameter listed twice (the second would replace the first).
  const auto asymmetric = dir.file("asym.json", R"({"covariance": {"parameters": ["delta", "Kf"],
      "values": [20.0, 100.0], "matrix": [[4.0, -10.0], [0.0, 100.0]]}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(asymmetric, qball_parameter_names()), Catch::Contains("not symmetric"));
  const auto twice = dir.file("twice.json", R"({"covariance": {"parameters": ["delta", "delta"],
      "values": [20.0, 10.0], "matrix": [[4.0, 0.0], [0.0, 1.0]]}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(twice, qball_parameter_names()), Catch::Contains("lists delta twice"));
}

TEST_CASE("fit.json with a number past the range of double is not JSON for sdtk", "[margins]") {
  // The input fuzz/fuzz_fit.cpp crashed on (nlohmann's out_of_range.406 escaped the reader); it
  // is also the seed fuzz/corpus/fit/number_overflow.json.
  test::Scratch dir("sdtk_test_margins_overflow_");
  const auto crash =
      dir.file("crash.json", "{\": [0]f#t\":6666666666666633333333333332e66666666666666666666666666elta\":");
  CHECK_THROWS_AS(uncertainty_from_fit(crash, qball_parameter_names()), InputError);
  CHECK_THROWS_WITH(uncertainty_from_fit(crash, qball_parameter_names()),
                    Catch::Contains("crash.json: not JSON") && Catch::Contains("overflow"));
  const auto big =
      dir.file("big.json", R"({"covariance": {"parameters": ["delta"], "values": [1e400], "matrix": [[1]]}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(big, qball_parameter_names()), Catch::Contains("big.json: not JSON"));
}

TEST_CASE("robustness draws: reproducible with a seed, 500 against 5000 within their sampling error", "[margins]") {
  // The sampled LQR gain at 130 Hz, close to its Ts_max of 9.434 ms: a part of the draws is unstable.
  const qball::Parameters nominal;
  const CompareDesign d = qball_lqr_design(nominal);
  const double Ts = 1.0 / 130.0;
  const StateSpace k = static_gain(d.controller.D, Ts);
  const ParameterUncertainty u = uncertainty_from_vary("delta=20%,Kf=20%", d.parameter_names);
  const auto plants = [&](int n, std::uint64_t seed) {
    std::vector<SampledPlant> out;
    for (const auto& scale : draw_scales(u, n, seed))
      out.push_back(sample_plant(d.plant_of(scale), Ts, &d.cost, false));
    return out;
  };
  const auto few = plants(500, 7), again = plants(500, 7), other = plants(500, 8), many = plants(5000, 7);
  const RobustStatistics a = robust_statistics(few, k, false, d.x0), b = robust_statistics(again, k, false, d.x0);
  CHECK(a.stable_fraction == b.stable_fraction);
  CHECK(a.cost_p50 == b.cost_p50);
  CHECK(robust_statistics(other, k, false, d.x0).stable_fraction != a.stable_fraction);
  const RobustStatistics all = robust_statistics(many, k, false, d.x0);
  INFO("stable fraction 500: " << a.stable_fraction << ", 5000: " << all.stable_fraction);
  REQUIRE(all.stable_fraction > 0.6);
  REQUIRE(all.stable_fraction < 0.99);
  // Binomial standard error of the 500-draw fraction; 4 sigma.
  const double se = std::sqrt(all.stable_fraction * (1 - all.stable_fraction) / 500);
  CHECK(std::abs(a.stable_fraction - all.stable_fraction) < 4 * se);
  // The 500-draw median lies between the 5000 draws' quantiles 0.5 -+ 4 sqrt(0.25 / 500)
  // (a distribution-free bound on a sample median); each draw's cost from a one-plant run.
  std::vector<double> costs;
  for (const auto& p : many) {
    const auto one = robust_statistics({p}, k, false, d.x0);
    costs.push_back(one.cost_p50 ? *one.cost_p50 : std::numeric_limits<double>::infinity());
  }
  std::sort(costs.begin(), costs.end());
  const auto quantile = [&](double q) { return costs[static_cast<std::size_t>(q * (costs.size() - 1))]; };
  const double spread = 4 * std::sqrt(0.25 / 500);
  REQUIRE(a.cost_p50);
  CHECK(*a.cost_p50 >= quantile(0.5 - spread));
  CHECK(*a.cost_p50 <= quantile(0.5 + spread));
  CHECK(all.cost_p50 == Approx(quantile(0.5)).epsilon(1e-3));
  // Unstable draws count as +infinity: with more than 5 % unstable the 95th percentile is null.
  CHECK_FALSE(all.cost_p95);
  CHECK_THROWS_AS(draw_scales(u, 0, 1), InputError);
}

TEST_CASE("uncertainty over any named parameters: vary and fit.json read the names the caller gives", "[margins]") {
  const std::vector<std::string> names = {"a", "b", "c"};
  const ParameterUncertainty v = uncertainty_from_vary("c=20%,a=10%", names);
  CHECK(v.names == names);
  REQUIRE(v.relative_covariance.rows() == 3);
  REQUIRE(v.relative_covariance.cols() == 3);
  CHECK(v.relative_covariance(0, 0) == Approx(0.01));
  CHECK(v.relative_covariance(1, 1) == 0.0);  // b not given: held at its nominal value
  CHECK(v.relative_covariance(2, 2) == Approx(0.04));
  CHECK(v.relative_covariance(0, 2) == 0.0);
  CHECK_THROWS_WITH(uncertainty_from_vary("delta=10%", names), Catch::Contains("with NAME a, b or c"));
  CHECK_THROWS_WITH(uncertainty_from_vary("", names), Catch::Contains("give a=P%, b=P% and/or c=P%"));
  // The QBall-X4's two names keep the messages users see.
  CHECK_THROWS_WITH(uncertainty_from_vary("m=5%", qball_parameter_names()),
                    Catch::Contains("is not NAME=PERCENT% with NAME delta or Kf"));
  CHECK_THROWS_WITH(uncertainty_from_vary("", qball_parameter_names()), Catch::Contains("give delta=P% and/or Kf=P%"));
  // The names are the parameter model's: none, an empty one or one twice is refused.
  for (const std::vector<std::string>& bad : {std::vector<std::string>{}, {"a", ""}, {"a", "b", "a"}}) {
    CHECK_THROWS_AS(uncertainty_from_vary("a=1%", bad), InputError);
    CHECK_THROWS_AS(uncertainty_from_fit("unused.json", bad), InputError);
  }
  test::Scratch dir("sdtk_test_margins_names_");
  const auto fit = dir.file("fit3.json", R"({"covariance": {"parameters": ["c", "a"], "values": [2.0, 10.0],
      "matrix": [[0.16, -0.4], [-0.4, 4.0]]}})");
  const ParameterUncertainty u = uncertainty_from_fit(fit, names);
  CHECK(u.relative_covariance(0, 0) == Approx(0.04));   // a: 4 / 10^2
  CHECK(u.relative_covariance(2, 2) == Approx(0.04));   // c: 0.16 / 2^2
  CHECK(u.relative_covariance(0, 2) == Approx(-0.02));  // -0.4 / (10 2)
  CHECK(u.relative_covariance(2, 0) == Approx(-0.02));
  CHECK(u.relative_covariance.row(1).isZero());
  CHECK(u.relative_covariance.col(1).isZero());
  CHECK_THROWS_WITH(uncertainty_from_fit(fit, {"a", "b"}), Catch::Contains("is neither a nor b"));
  CHECK_THROWS_WITH(uncertainty_from_fit(fit, {"a", "b", "d"}), Catch::Contains("is not one of a, b or d"));
  const auto none = dir.file("none.json", R"({"covariance": {"parameters": [], "values": [], "matrix": []}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(none, qball_parameter_names()),
                    Catch::Contains("covariance lists neither delta nor Kf"));
  const auto asymmetric = dir.file("asym3.json", R"({"covariance": {"parameters": ["a", "b", "c"],
      "values": [1.0, 1.0, 1.0], "matrix": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.5], [0.0, 0.4, 1.0]]}})");
  CHECK_THROWS_WITH(uncertainty_from_fit(asymmetric, names), Catch::Contains("the b-c entries differ: 0.5 and 0.4"));
}

TEST_CASE("draw_scales: 1 + R z with z filled from its last entry, truncated to positive scales", "[margins]") {
  // A diagonal covariance has R = diag(sigma): the scales are 1 + sigma_i z_i exactly, and z's
  // last entry takes the generator's first normal number (the order the draws always had).
  const ParameterUncertainty u{{"a", "b"}, (MatrixXd(2, 2) << 0.04, 0.0, 0.0, 0.0025).finished(), "test"};
  const auto scales = draw_scales(u, 3, 11);
  REQUIRE(scales.size() == 3);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  for (const auto& s : scales) {
    REQUIRE(s.size() == 2);
    const double z1 = normal(rng), z0 = normal(rng);
    CHECK(s(0) == Approx(1.0 + 0.2 * z0).epsilon(1e-15));
    CHECK(s(1) == Approx(1.0 + 0.05 * z1).epsilon(1e-15));
  }
  // Large deviations: every draw redrawn until each scale is positive; the statistics of the
  // kept ones are those of the truncated normal (mean above 1).
  const ParameterUncertainty wide{{"a", "b", "c"}, MatrixXd::Identity(3, 3), "wide"};
  const auto many = draw_scales(wide, 2000, 3);
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(3);
  for (const auto& s : many) {
    CHECK((s.array() > 0.0).all());
    mean += s / static_cast<double>(many.size());
  }
  // E[1 + z | z > -1] = 1 + phi(1) / Phi(1) = 1.2876; standard error about 0.017.
  for (int i = 0; i < 3; ++i) CHECK(mean(i) == Approx(1.2876).margin(0.08));
  CHECK(draw_scales(wide, 5, 9) == draw_scales(wide, 5, 9));
  ParameterUncertainty wrong = u;
  wrong.relative_covariance = MatrixXd::Identity(3, 3);
  CHECK_THROWS_WITH(draw_scales(wrong, 1, 1), Catch::Contains("must be 2x2"));
  wrong.names.clear();
  CHECK_THROWS_AS(draw_scales(wrong, 1, 1), InputError);
}

TEST_CASE("compare refuses an uncertainty over other parameters than the design's parameter model", "[margins]") {
  const CompareDesign d = qball_lqr_design({});
  CHECK(d.parameter_names == qball_parameter_names());
  CompareOptions o;
  o.rates_hz = {500.0};
  o.simulate = false;
  o.uncertainty = uncertainty_from_vary("a=10%", {"a"});
  o.robust_samples = 5;
  CHECK_THROWS_WITH(compare({d}, o), Catch::Contains("is over [a]; design 'lqr' has the parameters [delta, Kf]"));
  CompareDesign without = lqr_design(qball::x_position({}));
  o.uncertainty = uncertainty_from_vary("delta=10%", qball_parameter_names());
  CHECK_THROWS_WITH(compare({without}, o), Catch::Contains("needs a parameter model; design 'lqr' has none"));
}

TEST_CASE("intersample noise power equals a quadrature of the state covariance over the period", "[margins]") {
  const GeneralizedPlant p = qball_h2_design({}).plant;
  for (double Ts : {0.002, 0.05, 0.5}) {
    INFO("Ts " << Ts);
    // Simpson's rule on W(t) = int_0^t e^{As} B1 B1' e^{A's} ds from van_loan_noise.
    const int N = 200;
    double sum = 0.0;
    for (int i = 0; i <= N; ++i) {
      const double t = Ts * i / N;
      const double w = (i == 0 || i == N) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      const MatrixXd W = t == 0.0
                             ? MatrixXd::Zero(p.states(), p.states())
                             : van_loan_noise(p.A, p.B1, MatrixXd::Identity(p.disturbances(), p.disturbances()), t).Qd;
      sum += w * (p.C1 * W * p.C1.transpose()).trace();
    }
    CHECK(intersample_noise_power(p, Ts) == Approx(sum * Ts / (3.0 * N) / Ts).epsilon(1e-8));
  }
}

TEST_CASE("compare with --vary: JSON keys, the recommendation meets the margins, refused options", "[margins]") {
  test::Scratch dir("sdtk_test_margins_cli_");
  const auto out = dir.path("report");
  const auto j =
      test::run_json("compare --rates 500,100 --no-simulation --vary delta=10%,Kf=5% --samples 50 --json --out " + out);
  REQUIRE(j["uncertainty"].is_object());
  CHECK(j["uncertainty"]["samples"] == 50);
  for (const auto& d : j["designs"]) {
    for (const auto& x : d["rates"]) {
      INFO(d["design"] << " " << d["method"] << " " << x["Ts"]);
      test::require_keys(x, {"delay_margin_s", "delay_margin_capped", "gain_margin", "robust"});
      if (d["method"] == "continuous") {
        CHECK(x["delay_margin_s"].is_null());
        CHECK(x["robust"].is_null());
        continue;
      }
      REQUIRE(x["robust"].is_object());
      test::require_keys(x["robust"],
                         {"samples", "stable_fraction", "cost_p50", "cost_p95", "h2_norm_p50", "h2_norm_p95"});
      if (d["design"] == "lqr") CHECK(x["robust"]["h2_norm_p50"].is_null());
      CHECK(x["delay_margin_s"].is_null() == !x["stable"].get<bool>());
      if (x["stable"].get<bool>()) {
        CHECK(x["gain_margin"][0].get<double>() < 1.0);
        CHECK(x["gain_margin"][1].get<double>() > 1.0);
      }
    }
  }
  for (const auto& rec : j["recommendations"]) {
    REQUIRE(rec["method"].is_string());
    for (const auto& d : j["designs"]) {
      if (d["design"] != rec["design"] || d["method"] != rec["method"]) continue;
      const auto& at = d["rates"][0];  // 500 Hz, the lab rate
      CHECK(at["delay_margin_s"].get<double>() >= at["Ts"].get<double>());
      CHECK(at["robust"]["stable_fraction"].get<double>() >= 0.99);
    }
    CHECK_THAT(rec["reason"].get<std::string>(),
               Catch::Contains("delay margin") && Catch::Contains("gain margin") && Catch::Contains("parameter draws"));
  }
  // report.md: one margins row per sampled method at the lab rate, the JSON's numbers.
  std::ifstream md_file(out + "/report.md");
  const std::string md((std::istreambuf_iterator<char>(md_file)), std::istreambuf_iterator<char>());
  for (const auto& d : j["designs"]) {
    if (d["method"] == "continuous") continue;
    const auto& at = d["rates"][0];
    const double tau = at["delay_margin_s"];
    const std::string row =
        fmt::format("| {} | {:.6g} | {:.6g} | [{:.6g}, {:.6g}] | {:.6g} |", d["method"].get<std::string>(), 1e3 * tau,
                    tau / at["Ts"].get<double>(), at["gain_margin"][0].get<double>(),
                    at["gain_margin"][1].get<double>(), at["robust"]["stable_fraction"].get<double>());
    INFO(row);
    CHECK(md.find(row) != std::string::npos);
  }
  CHECK(std::filesystem::file_size(out + "/robustness.png") > 10000);
  const auto plant = dir.file("plant.yaml", "A: [[-1]]\nB: [[1]]\n");
  test::check_error("compare --plant " + plant + " --vary delta=10% --no-simulation", 1, {"--vary", "--plant"});
  test::check_error("compare --plant " + plant + " --uncertainty " + plant + " --no-simulation", 1,
                    {"--uncertainty", "--plant"});
  test::check_error("compare --samples 100 --no-simulation", 1, {"--samples"});
  test::check_error("compare --vary delta=10 --no-simulation", 1, {"--vary", "%"});
  test::check_error("compare --vary delta=10% --samples 0 --no-simulation", 1, {"--samples"});
  const auto fit =
      dir.file("fit.json", R"({"covariance": {"parameters": ["delta"], "values": [15.0], "matrix": [[1.0]]}})");
  test::check_error("compare --vary delta=10% --uncertainty " + fit + " --no-simulation", 1,
                    {"--uncertainty", "--vary"});
  test::check_error("compare --uncertainty " + plant + " --no-simulation", 2, {plant});
  // File problems are bad input (exit 2, the path named), as for every other file option.
  const std::string missing = dir.path("no_fit.json");
  test::check_error("compare --uncertainty " + missing + " --no-simulation", 2, {missing, "no such file"});
  const std::string folder = dir.path("");
  test::check_error("compare --uncertainty " + folder + " --no-simulation", 2, {folder, "directory"});
}

TEST_CASE("identify --out writes the delta-Kf covariance that compare --uncertainty reads", "[margins]") {
  test::Scratch dir("sdtk_test_margins_identify_");
  const auto log = dir.path("sim.csv");
  REQUIRE(test::run_cli("simulate-log -o " + log + " --excitation prbs --noise 0.1 --seed 3").exit_code == 0);
  const auto out = dir.path("fit");
  REQUIRE(test::run_cli("identify " + log + " --time t --input u --output y --out " + out).exit_code == 0);
  std::ifstream in(out + "/fit.json");
  const auto j = nlohmann::json::parse(in);
  const auto& cov = j["covariance"];
  REQUIRE(cov["parameters"] == nlohmann::json({"delta", "Kf"}));
  for (int i = 0; i < 2; ++i) {
    const auto& e = j["parameters"][cov["parameters"][i].get<std::string>()];
    const double s = std::max(e["std"].get<double>(), e["std_colored"].get<double>());
    CHECK(cov["matrix"][i][i].get<double>() == Approx(s * s).epsilon(1e-12));
    CHECK(cov["values"][i].get<double>() == e["value"].get<double>());
  }
  const double c01 = cov["matrix"][0][1], c10 = cov["matrix"][1][0];
  CHECK(c01 == c10);
  CHECK(std::abs(c01) < std::sqrt(cov["matrix"][0][0].get<double>() * cov["matrix"][1][1].get<double>()));
  const auto r =
      test::run_json("compare --rates 500 --no-simulation --uncertainty " + out + "/fit.json --samples 20 --json");
  CHECK(r["uncertainty"]["source"] == out + "/fit.json");
  CHECK(r["designs"][1]["rates"][0]["robust"]["samples"] == 20);
}
