// The synthesis commands through the sdtk program: JSON keys and values against the reference,
// controller files that round-trip, and bad input files that exit 2 naming file and key.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "sdtk/model/io.h"
#include "cli_support.h"

using namespace sdtk;
using nlohmann::json;
using test::check_error;
using test::matrix_from_json;
using test::relative_difference;
using test::require_keys;
using test::run_cli;
using test::run_json;

namespace {

const test::Scratch& scratch() {
  static const test::Scratch s("sdtk_designs_");
  return s;
}

const char* kGoodProblem = R"(A: [[0, 1], [0, 0]]
B: [[0], [1]]
Q: [[1, 0], [0, 1]]
R: [[1]]
)";

}  // namespace

TEST_CASE("sdtk lqr --json reproduces lqr_rho_1 with the documented keys") {
  const json j = run_json("lqr --json");
  require_keys(j, {"K", "X", "eig", "residual", "rcond", "Q", "R", "Ts", "plant", "weights"});
  const auto ref = test::qball_reference()["lqr_rho_1"];
  CHECK(relative_difference(matrix_from_json(j["K"]), matrix_from_json(ref["K"])) < 1e-9);
  CHECK(relative_difference(matrix_from_json(j["X"]), matrix_from_json(ref["P"])) < 1e-9);
  CHECK(j["eig"].size() == 5);
  CHECK(j["eig"][0].size() == 2);
  CHECK(j["residual"].get<double>() < 1e-12);
  // --rho and Bryson's rule change the weights.
  CHECK(run_json("lqr --rho 10 --json")["R"][0][0].get<double>() == 10.0);
  const json b = run_json("lqr --x-max 0.5,1,0.2,inf,2 --u-max 0.25 --json");
  CHECK(b["Q"][0][0].get<double>() == Approx(4.0));
  CHECK(b["Q"][3][3].get<double>() == 0.0);
  CHECK(b["R"][0][0].get<double>() == Approx(16.0));
}

TEST_CASE("sdtk dlqr and dare reproduce dlqr_zoh_Ts_0.005") {
  const auto ref = test::qball_reference()["dlqr_zoh_Ts_0.005"];
  const json j = run_json("dlqr --json");
  CHECK(j["Ts"].get<double>() == 0.005);
  CHECK(relative_difference(matrix_from_json(j["K"]), matrix_from_json(ref["K"])) < 1e-9);
  const json d = run_json("dare --json");
  require_keys(d, {"X", "K", "eig", "residual", "rcond"});
  CHECK(relative_difference(matrix_from_json(d["K"]), matrix_from_json(ref["K"])) < 1e-9);
  const json c = run_json("care --json");
  CHECK(relative_difference(matrix_from_json(c["K"]), matrix_from_json(test::qball_reference()["lqr_rho_1"]["K"])) <
        1e-9);
}

TEST_CASE("sdtk dlqr refuses a continuous plant without --Ts and discretizes with it") {
  const std::string plant = scratch().file("cont.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
  check_error("dlqr --plant " + plant, 2, {plant, "continuous", "--Ts"});
  const json j = run_json("dlqr --plant " + plant + " --Ts 0.1 --json");
  CHECK(j["Ts"].get<double>() == 0.1);
  for (const auto& e : j["eig"]) CHECK(std::hypot(e[0].get<double>(), e[1].get<double>()) < 1.0);
  check_error("lqr --plant " + scratch().file("disc.yaml", "A: [[1]]\nB: [[1]]\nTs: 0.1\n"), 2, {"dlqr"});
}

TEST_CASE("sdtk lqe and dlqe print the Kalman gains") {
  const json c = run_json("lqe --json");
  require_keys(c, {"L", "P", "eig", "residual", "rcond"});
  for (const auto& e : c["eig"]) CHECK(e[0].get<double>() < 0.0);
  const json d = run_json("dlqe --json");
  require_keys(d, {"L", "M", "P", "Z", "eig", "residual", "rcond", "Ts"});
  for (const auto& e : d["eig"]) CHECK(std::hypot(e[0].get<double>(), e[1].get<double>()) < 1.0);
}

TEST_CASE("sdtk h2 --json reproduces gamma and writes a controller file that round-trips") {
  const double ref = test::qball_reference()["h2_seed_plant"]["gamma"].get<double>();
  const std::string out = scratch().path("h2.yaml");
  const json j = run_json("h2 --json --out " + out);
  require_keys(j, {"Ak", "Bk", "Ck", "Dk", "Ts", "gamma", "gamma_riccati", "X", "Y", "F", "L", "eig", "residual_X",
                   "residual_Y", "rcond_X", "rcond_Y", "method", "form"});
  CHECK(std::abs(j["gamma"].get<double>() - ref) / ref < 1e-9);
  CHECK(std::abs(j["gamma_riccati"].get<double>() - ref) / ref < 1e-9);
  CHECK(j["eig"].size() == 12);

  const ControllerFile f = load_controller(out);
  CHECK((f.controller.A - matrix_from_json(j["Ak"])).norm() == 0.0);
  CHECK((f.controller.B - matrix_from_json(j["Bk"])).norm() == 0.0);
  CHECK((f.controller.C - matrix_from_json(j["Ck"])).norm() == 0.0);
  CHECK((f.controller.D - matrix_from_json(j["Dk"])).norm() == 0.0);
  CHECK(f.controller.Ts == 0.0);
  for (const char* key : {"command", "design", "method", "plant", "date"}) {
    INFO("provenance key " << key);
    CHECK(f.provenance.count(key) == 1);
  }
  CHECK(f.provenance.at("design") == "h2");
  // The file closes the loop with the seed plant to the same gamma.
  const json n = run_json("h2norm --controller " + out + " --json");
  CHECK(std::abs(n["gamma"].get<double>() - ref) / ref < 1e-9);
  CHECK(n["finite"].get<bool>());
  CHECK(std::abs(run_json("h2norm --json")["gamma"].get<double>() - ref) / ref < 1e-9);
}

TEST_CASE("sdtk h2 --method lmi agrees with the Riccati route (1e-4 relative)") {
  const double ref = test::qball_reference()["h2_seed_plant"]["gamma"].get<double>();
  const json j = run_json("h2 --method lmi --json");
  require_keys(j, {"Ak", "Bk", "Ck", "Dk", "Ts", "gamma", "gamma_bound", "gamma_riccati", "relative_difference",
                   "csdp_status", "eig"});
  CHECK(std::abs(j["gamma"].get<double>() - ref) / ref < 1e-4);
  CHECK(j["relative_difference"].get<double>() < 1e-4);
  check_error("h2 --method lmi --Ts 0.01", 2, {"continuous"});
}

TEST_CASE("sdtk h2 --Ts designs the discrete predictor-form controller") {
  const std::string out = scratch().path("h2d.yaml");
  const json j = run_json("h2 --Ts 0.005 --json --out " + out);
  CHECK(j["Ts"].get<double>() == 0.005);
  CHECK(j["form"].get<std::string>() == "discrete, predictor form");
  CHECK(std::abs(j["gamma"].get<double>() - j["gamma_riccati"].get<double>()) / j["gamma"].get<double>() < 1e-9);
  for (const auto& e : j["eig"]) CHECK(std::hypot(e[0].get<double>(), e[1].get<double>()) < 1.0);
  CHECK(load_controller(out).controller.Ts == 0.005);
}

TEST_CASE("sdtk h2 --Ts --form current designs the current-estimator controller") {
  const json predictor = run_json("h2 --Ts 0.005 --json");
  const std::string out = scratch().path("h2c.yaml");
  const json j = run_json("h2 --Ts 0.005 --form current --json --out " + out);
  CHECK(j["form"].get<std::string>() == "discrete, current-estimator form");
  CHECK(std::abs(j["gamma"].get<double>() - j["gamma_riccati"].get<double>()) / j["gamma"].get<double>() < 1e-9);
  CHECK(j["gamma"].get<double>() < predictor["gamma"].get<double>());
  CHECK(j["L0"] == j["Dk"]);
  const StateSpace k = load_controller(out).controller;
  CHECK(k.D.norm() > 0.0);
  check_error("h2 --form current --json", 1, {"--form", "continuous"});
  check_error("h2 --Ts 0.005 --form sideways", 1, {"--form"});
}

TEST_CASE("sdtk h2 names the failed assumption and writes nothing") {
  const std::string plant = scratch().file("nod12.yaml", R"(A: [[0, 1], [0, -1]]
B1: [[0], [1]]
B2: [[0], [1]]
C1: [[1, 0]]
C2: [[1, 0]]
D21: [[0.1]]
)");
  const std::string out = scratch().path("never.yaml");
  check_error("h2 --plant " + plant + " --out " + out, 3, {"assumption 4", "D12"});
  CHECK_FALSE(std::filesystem::exists(out));
}

TEST_CASE("bad problem files exit 2 and name the file and the key") {
  const test::Scratch& s = scratch();
  SECTION("a good file works") {
    CHECK(run_json("care --json --problem " + s.file("good.yaml", kGoodProblem))["X"].size() == 2);
  }
  SECTION("missing key") {
    const auto f = s.file("missing.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nQ: [[1, 0], [0, 1]]\n");
    check_error("care --problem " + f, 2, {f, "'R'"});
  }
  SECTION("wrong shape") {
    const auto f =
        s.file("shape.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nQ: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nR: [[1]]\n");
    check_error("care --problem " + f, 2, {f, "'Q'", "3x3"});
  }
  SECTION("NaN entry") {
    const auto f = s.file("nan.yaml", "A: [[0, .nan], [0, 0]]\nB: [[0], [1]]\nQ: [[1, 0], [0, 1]]\nR: [[1]]\n");
    check_error("dare --problem " + f, 2, {f, "'A'"});
  }
  SECTION("non-symmetric Q") {
    const auto f = s.file("asym.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nQ: [[1, 0.5], [0, 1]]\nR: [[1]]\n");
    check_error("care --problem " + f, 2, {f, "'Q'", "not symmetric"});
  }
  SECTION("bad weights and plant files") {
    const auto w = s.file("w.yaml", "Q: [[1, 2], [0, 1]]\nR: [[1]]\n");
    const auto p = s.file("p.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
    check_error("lqr --plant " + p + " --weights " + w, 2, {w, "'Q'", "not symmetric"});
    const auto nob = s.file("nob.yaml", "A: [[0, 1], [0, 0]]\n");
    check_error("lqr --plant " + nob, 2, {nob, "'B'"});
    const auto g = s.file("g.yaml", "A: [[0, 1], [0, 0]]\nB1: [[0], [1]]\nB2: [[0], [1]]\nC1: [[1, 0]]\n");
    check_error("h2 --plant " + g, 2, {g, "'C2'"});
  }
}

TEST_CASE("sdtk lyap and dlyap solve the Octave forms and print X and the residual") {
  const auto& s = scratch();
  const json l = run_json("lyap --json --problem " + s.file("l.yaml", "A: [[1, 2], [-3, -4]]\nQ: [[3, 1], [1, 1]]\n"));
  require_keys(l, {"X", "residual", "rcond", "equation"});
  const Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 1, 2, -3, -4).finished();
  const Eigen::MatrixXd Q = (Eigen::MatrixXd(2, 2) << 3, 1, 1, 1).finished();
  const Eigen::MatrixXd X = matrix_from_json(l["X"]);
  CHECK((A * X + X * A.transpose() + Q).norm() < 1e-13);
  CHECK(l["residual"].get<double>() < 1e-14);
  // Sylvester with a rectangular X, descriptor with E.
  const json syl =
      run_json("lyap --json --problem " + s.file("s.yaml", "A: [[-1, 0], [1, -2]]\nB: [[-3]]\nQ: [[1], [2]]\n"));
  CHECK(syl["X"].size() == 2);
  CHECK(syl["X"][0].size() == 1);
  CHECK(syl["equation"] == "A X + X B + Q = 0");
  const json e = run_json("lyap --json --problem " +
                          s.file("e.yaml", "A: [[-1, 0], [0, -2]]\nE: [[2, 0], [0, 1]]\nQ: [[4, 0], [0, 4]]\n"));
  CHECK(matrix_from_json(e["X"])(0, 0) == Approx(1.0));  // -1 x 2 + 2 x (-1) + 4 = 0
  CHECK(matrix_from_json(e["X"])(1, 1) == Approx(1.0));
  // SB03MD's example: A'XA - X = C with A not stable, i.e. dlyap(A', -C).
  const json d = run_json("dlyap --json --problem " + s.file("d.yaml",
                                                             "A: [[3, 1, 0], [1, 3, 0], [1, 0, 3]]\n"
                                                             "Q: [[-25, -24, -15], [-24, -32, -8], [-15, -8, -40]]\n"));
  const Eigen::MatrixXd Xd = (Eigen::MatrixXd(3, 3) << 2, 1, 1, 1, 3, 0, 1, 0, 4).finished();
  CHECK(relative_difference(matrix_from_json(d["X"]), Xd) < 1e-13);
  // Refusals: unknown key and B with E (exit 2 naming file and key), no unique solution (exit 3).
  const auto bad = s.file("bad.yaml", "A: [[1]]\nQ: [[1]]\nC: [[1]]\n");
  check_error("lyap --problem " + bad, 2, {bad, "'C'"});
  const auto both = s.file("both.yaml", "A: [[1]]\nQ: [[1]]\nB: [[1]]\nE: [[1]]\n");
  check_error("dlyap --problem " + both, 2, {both, "'B'", "'E'"});
  check_error("lyap --problem " + s.file("sing.yaml", "A: [[1, 0], [0, -1]]\nQ: [[1, 0], [0, 1]]\n"), 3,
              {"no unique solution"});
  check_error("lyap", 1, {"--problem"});
}

TEST_CASE("sdtk hinfnorm of a plant file and of a closed loop") {
  const auto& s = scratch();
  const json h = run_json("hinfnorm --json --plant " + s.file("p1.yaml", "A: [[-2]]\nB: [[3]]\nC: [[1]]\n"));
  require_keys(h, {"hinf_norm", "peak_frequency_rad_s", "finite", "reason", "Ts", "states", "iterations"});
  CHECK(h["hinf_norm"].get<double>() == Approx(1.5).epsilon(1e-12));
  CHECK(h["peak_frequency_rad_s"].get<double>() == 0.0);
  const json u = run_json("hinfnorm --json --plant " + s.file("p2.yaml", "A: [[1]]\nB: [[1]]\nC: [[1]]\n"));
  CHECK(u["hinf_norm"].is_null());
  CHECK(u["finite"] == false);
  const json z = run_json("hinfnorm --json --plant " + s.file("p3.yaml", "A: [[0.5]]\nB: [[1]]\nC: [[1]]\nTs: 0.01\n"));
  CHECK(z["hinf_norm"].get<double>() == Approx(2.0).epsilon(1e-11));  // 1 / (1 - 0.5) at z = 1
  // The default: the QBall-X4 H2 closed loop.
  CHECK(run_json("hinfnorm --json")["hinf_norm"].get<double>() > 0.0);
}

TEST_CASE("sdtk h2norm closes the loop of a plant with D22 != 0 as sdtk h2 designs it") {
  const auto& s = scratch();
  const auto plant = s.file("d22.yaml", R"(A: [[0, 1], [0, 0]]
B1: [[0, 0], [1, 0]]
B2: [[0], [1]]
C1: [[1, 0], [0, 0]]
C2: [[1, 0]]
D12: [[0], [1]]
D21: [[0, 1]]
D22: [[0.5]]
)");
  const auto k = s.path("k_d22.yaml");
  const json d = run_json("h2 --json --plant " + plant + " --out " + k);
  CHECK(d["loop_shifted"] == true);
  const json n = run_json("h2norm --json --plant " + plant + " --controller " + k);
  CHECK(n["gamma"].get<double>() == Approx(d["gamma"].get<double>()).epsilon(1e-9));
  CHECK_THAT(n["system"].get<std::string>(), Catch::Contains("loop shifted"));
  const json h = run_json("hinfnorm --json --plant " + plant + " --controller " + k);
  CHECK(h["finite"] == true);
}

TEST_CASE("sdtk kalmd samples the noise by Van Loan and prints the discrete Kalman gains") {
  const json j = run_json("kalmd --Ts 0.005 --json");
  require_keys(j, {"Ad", "Qd", "Rd", "L", "M", "P", "Z", "eig", "residual", "rcond", "Ts"});
  CHECK(j["Rd"][0][0].get<double>() == Approx(1.0 / 0.005));  // Rn = 1 averaged over a sample
  for (const auto& e : j["eig"]) CHECK(std::hypot(e[0].get<double>(), e[1].get<double>()) < 1.0);
  check_error("kalmd --json", 1, {"--Ts"});
  check_error("kalmd --Ts -1", 1, {"--Ts", "out of range"});
  check_error("kalmd --Ts 0.01 --plant " + scratch().file("dk.yaml", "A: [[1]]\nB: [[1]]\nTs: 0.1\n"), 2, {"discrete"});
}
