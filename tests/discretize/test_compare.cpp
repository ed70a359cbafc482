// sdtk compare: the JSON contract, the report's numbers against the JSON, the figures,
// the recommendation rule and the failure paths.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "sdtk/discretize/compare.h"
#include "support.h"

namespace {

using namespace sdtk;
namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sdtk_test_compare_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The Markdown cell as a number; "-" is null and "inf" unbounded.
nlohmann::json cell_value(const std::string& cell) {
  if (cell == "-") return nullptr;
  if (cell == "inf") return "inf";
  return std::stod(cell);
}

void check_cell(const std::string& cell, const nlohmann::json& value, const std::string& what) {
  INFO(what << ": report '" << cell << "', JSON " << value.dump());
  const nlohmann::json v = cell_value(cell);
  if (value.is_null() || v.is_null() || v.is_string()) {
    CHECK((value.is_null() || value.is_string()) == (v.is_null() || v.is_string()));
    return;
  }
  CHECK(v.get<double>() == Approx(value.get<double>()).epsilon(1e-5));  // the report prints 6 digits
}

}  // namespace

TEST_CASE("compare --json: one object with the documented keys", "[compare]") {
  const auto r = test::run_cli("compare --rates 500,100 --duration 4 --json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["designs"].size() == 10);  // lqr: continuous zoh dlqr lqrd; h2: continuous zoh tustin prewarp dh2 dh2c
  for (const auto& d : j["designs"]) {
    INFO(d["design"] << " " << d["method"]);
    for (const char* key : {"design", "method", "Ts_max", "rates"}) CHECK(d.contains(key));
    const std::string m = d["method"];
    CHECK((m == "zoh" || m == "tustin" || m == "prewarp") == d["Ts_max"].is_number());
    CHECK(d["rates"].size() == (m == "continuous" ? 1u : 2u));
    for (const auto& x : d["rates"]) {
      for (const char* key : {"Ts", "stable", "spectral_radius", "cost", "cost_ratio", "h2_norm", "hinf_norm",
                              "simulation", "simulation_disturbed", "simulation_task", "poles"})
        CHECK(x.contains(key));
      CHECK(x["simulation"].is_object());
      CHECK(x["simulation_task"].is_object());
      for (const char* key : {"diverged", "diverged_at_s", "saturated_s", "max_tilt_rad", "simulated_s"})
        CHECK(x["simulation_task"].contains(key));
      CHECK(x["h2_norm"].is_null() == (d["design"] == "lqr" || !x["stable"].get<bool>()));
      CHECK(x["hinf_norm"].is_null() == x["h2_norm"].is_null());  // the H2 designs' stable loops
      if (!x["hinf_norm"].is_null()) CHECK(x["hinf_norm"].get<double>() > 0.0);
      if (x["stable"].get<bool>() && m != "continuous") {
        CHECK(x["spectral_radius"].get<double>() < 1.0);
        CHECK(x["cost"].get<double>() > 0.0);
      }
    }
  }
  // The LQR reference: the continuous cost is x0'P x0 and its ratio 1.
  const auto ref = test::qball_reference();
  const Eigen::MatrixXd P = test::matrix_from_json(ref["lqr_rho_1"]["P"]);
  CHECK(j["designs"][0]["rates"][0]["cost"].get<double>() == Approx(0.25 * P(0, 0)).epsilon(1e-9));
  CHECK(j["designs"][0]["rates"][0]["cost_ratio"].get<double>() == 1.0);
  // The continuous rows carry the continuous closed loop's H-infinity norm of the summary.
  for (const auto& s : j["summaries"]) CHECK(s.contains("continuous_hinf_norm"));
  CHECK(j["summaries"][0]["continuous_hinf_norm"].is_null());
  CHECK(j["designs"][4]["method"] == "continuous");
  CHECK(j["designs"][4]["rates"][0]["hinf_norm"] == j["summaries"][1]["continuous_hinf_norm"]);
}

TEST_CASE("the recommendation follows from the JSON numbers", "[compare]") {
  const auto r = test::run_cli("compare --rates 500,100 --no-simulation --json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["recommendations"].size() == 2);
  for (const auto& rec : j["recommendations"]) {
    const std::string design = rec["design"], criterion = rec["criterion"];
    std::string best;
    double best_value = INFINITY;
    for (const auto& d : j["designs"]) {
      if (d["design"] != design || d["method"] == "continuous") continue;
      const auto& at = d["rates"][0];  // rates in the order given: 500 Hz first
      REQUIRE(at["Ts"].get<double>() == Approx(0.002));
      if (!at["stable"].get<bool>()) continue;
      const double v = at[criterion].get<double>();
      if (best.empty() || v < best_value * (1 - 1e-3)) best = d["method"], best_value = v;
    }
    CHECK(rec["method"] == best);
  }
}

TEST_CASE("compare --out: report numbers match the JSON, figures and CSV exist", "[compare]") {
  const fs::path dir = temp_dir("out");
  const auto r = test::run_cli("compare --rates 500,100,20 --duration 4 --json --out " + dir.string());
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  for (const char* png : {"response_lqr.png", "response_h2.png", "cost_ratio.png", "spectral_radius.png", "ts_max.png",
                          "poles_lqr.png", "poles_h2.png", "h2_norm.png"}) {
    INFO(png);
    const std::string bytes = read(dir / png);
    REQUIRE(bytes.size() > 10000);
    CHECK(bytes.substr(1, 3) == "PNG");
  }
  for (const char* file : {"rates.csv", "ts_max.csv", "poles.csv", "responses.csv"})
    CHECK(fs::file_size(dir / file) > 100);

  // Each table row of report.md is (method, Ts_max, stable, radius, cost, ratio, h2, settling,
  // overshoot, peak u, inter-sample error, offset outcome, saturated, task outcome, task
  // saturated, task max tilt) at the lab rate, in the JSON's design order.
  // (The margins tables that follow each design's table are checked in test_margins.cpp.)
  const std::string md = std::regex_replace(read(dir / "report.md"), std::regex(R"(\nMargins at[^!]*)"), "\n");
  const std::regex row(R"(\| (continuous|zoh|tustin|prewarp|dlqr|lqrd|dh2|dh2c) \|(.*)\|)");
  std::size_t index = 0;
  for (auto it = std::sregex_iterator(md.begin(), md.end(), row); it != std::sregex_iterator(); ++it, ++index) {
    REQUIRE(index < j["designs"].size());
    const auto& d = j["designs"][index];
    REQUIRE((*it)[1].str() == d["method"].get<std::string>());
    std::vector<std::string> cells;
    std::stringstream cs((*it)[2].str());
    for (std::string c; std::getline(cs, c, '|');) cells.push_back(c.substr(1, c.size() - 2));
    REQUIRE(cells.size() == 15);
    const auto& x = d["rates"][0];  // lab rate 500 Hz is first (and the only continuous entry)
    const std::string what = d["design"].get<std::string>() + " " + d["method"].get<std::string>();
    check_cell(cells[0], d["Ts_max"], what + " Ts_max");
    CHECK(cells[1] == (x["stable"].get<bool>() ? "yes" : "no"));
    check_cell(cells[2], x["spectral_radius"], what + " spectral radius");
    check_cell(cells[3], x["cost"], what + " cost");
    check_cell(cells[4], x["cost_ratio"], what + " cost ratio");
    check_cell(cells[5], x["h2_norm"], what + " h2");
    check_cell(cells[6], x["simulation"]["settling_time_s"], what + " settling");
    check_cell(cells[7], x["simulation"]["overshoot_percent"], what + " overshoot");
    check_cell(cells[8], x["simulation"]["peak_u"], what + " peak u");
    check_cell(cells[9], x["simulation"]["intersample_error_m"], what + " ripple");
    CHECK((cells[10].find("diverged") != std::string::npos) == x["simulation"]["diverged"].get<bool>());
    check_cell(cells[11], x["simulation"]["saturated_s"], what + " saturated");
    CHECK((cells[12].find("diverged") != std::string::npos) == x["simulation_task"]["diverged"].get<bool>());
    check_cell(cells[13], x["simulation_task"]["saturated_s"], what + " task saturated");
    check_cell(cells[14], x["simulation_task"]["max_tilt_rad"], what + " task tilt");
  }
  CHECK(index == j["designs"].size());
  for (const auto& rec : j["recommendations"]) {
    const std::string method = rec["method"].is_null() ? "nothing" : rec["method"].get<std::string>();
    CHECK(md.find("**" + rec["design"].get<std::string>() + ": fly " + method + "**") != std::string::npos);
  }
  CHECK(md.find("model: Table 3.1") != std::string::npos);
  for (const char* png : {"task_lqr.png", "task_h2.png", "flight_lqr.png", "flight_h2.png"}) {
    INFO(png);
    CHECK(read(dir / png).substr(1, 3) == "PNG");
  }
  fs::remove_all(dir);
}

TEST_CASE("compare failures exit 2 and write nothing", "[compare]") {
  const fs::path dir = temp_dir("fail");
  CHECK(test::run_cli("compare --rates 0,100 --out " + dir.string()).exit_code == 1);
  CHECK(test::run_cli("compare --plant /nonexistent/plant.yaml --out " + dir.string()).exit_code == 2);
  CHECK(test::run_cli("compare --x0 0,1,2,3,4,5,6,7 --out " + dir.string()).exit_code == 2);
  CHECK_FALSE(fs::exists(dir));
}

TEST_CASE("default rates: 10 Hz to 1 kHz, 4 per decade, with the lab rate and 100 Hz", "[compare]") {
  const auto rates = default_rates_hz(333.0);
  CHECK(rates.front() == Approx(1000.0));
  CHECK(rates.back() == Approx(10.0));
  CHECK(std::count(rates.begin(), rates.end(), 100.0) == 1);
  CHECK(std::count(rates.begin(), rates.end(), 333.0) == 1);
  CHECK(rates.size() == 10);
}
