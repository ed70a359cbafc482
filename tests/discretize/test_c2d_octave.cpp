// c2d against GNU Octave 7.3 with the control package 3.4 (SLICOT-backed): data/c2d_octave.json,
// written by data/c2d_octave.m, holds for every plant x Ts x method Octave's frequency
// response on a 12-point grid up to 0.95 Nyquist, its poles and its DC gain. Realizations
// differ (Octave's matched and impulse go through zpk/tf), so only realization-independent
// invariants are compared:
//   - frequency response, 1e-9 relative to max(|H|, floor) (floor: see kFloor below),
//     with three documented differences of Octave handled explicitly (see the cases below:
//     its matched gain rule with a pole at s = 0, its impulse of repeated poles, and a pole
//     it cancels in the stiff impulse invariant);
//   - poles, only for plants whose continuous poles are distinct (a k-fold pole is only
//     eps^(1/k) accurate in any eigenvalue or root solver, and Octave's values for the poles
//     at 0 of the integrator chains are visibly split, e.g. 1 +- 3e-4 i at 5 ms);
//   - DC gain, only for plants without a pole at s = 0 (z = 1): Octave returns finite
//     numbers (0, 1e-9, -6e11) there instead of infinity.
// Octave's impulse is unscaled, h_d[k] = h(kTs); sdtk follows MATLAB, h_d[k] = Ts h(kTs),
// so sdtk's impulse response is divided by Ts before comparing.
// Octave's c2d has no forward or backward Euler: those two sdtk methods are absent from the
// file and are covered by the exact frequency-response identities in test_c2d.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <fstream>
#include <algorithm>
#include <functional>
#include <map>
#include <set>

#include "discretize_plants.h"
#include "sdtk/discretize/c2d.h"
#include "support.h"

using namespace sdtk;
using cd = std::complex<double>;
using nlohmann::json;

namespace {

const json& octave() {
  static const json j = [] {
    std::ifstream in(test::source_path("tests/discretize/data/c2d_octave.json"));
    if (!in) throw std::runtime_error("cannot open tests/discretize/data/c2d_octave.json");
    return json::parse(in);
  }();
  return j;
}

// Octave's jsonencode writes an n x 1 or 1 x n matrix as a flat list and a 1 x 1 as a number.
Eigen::MatrixXd octave_matrix(const json& j, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  if (j.is_number()) {
    REQUIRE(rows * cols == 1);
    m(0, 0) = j.get<double>();
  } else if (!j.empty() && j[0].is_number()) {
    REQUIRE(static_cast<Eigen::Index>(j.size()) == rows * cols);
    for (Eigen::Index i = 0; i < rows * cols; ++i) m(i / cols, i % cols) = j[i].get<double>();
  } else {
    m = test::matrix_from_json(j);
    REQUIRE((m.rows() == rows && m.cols() == cols));
  }
  return m;
}

// A list of numbers; jsonencode writes a one-element list as a bare number.
std::vector<double> numbers(const json& j) {
  if (j.is_number()) return {j.get<double>()};
  return j.get<std::vector<double>>();
}

Eigen::VectorXcd octave_poles(const json& c) {
  const auto re = numbers(c["poles_re"]), im = numbers(c["poles_im"]);
  Eigen::VectorXcd p(re.size());
  for (std::size_t i = 0; i < re.size(); ++i) p(i) = cd(re[i], im[i]);
  return p;
}

const test::NamedPlant& plant_named(const std::string& name) {
  static const std::vector<test::NamedPlant> plants = test::discretize_plants();
  for (const auto& p : plants)
    if (p.name == name) return p;
  FAIL("no test plant " << name);
  throw std::logic_error("unreachable");
}

int poles_at_zero(const test::NamedPlant& p) { return static_cast<int>((p.exact_poles.array().abs() == 0.0).count()); }

// The sdtk discretization of one case.
StateSpace sdtk_c2d(const json& c) {
  const C2dMethod m = c2d_method_from_string(c["method"].get<std::string>());
  return c2d(plant_named(c["plant"]).sys, c["Ts"].get<double>(), m, {octave()["prewarp_rad_s"].get<double>()});
}

// sdtk's response at e^{j w Ts} in Octave's convention (impulse unscaled: divided by Ts).
cd sdtk_response(const StateSpace& d, const std::string& method, double w) {
  const cd h = transfer_at(d, std::exp(cd(0, w * d.Ts)))(0, 0);
  return method == "impulse" ? h / d.Ts : h;
}

cd octave_response(const json& c, std::size_t i) { return {c["H_re"][i].get<double>(), c["H_im"][i].get<double>()}; }

// The floor of the relative error: 1e-7 of the largest |H| on the grid. Tustin and prewarp
// put the QBall plant's five zeros at infinity at z = -1, so at the grid's last point
// (0.95 Nyquist) |H| is 3e-15 of the peak at 1 ms and 1e-11 at 5 ms; Octave's value there is
// off by 6e-4 resp. 3e-3 of that tiny |H| (the rounding of C (zI - A)^-1 B is relative to
// the terms that cancel, not to their difference), while sdtk's is exact to 1e-9 relative
// even there (test_c2d.cpp checks it without a floor against H(j (2/T) tan(wT/2))). The
// absolute error is 2e-8 of the peak at most; every other point of every case is checked
// fully relative (the floor is below its |H|).
constexpr double kFloor = 1e-7;

// |H_sdtk - H_octave| / max(|H_octave|, kFloor max|H_octave|) at each grid point, with sdtk's
// response passed through `adjust(z, H)` first (identity unless a case says otherwise).
std::vector<double> response_errors(const json& c, const std::function<cd(cd, cd)>& adjust = {}) {
  const StateSpace d = sdtk_c2d(c);
  const std::string method = c["method"];
  double peak = 0.0;
  for (std::size_t i = 0; i < c["w"].size(); ++i) peak = std::max(peak, std::abs(octave_response(c, i)));
  std::vector<double> errors;
  for (std::size_t i = 0; i < c["w"].size(); ++i) {
    const double w = c["w"][i].get<double>();
    const cd z = std::exp(cd(0, w * d.Ts)), want = octave_response(c, i);
    const cd got = adjust ? adjust(z, sdtk_response(d, method, w)) : sdtk_response(d, method, w);
    errors.push_back(std::abs(got - want) / std::max(std::abs(want), kFloor * peak));
  }
  return errors;
}

double worst(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

bool is(const json& c, const char* plant, const char* method) { return c["plant"] == plant && c["method"] == method; }

// The cases whose Octave value is not compared as it is (handled by their own test cases).
bool special(const json& c) {
  const auto& plant = plant_named(c["plant"]);
  const std::string m = c["method"];
  return (m == "matched" && poles_at_zero(plant) > 0) || (m == "impulse" && !plant.simple_poles) ||
         (is(c, "stiff", "impulse") && octave_poles(c).size() < 2);
}

// K and a of the QBall X subsystem X(s)/u(s) = K / (s^4 (s + a)) (3.32).
std::pair<long double, long double> qball_k_a() {
  const StateSpace& q = plant_named("qball_x").sys;
  return {static_cast<long double>(q.A(0, 1)) * q.A(1, 2) * q.A(2, 3) * q.A(3, 4) * q.B(4, 0),
          -static_cast<long double>(q.A(4, 4))};
}

using cld = std::complex<long double>;

}  // namespace

TEST_CASE("the Octave file: plants equal the test plants, every plant x Ts x method present (Octave has no Euler)",
          "[octave]") {
  const json& o = octave();
  CHECK_THAT(o["about"].get<std::string>(), Catch::Contains("control 3.4"));
  const std::set<std::string> octave_methods{"zoh", "foh", "tustin", "prewarp", "matched", "impulse"};
  std::map<std::string, int> per_method;
  for (const auto& p : o["plants"]) {
    const auto& mine = plant_named(p["name"]);
    const auto n = mine.sys.states();
    INFO(mine.name);
    // The same numbers as sdtk's test plants (qball_x: Table 3.1 in (3.32)); 1e-12 for the
    // QBall's 9.81 and 1600 from the parameters.
    CHECK(test::relative_difference(octave_matrix(p["A"], n, n), mine.sys.A) < 1e-12);
    CHECK(test::relative_difference(octave_matrix(p["B"], n, 1), mine.sys.B) < 1e-12);
    CHECK(test::relative_difference(octave_matrix(p["C"], 1, n), mine.sys.C) < 1e-12);
    CHECK(test::relative_difference(octave_matrix(p["D"], 1, 1), mine.sys.D) < 1e-12);
    for (double T : test::test_periods()) {
      for (const auto& m : octave_methods) {
        if (m == "impulse" && mine.sys.D(0, 0) != 0.0) continue;  // no impulse invariant of a Dirac
        int found = 0;
        for (const auto& c : o["cases"])
          if (c["plant"] == mine.name && c["Ts"].get<double>() == T && c["method"] == m) ++found;
        INFO("Ts = " << T << " " << m);
        CHECK(found == 1);
        per_method[m] += found;
      }
    }
  }
  // Every sdtk method but the two Eulers (not in Octave's c2d) is in the file.
  for (const auto method : all_c2d_methods()) {
    const std::string m = to_string(method);
    INFO(m);
    CHECK(octave_methods.count(m) == (method == C2dMethod::kEuler || method == C2dMethod::kBackwardEuler ? 0u : 1u));
  }
  CHECK(per_method["zoh"] == 20);
  CHECK(per_method["impulse"] == 16);  // resonant_biproper has D != 0
  CHECK(o["cases"].size() == 116);
}

TEST_CASE("c2d frequency response equals Octave's to 1e-9 (zoh, foh, tustin, prewarp, matched, impulse)", "[octave]") {
  std::map<std::string, int> per_method;
  int compared = 0;
  for (const auto& c : octave()["cases"]) {
    if (special(c)) continue;
    INFO(c["plant"].get<std::string>() << " Ts = " << c["Ts"].get<double>() << " " << c["method"].get<std::string>());
    CHECK(worst(response_errors(c)) < 1e-9);
    ++per_method[c["method"]];
    ++compared;
  }
  // All 20 cases of zoh, foh, tustin, prewarp; matched of the stiff and resonant plants;
  // impulse of the singular plant (the others have their own test cases below).
  CHECK(per_method.size() == 6);
  CHECK(compared == 4 * 20 + 8 + 4);
}

TEST_CASE("matched with a pole at s = 0: Octave's gain rule, poles and zeros to 1e-9", "[octave]") {
  // Octave 3.4 (@tf/__c2d__) matches the gain at DC unless a pole or zero lies within
  // sqrt(eps) of s = 0; then at the real point s = 0.1/Ts, z = e^{0.1}. sdtk matches the
  // low-frequency asymptote s^k H(s) (docs/discretize.md), so the two differ by a constant
  // gain (1.05 for the triple integrator). Applying Octave's rule to sdtk's own result,
  // H_d(z) H(0.1/Ts) / H_d(e^0.1), must reproduce Octave's response: that checks every
  // mapped pole and zero, and the gain rule, to 1e-9.
  for (const char* name : {"singular", "triple_integrator"}) {
    for (const auto& c : octave()["cases"]) {
      if (!is(c, name, "matched")) continue;
      const double T = c["Ts"].get<double>();
      INFO(name << " Ts = " << T);
      const StateSpace d = sdtk_c2d(c);
      const cd at = transfer_at(plant_named(name).sys, 0.1 / T)(0, 0), at_d = transfer_at(d, std::exp(0.1))(0, 0);
      CHECK(worst(response_errors(c, [&](cd, cd h) { return h * at / at_d; })) < 1e-9);
      // The unscaled responses differ by that constant: the conventions really differ.
      CHECK(std::abs(at / at_d - 1.0) > 1e-3);
    }
  }
}

TEST_CASE("matched of the QBall X subsystem: Octave within its root accuracy, sdtk exact in closed form", "[octave]") {
  // Octave computes the 4-fold pole at s = 0 of K/(s^4 (s + a)) as roots of the
  // denominator polynomial, which only eps^(1/4) accuracy allows: the roots come out split
  // by delta around 0, and a split pole turns s^4 into s^4 - delta^4, a relative change of
  // (delta/w)^4 that is largest at the grid's first point w0 and falls off as w^-4. Measured
  // there: 1.1e-7 (1 ms) .. 5.2e-7 (5 ms). The tolerance is 1e-6 (w0/w)^4 + 1e-9, that
  // error's form with a 2x margin, so from the fourth grid point on it is 1e-9 again.
  // The independent check of sdtk: the closed form of the matched map,
  //   H_d(z) = k (z + 1)^4 / ((z - 1)^4 (z - e^{-aT})),  k = K T^4 (1 - e^{-aT}) / (16 a),
  // (four of the five zeros at infinity to z = -1; k from ((z-1)/T)^4 H_d -> K/a at z = 1),
  // to 1e-9 at every grid point.
  const auto [K, a] = qball_k_a();
  int cases = 0;
  for (const auto& c : octave()["cases"]) {
    if (!is(c, "qball_x", "matched")) continue;
    ++cases;
    const double T = c["Ts"].get<double>();
    INFO("Ts = " << T);
    const std::vector<double> e = response_errors(c);
    const double w0 = c["w"][0].get<double>();
    for (std::size_t i = 0; i < e.size(); ++i) {
      const double w = c["w"][i].get<double>();
      INFO("w = " << w);
      CHECK(e[i] < 1e-9 + 1e-6 * std::pow(w0 / w, 4));
    }
    const StateSpace d = sdtk_c2d(c);
    const long double LT = T, pole = std::exp(-a * LT), k = K * std::pow(LT, 4) * (1 - pole) / (16 * a);
    for (const auto& wj : c["w"]) {
      const cld z = std::exp(cld(0, wj.get<double>() * LT));
      const cld want = k * std::pow(z + 1.0L, 4) / (std::pow(z - 1.0L, 4) * (z - pole));
      const cd got = transfer_at(d, cd(z))(0, 0);
      CHECK(std::abs(cld(got) - want) < 1e-9L * std::abs(want));
    }
  }
  CHECK(cases == 4);
}

TEST_CASE("impulse of the integrator chains: sdtk against the closed-form z-transforms", "[octave]") {
  // Octave's impulse invariant of repeated poles (through tf residues) is not a reference:
  // for the QBall plant its response differs from the exact one by a factor ~1e-3 at 1 ms
  // (5e-4 relative at 50 ms), its realization of the triple integrator has six poles for a
  // third-order plant (1e-6 relative off). So sdtk is checked here against the exact
  // z-transforms of the sampled impulse responses, in Octave's unscaled convention, on
  // Octave's grids (1e-9 relative):
  //   1/s^3:            h(t) = t^2/2,  sum h(kT) z^-k = T^2 z (z + 1) / (2 (z - 1)^3);
  //   K/(s^4 (s + a)):  residues 1/a^4 at -a and (-1)^(4-j) / a^(5-j) for 1/s^j, with
  //                     Z{t^(j-1)/(j-1)!} = T^(j-1)/(j-1)! z A_(j-1)(z) / (z - 1)^j (Eulerian
  //                     polynomials 1, 1, z + 1, z^2 + 4z + 1), in long double: the sum
  //                     cancels (aT)^4 ~ 5e-8 at 1 ms.
  const auto [K, a] = qball_k_a();
  int cases = 0;
  for (const auto& c : octave()["cases"]) {
    if (c["method"] != "impulse" || plant_named(c["plant"]).simple_poles) continue;
    ++cases;
    const double T = c["Ts"].get<double>();
    const bool chain3 = c["plant"] == "triple_integrator";
    INFO(c["plant"].get<std::string>() << " Ts = " << T);
    const StateSpace d = sdtk_c2d(c);
    for (const auto& wj : c["w"]) {
      const long double LT = T;
      const cld z = std::exp(cld(0, wj.get<double>() * LT)), q = z - 1.0L;
      cld want;
      if (chain3) {
        want = LT * LT * z * (z + 1.0L) / (2.0L * q * q * q);
      } else {
        const cld E[4] = {z / q, z / (q * q), z * (z + 1.0L) / (q * q * q),
                          z * (z * z + 4.0L * z + 1.0L) / (q * q * q * q)};
        want = z / (z - std::exp(-a * LT)) / std::pow(a, 4);
        long double factorial = 1;
        for (int j = 1; j <= 4; ++j) {
          if (j > 1) factorial *= (j - 1);
          want += ((4 - j) % 2 ? -1.0L : 1.0L) / std::pow(a, 5 - j) * std::pow(LT, j - 1) / factorial * E[j - 1];
        }
        want *= K;
      }
      const cd got = sdtk_response(d, "impulse", wj.get<double>());
      CHECK(std::abs(cld(got) - want) < 1e-9L * std::abs(want));
    }
  }
  CHECK(cases == 8);
}

TEST_CASE("impulse of the stiff plant: Octave cancels the pole e^{-1e4 Ts} against the zero at 0", "[octave]") {
  // sdtk's impulse invariant T (r1 z/(z - e^{-T}) + r2 z/(z - p)), p = e^{-1e4 T}, has a zero
  // at z = 0 and the pole p next to it (4.5e-5 at 1 ms, below 2e-22 from 5 ms on); Octave's
  // tf conversion cancels the pair (its result has one pole), which at 1 ms changes the
  // response by up to 4.5e-5 relative. Applying the same cancellation to sdtk's response,
  // H (z - p)/z, must reproduce Octave's to 1e-9 (and its DC gain); unchanged, sdtk's is the
  // exact one (test_c2d.cpp checks it against the residue formula).
  int cases = 0;
  for (const auto& c : octave()["cases"]) {
    if (!is(c, "stiff", "impulse")) continue;
    ++cases;
    const double T = c["Ts"].get<double>();
    INFO("Ts = " << T);
    REQUIRE(octave_poles(c).size() == 1);
    const double p = std::exp(-1e4 * T);
    CHECK(worst(response_errors(c, [&](cd z, cd h) { return h * (z - p) / z; })) < 1e-9);
    if (T == 0.001) CHECK(worst(response_errors(c)) > 1e-6);  // without it they do differ
    const double dc = (*dc_gain(sdtk_c2d(c)))(0, 0) / T * (1.0 - p);
    CHECK(std::abs(dc - c["dc_gain"].get<double>()) < 1e-9 * std::abs(dc));
  }
  CHECK(cases == 4);
}

TEST_CASE("poles equal Octave's where the continuous poles are distinct (1e-9)", "[octave]") {
  int checked = 0;
  for (const auto& c : octave()["cases"]) {
    const auto& plant = plant_named(c["plant"]);
    if (!plant.simple_poles) continue;
    INFO(c["plant"].get<std::string>() << " Ts = " << c["Ts"].get<double>() << " " << c["method"].get<std::string>());
    const Eigen::VectorXcd want = octave_poles(c);
    if (is(c, "stiff", "impulse")) {  // Octave cancelled the pole near 0 (see above); the other one
      CHECK(std::abs(want(0) - std::exp(-c["Ts"].get<double>())) < 1e-9);
      continue;
    }
    CHECK(test::pole_set_distance(poles(sdtk_c2d(c)), want) < 1e-9);
    ++checked;
  }
  CHECK(checked == 3 * 4 * 6 - 4 - 4);  // singular, stiff, resonant; no impulse for resonant; stiff impulse above
}

TEST_CASE("DC gain equals Octave's without a pole at z = 1 (with one, sdtk reports none)", "[octave]") {
  int compared = 0;
  for (const auto& c : octave()["cases"]) {
    const auto& plant = plant_named(c["plant"]);
    const std::string method = c["method"];
    INFO(plant.name << " Ts = " << c["Ts"].get<double>() << " " << method);
    const StateSpace d = sdtk_c2d(c);
    const auto dc = dc_gain(d);
    if (poles_at_zero(plant) > 0) {
      CHECK_FALSE(dc);  // infinite: Octave's finite value there is not compared
      continue;
    }
    REQUIRE(dc);
    REQUIRE(c["dc_gain"].is_number());
    if (method == "impulse") continue;  // the stiff impulse: with Octave's cancellation, above
    const double mine = (*dc)(0, 0);
    const double theirs = c["dc_gain"].get<double>();
    CHECK(std::abs(mine - theirs) < 1e-9 * std::abs(theirs));
    ++compared;
  }
  CHECK(compared == 2 * 4 * 5);  // stiff and resonant_biproper, every method but impulse
}
