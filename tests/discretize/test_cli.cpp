// sdtk c2d, d2c and lqrd through the program: the --json keys of docs/discretize.md, their
// values against the library calls (the CLI only parses, calls and prints, so 1e-12), the
// effect of --prewarp and --delay, and bad input that exits 2 with the file or option named.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <unistd.h>

#include "discretize_plants.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/delay.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/lqr.h"
#include "cli_support.h"

using namespace sdtk;
using namespace sdtk::test;  // run_cli, run_json, check_error, require_keys, matrix_from_json
using nlohmann::json;
using cd = std::complex<double>;

namespace {

// Input and output files of this process (created on first use), removed at exit.
const Scratch& scratch() {
  static const Scratch s("sdtk_discretize_cli_");
  return s;
}

Eigen::VectorXcd poles_from_json(const json& j) {
  Eigen::VectorXcd p(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) p(i) = cd(j[i][0].get<double>(), j[i][1].get<double>());
  return p;
}

// The JSON system as a StateSpace.
StateSpace system_from_json(const json& j) {
  return {matrix_from_json(j["A"]), matrix_from_json(j["B"]), matrix_from_json(j["C"]), matrix_from_json(j["D"]),
          j["Ts"].get<double>()};
}

// max |a - b| / max(1, |b|) over all four matrices (same shapes required).
double system_difference(const StateSpace& a, const StateSpace& b) {
  const auto diff = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
    return x.rows() == y.rows() && x.cols() == y.cols() ? test::relative_difference(x, y)
                                                        : std::numeric_limits<double>::infinity();
  };
  return std::max({diff(a.A, b.A), diff(a.B, b.B), diff(a.C, b.C), diff(a.D, b.D)});
}

// (s^2 + 10 s + 50) / (s (s^2 + 2 s + 100)): an integrator (infinite DC gain) and a lightly
// damped resonance at 9.95 rad/s, where Tustin's frequency warping shows.
const char* kPlant = R"(A: [[0, 1, 0], [0, 0, 1], [0, -100, -2]]
B: [[0], [0], [1]]
C: [[50, 10, 1]]
D: [[0]]
)";
// The integrator moved to s = -1 and D = 0.5: finite DC gain, biproper.
const char* kStablePlant = R"(A: [[-1, 1, 0], [0, 0, 1], [0, -100, -2]]
B: [[0], [0], [1]]
C: [[50, 10, 1]]
D: [[0.5]]
)";

}  // namespace

TEST_CASE("sdtk c2d --json: documented keys, values equal to the library c2d") {
  const std::string file = scratch().file("plant.yaml", kPlant);
  const StateSpace plant = load_state_space(file);
  for (const char* method : {"zoh", "foh", "tustin", "matched", "impulse", "euler", "backward-euler"}) {
    INFO(method);
    const json j = run_json(fmt::format("c2d --plant {} --Ts 0.01 --method {} --json", file, method));
    require_keys(j, {"A", "B", "C", "D", "Ts", "method", "poles", "dc_gain", "kind", "delay_s"});
    CHECK(j["method"] == method);
    CHECK(j["kind"] == "plant");
    CHECK(j["Ts"].get<double>() == 0.01);
    CHECK(j["delay_s"].get<double>() == 0.0);
    CHECK_FALSE(j.contains("prewarp_rad_s"));  // only with prewarp
    const StateSpace want = c2d(plant, 0.01, c2d_method_from_string(method));
    CHECK(system_difference(system_from_json(j), want) < 1e-14);  // JSON keeps 17 digits
    CHECK(test::pole_set_distance(poles_from_json(j["poles"]), poles(want)) < 1e-14);
    CHECK(j["dc_gain"].is_null());  // the integrator: pole at z = 1
  }
  // A plant without integrator: the DC gain is the continuous one (every method but impulse).
  const std::string stable = scratch().file("stable.yaml", kStablePlant);
  const auto dc = dc_gain(load_state_space(stable));
  REQUIRE(dc);
  const json j = run_json("c2d --plant " + stable + " --Ts 0.01 --method zoh --json");
  REQUIRE(j["dc_gain"].is_array());
  CHECK(std::abs(matrix_from_json(j["dc_gain"])(0, 0) - (*dc)(0, 0)) < 1e-9 * std::abs((*dc)(0, 0)));
}

TEST_CASE("sdtk c2d without --plant: the ZOH X subsystem, four poles at z = 1, DC gain null") {
  const json j = run_json("c2d --Ts 0.005 --json");
  const auto ref = test::qball_reference()["zoh_Ts_0.005"];
  CHECK((matrix_from_json(j["A"]) - matrix_from_json(ref["Ad"])).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((matrix_from_json(j["B"]) - matrix_from_json(ref["Bd"])).cwiseAbs().maxCoeff() < 1e-12);
  const Eigen::VectorXcd p = poles_from_json(j["poles"]);
  // A 4-fold eigenvalue is only eps^(1/4) ~ 1e-4 accurate; the simple one to rounding.
  CHECK(((p.array() - cd(1.0, 0.0)).abs() < 1e-3).count() == 4);
  CHECK(((p.array() - std::exp(-15.0 * 0.005)).abs() < 1e-12).count() == 1);
  CHECK(j["dc_gain"].is_null());
}

TEST_CASE("sdtk c2d --prewarp: differs from tustin and is exact at the prewarp frequency") {
  const std::string file = scratch().file("plant.yaml", kPlant);
  const StateSpace plant = load_state_space(file);
  const double T = 0.02, w = 9.95;  // near the resonance, where Tustin's frequency warping shows
  const json pw = run_json(fmt::format("c2d --plant {} --Ts {} --method prewarp --prewarp {} --json", file, T, w));
  const json tu = run_json(fmt::format("c2d --plant {} --Ts {} --method tustin --json", file, T));
  CHECK(pw["prewarp_rad_s"].get<double>() == w);
  const StateSpace dp = system_from_json(pw), dt = system_from_json(tu);
  CHECK(system_difference(dp, c2d(plant, T, C2dMethod::kPrewarp, {w})) < 1e-14);
  const cd z = std::exp(cd(0, w * T)), h = transfer_at(plant, cd(0, w))(0, 0);
  const double prewarp_error = std::abs(transfer_at(dp, z)(0, 0) - h) / std::abs(h);
  const double tustin_error = std::abs(transfer_at(dt, z)(0, 0) - h) / std::abs(h);
  CHECK(prewarp_error < 1e-9);
  CHECK(tustin_error > 1e-3);  // Tustin maps w to (2/T) tan(wT/2), 0.3 % off here
}

TEST_CASE("sdtk c2d --delay: the augmented plant of the library, one state per pending input") {
  const std::string file = scratch().file("plant.yaml", kPlant);
  const StateSpace plant = load_state_space(file);
  const double T = 0.01;
  for (double delay : {0.01, 0.004, 0.025}) {  // one sample, a fraction, two and a half
    INFO("delay " << delay);
    const json j = run_json(fmt::format("c2d --plant {} --Ts {} --delay {} --json", file, T, delay));
    CHECK(j["delay_s"].get<double>() == delay);
    const StateSpace d = system_from_json(j);
    CHECK(system_difference(d, zoh_with_input_delay(plant, T, delay)) < 1e-14);
    const int pending = static_cast<int>(std::ceil(delay / T - 1e-9));
    CHECK(d.states() == plant.states() + pending);
    // A delay only adds poles at z = 0; the frequency response gets the factor e^{-j w delay}
    // only for whole samples, so check that case against the undelayed ZOH.
    if (std::abs(delay / T - std::round(delay / T)) < 1e-12) {
      const StateSpace undelayed = c2d(plant, T, C2dMethod::kZoh);
      const double w = 3.0;
      const cd z = std::exp(cd(0, w * T));
      const cd want = transfer_at(undelayed, z)(0, 0) * std::pow(z, -std::round(delay / T));
      CHECK(std::abs(transfer_at(d, z)(0, 0) - want) < 1e-9 * std::abs(want));
    }
  }
  // Whole samples work with other methods; a fraction only with zoh.
  const json t = run_json(fmt::format("c2d --plant {} --Ts {} --method tustin --delay 0.02 --json", file, T));
  CHECK(system_from_json(t).states() == plant.states() + 2);
  check_error(fmt::format("c2d --plant {} --Ts {} --method tustin --delay 0.015", file, T), 2, {"--delay", "zoh"});
}

TEST_CASE("sdtk d2c --json: documented keys and the round trip d2c(c2d(P)) = P") {
  const std::string file = scratch().file("stable.yaml", kStablePlant);
  const StateSpace plant = load_state_space(file);
  for (const auto& [method, extra] :
       {std::pair{"zoh", ""}, std::pair{"tustin", ""}, std::pair{"prewarp", " --prewarp 7"}}) {
    INFO(method);
    const std::string sampled = scratch().path(fmt::format("sampled_{}.yaml", method));
    const auto r =
        run_cli(fmt::format("c2d --plant {} --Ts 0.01 --method {}{} --out {}", file, method, extra, sampled));
    REQUIRE(r.exit_code == 0);
    const json j = run_json(fmt::format("d2c --plant {} --method {}{} --json", sampled, method, extra));
    require_keys(j, {"A", "B", "C", "D", "Ts", "method", "poles", "dc_gain", "from_Ts"});
    CHECK(j["Ts"].get<double>() == 0.0);
    CHECK(j["from_Ts"].get<double>() == 0.01);
    CHECK(j["method"] == method);
    CHECK(system_difference(system_from_json(j), plant) < 1e-9);
    CHECK(test::pole_set_distance(poles_from_json(j["poles"]), poles(plant)) < 1e-9);
    REQUIRE(j["dc_gain"].is_array());
    CHECK(matrix_from_json(j["dc_gain"])(0, 0) == Approx((*dc_gain(plant))(0, 0)).epsilon(1e-9));
  }
  // Without --plant: the 5 ms ZOH X subsystem goes back to (3.32).
  const json j = run_json("d2c --json");
  CHECK(test::relative_difference(matrix_from_json(j["A"]), qball::x_position(qball::Parameters{}).A) < 1e-9);
  CHECK(j["dc_gain"].is_null());
}

TEST_CASE("sdtk lqrd --json: documented keys, the library design, a stabilizing gain on the ZOH plant") {
  const std::string file = scratch().file("plant.yaml", kPlant);
  const StateSpace plant = load_state_space(file);
  const double T = 0.02;
  const json j = run_json(fmt::format("lqrd --plant {} --Ts {} --json", file, T));
  require_keys(j, {"K", "X", "eig", "Qd", "Rd", "Nd", "Ad", "Bd", "residual", "rcond", "Ts"});
  CHECK(j["Ts"].get<double>() == T);
  const LqrdDesign want = lqrd(plant.A, plant.B, output_weights(plant.C, 1, 1.0), T);
  const Eigen::MatrixXd K = matrix_from_json(j["K"]);
  CHECK(test::relative_difference(K, want.riccati.K) < 1e-12);
  CHECK(test::relative_difference(matrix_from_json(j["X"]), want.riccati.X) < 1e-12);
  CHECK(test::relative_difference(matrix_from_json(j["Qd"]), want.sampled.Qd) < 1e-12);
  CHECK(j["residual"].get<double>() < 1e-10);
  // Independently of the JSON's Ad, Bd: the ZOH of the plant file, closed with -K.
  const auto zoh = zoh_matrices(plant.A, plant.B, T);
  CHECK(test::relative_difference(matrix_from_json(j["Ad"]), zoh.Ad) < 1e-12);
  CHECK(test::relative_difference(matrix_from_json(j["Bd"]), zoh.Bd) < 1e-12);
  const Eigen::VectorXcd eig = (zoh.Ad - zoh.Bd * K).eigenvalues();
  CHECK(test::spectral_radius(eig) < 1.0);
  CHECK(test::pole_set_distance(poles_from_json(j["eig"]), eig) < 1e-9);
  // --rho weights the input: a larger rho gives a smaller gain.
  const json heavy = run_json(fmt::format("lqrd --plant {} --Ts {} --rho 100 --json", file, T));
  CHECK(matrix_from_json(heavy["K"]).norm() < 0.5 * K.norm());
  // Rd = int_0^T (R + Gamma(s)' Q Gamma(s)) ds: rho enters as rho T.
  CHECK(matrix_from_json(heavy["Rd"])(0, 0) - want.sampled.Rd(0, 0) == Approx(99.0 * T).epsilon(1e-10));
  // --out: the static gain u = -K x as a discrete controller file.
  const std::string out = scratch().path("lqrd.yaml");
  REQUIRE(run_cli(fmt::format("lqrd --plant {} --Ts {} --out {}", file, T, out)).exit_code == 0);
  const ControllerFile k = load_controller(out);
  CHECK(k.controller.Ts == T);
  CHECK(k.controller.states() == 0);
  CHECK(test::relative_difference(k.controller.D, -K) < 1e-12);
}

TEST_CASE("c2d, d2c, lqrd: bad input exits 2 naming the file, the key or the option, and writes nothing") {
  const std::string good = scratch().file("plant.yaml", kPlant);
  const std::string out = scratch().path("never.yaml");
  // Missing file: the same exit code and message as every other command reading a file.
  check_error("c2d --plant /nonexistent/plant.yaml --Ts 0.01", 2, {"/nonexistent/plant.yaml", "no such file"});
  check_error("d2c --plant /nonexistent/sampled.yaml", 2, {"/nonexistent/sampled.yaml"});
  check_error("lqrd --plant /nonexistent/plant.yaml", 2, {"/nonexistent/plant.yaml"});
  check_error("lqrd --plant " + good + " --Q /nonexistent/q.yaml", 2, {"/nonexistent/q.yaml"});
  // Wrong dimensions: B with 2 rows for a 3-state A.
  const std::string wrong = scratch().file("wrong.yaml", "A: [[0, 1, 0], [0, 0, 1], [0, 0, 0]]\nB: [[0], [1]]\n");
  check_error("c2d --plant " + wrong + " --Ts 0.01", 2, {wrong, "'B'", "2x1"});
  check_error("lqrd --plant " + wrong, 2, {wrong, "'B'"});
  const std::string wrong_q = scratch().file("q.yaml", "Q: [[1, 0], [0, 1]]\n");
  check_error("lqrd --plant " + good + " --Q " + wrong_q, 2, {"Q"});
  // NaN in a matrix.
  const std::string nan = scratch().file("nan.yaml", "A: [[0, 1], [.nan, 0]]\nB: [[0], [1]]\n");
  check_error("c2d --plant " + nan + " --Ts 0.01 --out " + out, 2, {nan, "'A'", "not finite"});
  check_error("lqrd --plant " + nan, 2, {nan, "'A'", "not finite"});
  // Unknown method.
  check_error("c2d --plant " + good + " --Ts 0.01 --method bilinear", 2, {"bilinear", "tustin"});
  // Option values out of range are usage errors (exit 1), named: d2c's methods, Ts <= 0,
  // prewarp beyond Nyquist (pi/Ts = 314 rad/s at 10 ms); prewarp without a frequency is bad input.
  check_error("d2c --method foh", 1, {"foh"});
  check_error("c2d --plant " + good + " --Ts 0 --out " + out, 1, {"--Ts", "> 0"});
  check_error("c2d --plant " + good + " --Ts -0.01", 1, {"--Ts", "> 0"});
  check_error("lqrd --plant " + good + " --Ts 0", 1, {"--Ts"});
  check_error("c2d --plant " + good + " --Ts 0.01 --method prewarp --prewarp 400 --out " + out, 1,
              {"--prewarp", "Nyquist"});
  check_error("c2d --plant " + good + " --Ts 0.01 --method prewarp", 2, {"prewarp"});
  // d2c of a continuous plant, lqrd of a discrete one.
  check_error("d2c --plant " + good, 2, {good, "Ts"});
  const std::string sampled = scratch().file("discrete.yaml", "A: [[1]]\nB: [[1]]\nTs: 0.1\n");
  check_error("lqrd --plant " + sampled, 2, {sampled, "continuous"});
  CHECK_FALSE(std::filesystem::exists(out));
}
