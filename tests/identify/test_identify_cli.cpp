// `sdtk identify` and `sdtk simulate-log` through the CLI: bad logs exit with code 2, a
// message naming the file, line and column, and nothing written; a good run writes a
// model that --model accepts.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

#include "sdtk/model/qball_model.h"
#include "support.h"

namespace fs = std::filesystem;
using sdtk::test::run_cli;

namespace {

/// A fresh scratch folder per test case.
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sdtk_identify_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

/// A short valid t,u,y log body (after the header) with rows 2..11.
std::string good_rows() {
  std::string s;
  for (int k = 0; k < 10; ++k) s += fmt::format("{},{},{}\n", 0.01 * k, k % 3 == 0 ? 0.07 : 0.03, 1.0 + 0.1 * k);
  return s;
}

/// Runs identify on `log` with --out; checks exit code 2, that the message names
/// `location` (file:line:column) and says `what`, and that --out was not created.
void expect_bad_log(const fs::path& dir, const std::string& log, const std::string& location, const std::string& what,
                    const std::string& columns = "--time t --input u --output y") {
  const fs::path out = dir / "out";
  const auto r = run_cli(fmt::format("identify {} {} --out {}", log, columns, out.string()), true);
  CAPTURE(r.out);
  CHECK(r.exit_code == 2);
  CHECK(r.out.find(location) != std::string::npos);
  CHECK(r.out.find(what) != std::string::npos);
  CHECK_FALSE(fs::exists(out));
}

}  // namespace

TEST_CASE("identify: a misnamed column is an input error listing the header") {
  const auto dir = scratch("misnamed");
  const auto log = write(dir / "log.csv", "t,u,thrust\n" + good_rows());
  // the column does not exist, so the location is the header line
  expect_bad_log(dir, log, log + ":1:", "no output column 'y' (the header has: t, u, thrust)");
}

TEST_CASE("identify: a row missing the output column names its line") {
  const auto dir = scratch("missing");
  const auto log = write(dir / "log.csv", "t,u,y\n0,0.03,1\n0.01,0.07\n" + good_rows());
  expect_bad_log(dir, log, log + ":3:3:", "missing cell: 2 fields, the output column 'y' is column 3");
}

TEST_CASE("identify: a non-numeric cell names line and column") {
  const auto dir = scratch("nonnumeric");
  const auto log = write(dir / "log.csv", "t,u,y\n0,0.03,1\n0.01,0.07,abc\n" + good_rows());
  expect_bad_log(dir, log, log + ":3:3:", "'abc' in the output column 'y' is not a number");
}

TEST_CASE("identify: NaN in the data names line and column") {
  const auto dir = scratch("nan");
  const auto log = write(dir / "log.csv", "t,u,y\n0,0.03,1\n0.01,nan,1.1\n" + good_rows());
  expect_bad_log(dir, log, log + ":3:2:", "is not finite");
}

TEST_CASE("identify: an empty file") {
  const auto dir = scratch("empty");
  const auto log = write(dir / "log.csv", "");
  expect_bad_log(dir, log, log + ":1:", "empty");
}

TEST_CASE("identify: time going backwards names line and column") {
  const auto dir = scratch("backwards");
  const auto log = write(dir / "log.csv", "t,u,y\n0,0.03,1\n0.02,0.07,1.1\n0.01,0.03,1.2\n" + good_rows());
  expect_bad_log(dir, log, log + ":4:1:", "time must increase");
}

TEST_CASE("identify: a duplicate time stamp names line and column") {
  const auto dir = scratch("duplicate");
  const auto log = write(dir / "log.csv", "t,u,y\n0,0.03,1\n0.01,0.07,1.1\n0.01,0.03,1.2\n" + good_rows());
  expect_bad_log(dir, log, log + ":4:1:", "duplicate time stamp");
}

TEST_CASE("identify: a constant command cannot excite the motor") {
  const auto dir = scratch("constant");
  std::string rows;
  for (int k = 0; k < 12; ++k) rows += fmt::format("{},0.05,{}\n", 0.01 * k, 1.0 + 0.1 * k);
  const auto log = write(dir / "log.csv", "t,u,y\n" + rows);
  expect_bad_log(dir, log, log + ":2-13:2:", "is constant");
}

TEST_CASE("identify: a column number beyond a headerless file") {
  const auto dir = scratch("range");
  const auto log = write(dir / "log.csv", "0,0.03,1\n0.01,0.07,1.1\n");
  expect_bad_log(dir, log, log + ":1:", "output column number 5 is out of range", "--output 5");
}

TEST_CASE("simulate-log then identify --json --out: the documented keys and a model --model accepts") {
  const auto dir = scratch("roundtrip");
  const fs::path log = dir / "sim.csv", out = dir / "fit";
  const auto sim =
      run_cli(fmt::format("simulate-log -o {} --excitation chirp --duration 4 --noise 0.05 "
                          "--delay 0.02 --offset 0.5 --f1 6 --seed 3 --json",
                          log.string()));
  REQUIRE(sim.exit_code == 0);
  const auto s = nlohmann::json::parse(sim.out);
  CHECK(s["samples"] == 401);
  CHECK(s["truth"]["delta"] == 15.0);  // Table 3.1 default

  const auto r =
      run_cli(fmt::format("identify {} --time t --input u --output y --json --out {}", log.string(), out.string()));
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);  // exactly one JSON object on stdout
  for (const char* name : {"delta", "Kf"}) {
    const auto& e = j["parameters"][name];
    CAPTURE(name);
    for (const char* key : {"value", "std", "std_colored", "ci95", "identifiable", "estimated", "unit"})
      CHECK(e.contains(key));
    CHECK(e["identifiable"] == true);
    const double low = e["ci95"][0], value = e["value"], high = e["ci95"][1];
    CHECK(low < value);
    CHECK(value < high);
  }
  const double delta = j["parameters"]["delta"]["value"];
  const double delta_std = j["parameters"]["delta"]["std"];
  CHECK(std::abs(delta - 15.0) < 3 * delta_std);
  const auto& log0 = j["logs"][0];
  for (const char* key : {"file", "kind", "parameters", "residuals", "noise_scale"}) CHECK(log0.contains(key));
  for (const char* key : {"offset", "x0", "delay"}) CHECK(log0["parameters"].contains(key));
  for (const char* key : {"samples", "rms", "fit_percent", "autocorrelation", "autocorrelation_band95",
                          "autocorrelation_outside_band", "white"})
    CHECK(log0["residuals"].contains(key));
  CHECK(log0["residuals"]["autocorrelation"].size() == 20);
  for (const char* key : {"samples", "parameters_estimated", "sigma", "rms", "fit_percent", "iterations", "time_s",
                          "converged", "termination", "loss"})
    CHECK(j["fit"].contains(key));
  const double fit_percent = j["fit"]["fit_percent"];
  CHECK(fit_percent > 95.0);

  const std::string model = j["outputs"]["model"];
  CHECK(sdtk::load_qball_parameters(model).delta == Approx(delta));
  CHECK(fs::exists(out / "fit.json"));
  for (const auto& png : j["outputs"]["figures"]) CHECK(fs::file_size(png.get<std::string>()) > 1000);
  // --model accepts the written file
  const auto again = run_cli(fmt::format("simulate-log -o {} --model {} --json", (dir / "again.csv").string(), model));
  REQUIRE(again.exit_code == 0);
  const double delta_again = nlohmann::json::parse(again.out)["truth"]["delta"];
  CHECK(delta_again == Approx(delta));
}

TEST_CASE("identify: stderr carries only sdtk's messages, --verbose shows Ceres' log") {
  // A lag far faster than the sampling makes ceres::Covariance warn "Jacobian matrix is rank
  // deficient" through glog, which, uninitialised, also printed "WARNING: Logging before
  // InitGoogleLogging() is written to STDERR" on every such run.
  const auto dir = scratch("glog");
  const std::string log = (dir / "fast.csv").string();
  REQUIRE(run_cli(fmt::format("simulate-log -o {} --delta 3000 --noise 0.1 --duration 3 --period 0.1 --seed 4", log))
              .exit_code == 0);
  const std::string fit = fmt::format("identify {} --time t --input u --output y --delay 0", log);
  const auto quiet = run_cli(fit + " --json", true);  // stderr merged into stdout
  CHECK(quiet.exit_code == 0);
  CAPTURE(quiet.out);
  CHECK(quiet.out.find("InitGoogleLogging") == std::string::npos);
  CHECK(quiet.out.find("rank deficient") == std::string::npos);
  CHECK_NOTHROW(nlohmann::json::parse(quiet.out));  // nothing but the one JSON object
  const auto verbose = run_cli(fit + " --json --verbose", true);
  CHECK(verbose.exit_code == 0);
  CHECK(verbose.out.find("InitGoogleLogging") == std::string::npos);
  CHECK(verbose.out.find("rank deficient") != std::string::npos);  // Ceres' own warning, on request
}
