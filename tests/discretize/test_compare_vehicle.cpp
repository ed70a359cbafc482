// sdtk compare judged on the vehicle: the waypoint task and the motor limits gate the
// recommendation; user generalized plants never abort (a method that does not apply is
// skipped with a note); the identify -> compare path refuses unidentifiable models.
#include <catch2/catch.hpp>

#include <fmt/format.h>

#include <string>

#include "cli_support.h"
#include "sdtk/discretize/compare.h"

namespace {

using namespace sdtk;
using nlohmann::json;

const json* lab_entry(const json& j, const std::string& design, const std::string& method) {
  for (const auto& d : j["designs"]) {
    if (d["design"] != design || d["method"] != method) continue;
    for (const auto& x : d["rates"])
      if (x["rate_hz"].is_number() && x["rate_hz"].get<double>() == Approx(j["lab_rate_hz"].get<double>())) return &x;
  }
  return nullptr;
}

// The gating rule of compare.h, from the JSON numbers alone.
bool flies(const json& j, const json& task) {
  if (task.is_null()) return true;
  const double share = task["saturated_s"].get<double>() / task["simulated_s"].get<double>();
  return !task["diverged"].get<bool>() && task["max_tilt_rad"].get<double>() <= j["max_tilt_rad"].get<double>() &&
         share <= j["max_saturated_fraction"].get<double>();
}

}  // namespace

TEST_CASE("default compare recommends no method that diverges or saturates in the waypoint task", "[compare][heavy]") {
  const json j = test::run_json("compare --json");
  REQUIRE(j["recommendations"].size() == 2);
  CHECK(j["max_saturated_fraction"].get<double>() == 0.05);
  CHECK(j["task"]["duration_s"].get<double>() == 25.0);
  for (const auto& rec : j["recommendations"]) {
    const std::string design = rec["design"];
    INFO(design << ": " << rec["reason"].get<std::string>());
    CHECK_FALSE(rec["reason"].get<std::string>().empty());
    // Every excluded method fails a check on the numbers the JSON shows, and every
    // method not excluded passes them.
    for (const auto& d : j["designs"]) {
      if (d["design"] != design || d["method"] == "continuous") continue;
      const std::string m = d["method"];
      const json& at = *lab_entry(j, design, m);
      bool excluded = false;
      for (const auto& e : rec["excluded"]) excluded = excluded || e["method"] == m;
      INFO(m << " at the lab rate: " << at["simulation_task"].dump());
      REQUIRE(at["simulation_task"].is_object());
      for (const char* key : {"diverged", "diverged_at_s", "saturated_s", "max_tilt_rad", "simulated_s", "peak_u"})
        CHECK(at["simulation_task"].contains(key));
      CHECK(excluded == !(at["stable"].get<bool>() && flies(j, at["simulation_task"])));
    }
    if (rec["method"].is_null()) {
      // Nothing flies: the sentence says so with the numbers of each method.
      CHECK_THAT(rec["reason"].get<std::string>(), Catch::Contains("no sampled"));
      CHECK(rec["excluded"].size() > 0);
      continue;
    }
    const json& at = *lab_entry(j, design, rec["method"]);
    CHECK(at["stable"].get<bool>());
    CHECK_FALSE(at["simulation_task"]["diverged"].get<bool>());
    CHECK(flies(j, at["simulation_task"]));
  }
}

TEST_CASE("compare --max-saturated-fraction 0 excludes every method that touches a motor limit", "[compare]") {
  const json j = test::run_json("compare --rates 500,100 --duration 4 --max-saturated-fraction 0 --json");
  for (const auto& rec : j["recommendations"]) {
    if (rec["method"].is_null()) continue;
    const json& at = *lab_entry(j, rec["design"], rec["method"]);
    CHECK(at["simulation_task"]["saturated_s"].get<double>() == 0.0);
  }
  test::check_error("compare --max-saturated-fraction 1.5", 1, {"--max-saturated-fraction"});
  test::check_error("compare --max-tilt 0", 1, {"--max-tilt"});
}

TEST_CASE("compare names the model it used, with the source of each parameter", "[compare]") {
  const json j = test::run_json("compare --rates 500 --no-simulation --json");
  REQUIRE(j["model"].is_object());
  CHECK(j["model"]["file"].is_null());
  for (const char* p : {"Kf", "Ky", "delta", "m", "l", "Ixx", "Iyy", "Izz", "g"}) {
    INFO(p);
    CHECK(j["model"]["source"][p] == "Table 3.1 default");
    CHECK(j["model"]["parameters"][p].is_number());
  }
  CHECK_THAT(j["model"]["source"]["motor_pwm_max"].get<std::string>(), Catch::Contains("assumption"));
  CHECK(j["model"]["parameters"]["motor_pwm_max"].get<double>() ==
        Approx(2 * j["model"]["parameters"]["hover_command"].get<double>()));
  const auto table = test::run_cli("compare --rates 500 --no-simulation");
  CHECK_THAT(table.out, Catch::Contains("model: Table 3.1"));
}

TEST_CASE("an unidentifiable model is refused unless accepted, and named when accepted", "[compare]") {
  test::Scratch scratch("sdtk_compare_model_");
  const std::string model = scratch.file("identified_model.yaml", R"yaml(model: qball_x4
parameters:
  delta: 17.6
identified:
  delta: {value: 17.6, std: 5.0, unit: rad/s, identifiable: false, reason: "95 % interval reaches 0", logs: "flight_log.csv (command)"}
)yaml");
  test::check_error("compare --rates 500 --no-simulation --model " + model, 2,
                    {model, "delta", "NOT IDENTIFIABLE", "flight_log.csv", "--accept-unidentifiable"});
  const json j = test::run_json("compare --rates 500 --no-simulation --json --accept-unidentifiable --model " + model);
  CHECK(j["model"]["file"] == model);
  CHECK(j["model"]["source"]["delta"] == "file");
  CHECK(j["model"]["source"]["Kf"] == "Table 3.1 default");
  CHECK(j["model"]["parameters"]["delta"].get<double>() == 17.6);
  REQUIRE(j["model"]["identified"].size() == 1);
  CHECK(j["model"]["identified"][0]["identifiable"] == false);
  const auto table = test::run_cli("compare --rates 500 --no-simulation --accept-unidentifiable --model " + model);
  CHECK_THAT(table.out, Catch::Contains(model));
  CHECK_THAT(table.out, Catch::Contains("NOT IDENTIFIABLE, accepted"));
  // The flag without a model is not silently ignored.
  test::check_error("compare --accept-unidentifiable", 1, {"--accept-unidentifiable"});
}

TEST_CASE("a model whose identified Kf is not in N per PWM unit is refused", "[compare]") {
  test::Scratch scratch("sdtk_compare_kf_");
  const std::string model = scratch.file("kf.yaml", R"yaml(model: qball_x4
parameters:
  Kf: 0.0003
identified:
  Kf: {value: 0.0003, std: 0.0001, unit: m/s^2 per command unit, identifiable: true, reason: "", logs: "flight.csv"}
)yaml");
  test::check_error("compare --rates 500 --no-simulation --accept-unidentifiable --model " + model, 2,
                    {model, "identified.Kf.unit", "m/s^2 per command unit", "N per PWM unit"});
}

TEST_CASE("identify on the real flight log writes a model compare refuses, naming the log", "[compare]") {
  test::Scratch scratch("sdtk_compare_identify_");
  const std::string log = test::shared_path("data/real/crazyflie_flight_thrust_accz.csv");
  // The command of docs/identify.md for this log.
  const auto fit = test::run_cli("identify " + log +
                                 " --kind flight --time tick --time-scale 0.001 --input controller.cmd_thrust "
                                 "--output controller.accelz --output-scale 9.81 --input-unit 'cmd_thrust unit' "
                                 "--output-unit m/s^2 --from 6 --to 41 --out " +
                                 scratch.path("fit") + " --json");
  REQUIRE(fit.exit_code == 0);
  const std::string model = scratch.path("fit") + "/identified_model.yaml";
  // delta is not identifiable from this log (README); Kf, specific force per command unit, is
  // recorded but not applied (the model keeps its N per PWM unit).
  test::check_error("compare --rates 500 --no-simulation --model " + model, 2, {model, "delta", "crazyflie_flight"});
  const json j = test::run_json("compare --rates 500 --no-simulation --json --accept-unidentifiable --model " + model);
  CHECK(j["model"]["source"]["delta"] == "file");
  CHECK(j["model"]["parameters"]["Kf"].get<double>() == 120.0);
  bool kf_recorded = false;
  for (const auto& e : j["model"]["identified"])
    if (e["parameter"] == "Kf") {
      kf_recorded = true;
      CHECK(e["applied"] == false);
      CHECK(e["unit"] == "m/s^2 per cmd_thrust unit");
    }
  CHECK(kf_recorded);
}

namespace {

struct UserPlant {
  const char* name;
  const char* yaml;
};

// Generalized plants x' = A x + B1 w + B2 u, z = C1 x + D12 u, y = C2 x + D21 w.
const UserPlant kUserPlants[] = {
    {"dc_motor", R"yaml(# DC motor (speed, current), well damped: J 0.01, b 0.1, K 0.01, R 1, L 0.5
A: [[-10, 1], [-0.02, -2]]
B1: [[1, 0], [0, 0]]
B2: [[0], [2]]
C1: [[1, 0], [0, 0]]
D12: [[0], [0.1]]
C2: [[1, 0]]
D21: [[0, 0.1]]
)yaml"},
    {"two_mass_spring", R"yaml(# two masses, spring 1, damping 0.01 (lightly damped), force on mass 1, x2 measured
A: [[0, 1, 0, 0], [-1, -0.01, 1, 0.01], [0, 0, 0, 1], [1, 0.01, -1, -0.01]]
B1: [[0, 0], [0, 0], [0, 0], [1, 0]]
B2: [[0], [1], [0], [0]]
C1: [[0, 0, 1, 0], [0, 0, 0, 0]]
D12: [[0], [1]]
C2: [[0, 0, 1, 0]]
D21: [[0, 0.01]]
)yaml"},
    {"scalar_textbook", R"yaml(A: [[-1]]
B1: [[1, 0]]
B2: [[1]]
C1: [[1], [0]]
D12: [[0], [1]]
C2: [[1]]
D21: [[0, 1]]
)yaml"},
    {"unstable", R"yaml(# an inverted-pendulum-like unstable plant, poles at +-sqrt(2)
A: [[0, 1], [2, 0]]
B1: [[0, 0], [1, 0]]
B2: [[0], [1]]
C1: [[1, 0], [0, 0]]
D12: [[0], [0.1]]
C2: [[1, 0]]
D21: [[0, 0.01]]
)yaml"},
};

}  // namespace

TEST_CASE("compare --plant on user generalized plants exits 0 and notes the skipped methods", "[compare][heavy]") {
  test::Scratch scratch("sdtk_compare_plants_");
  int skipped = 0;
  for (const auto& p : kUserPlants) {
    INFO(p.name);
    const std::string file = scratch.file(std::string(p.name) + ".yaml", p.yaml);
    const json j = test::run_json("compare --plant " + file + " --rates 100,20,10,5 --rate 20 --json");
    CHECK(j["model"].is_null());  // the linear plant of the file is simulated, not the vehicle
    REQUIRE(j["recommendations"].size() == 1);
    for (const auto& d : j["designs"]) {
      INFO(d["method"]);
      if (d["skipped"].get<bool>()) {
        ++skipped;
        CHECK_THAT(d["note"].get<std::string>(), Catch::Contains("skipped"));
        for (const auto& x : d["rates"]) CHECK_FALSE(x["note"].get<std::string>().empty());
      }
      if (d["method"] == "zoh" || d["method"] == "tustin")
        CHECK((d["Ts_max"].is_number() || d["Ts_max_unbounded"].get<bool>() || !d["note"].get<std::string>().empty()));
    }
    const auto table = test::run_cli("compare --plant " + file + " --rates 100,20,10,5 --rate 20");
    CHECK(table.exit_code == 0);
  }
  CHECK(skipped > 0);  // the DC motor and the scalar plant have no gain crossover to prewarp at
  // The QBall-X4 seed plant as a user file: prewarp applies there.
  const GeneralizedPlant g = qball::h2_seed_plant({});
  auto rows = [](const Eigen::MatrixXd& m) { return matrix_to_json(m).dump(); };
  const std::string file =
      scratch.file("qball.yaml", fmt::format("A: {}\nB1: {}\nB2: {}\nC1: {}\nD12: {}\nC2: {}\nD21: {}\n", rows(g.A),
                                             rows(g.B1), rows(g.B2), rows(g.C1), rows(g.D12), rows(g.C2), rows(g.D21)));
  const json j = test::run_json("compare --plant " + file + " --rates 500,100 --json");
  for (const auto& d : j["designs"]) CHECK_FALSE(d["skipped"].get<bool>());
  CHECK(j["recommendations"][0]["method"].is_string());
}
