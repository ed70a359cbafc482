#pragma once
// Helpers shared by the tests: reference data from ../shared and running the sdtk CLI.
#include <Eigen/Dense>
#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <sys/wait.h>

namespace sdtk::test {

inline std::string shared_path(const std::string& relative) { return std::string(SDTK_SHARED_DIR) + "/" + relative; }
inline std::string source_path(const std::string& relative) { return std::string(SDTK_SOURCE_DIR) + "/" + relative; }

/// ../shared/reference/qball_x4.json
inline nlohmann::json qball_reference() {
  std::ifstream in(shared_path("reference/qball_x4.json"));
  if (!in) throw std::runtime_error("cannot open shared/reference/qball_x4.json");
  return nlohmann::json::parse(in);
}

/// A row-major nested JSON list (or a number) as a matrix.
inline Eigen::MatrixXd matrix_from_json(const nlohmann::json& j) {
  if (j.is_number()) return Eigen::MatrixXd::Constant(1, 1, j.get<double>());
  Eigen::MatrixXd m(j.size(), j[0].size());
  for (std::size_t i = 0; i < j.size(); ++i)
    for (std::size_t k = 0; k < j[i].size(); ++k) m(i, k) = j[i][k].get<double>();
  return m;
}

/// max |a - b| / max(1, max |b|): the relative difference used with reference tolerances.
inline double relative_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

/// An i.i.d. standard normal matrix (column by column, so results depend only on the seed).
inline Eigen::MatrixXd random_matrix(std::mt19937& rng, int rows, int cols) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = normal(rng);
  return m;
}

inline double spectral_radius(const Eigen::VectorXcd& eig) { return eig.cwiseAbs().maxCoeff(); }
inline double max_real_part(const Eigen::VectorXcd& eig) { return eig.real().maxCoeff(); }

struct CliResult {
  int exit_code;
  std::string out;  ///< stdout (stderr is merged in when merge_stderr)
};

/// Runs `sdtk <args>` through the shell and captures its stdout (and stderr if asked).
inline CliResult run_cli(const std::string& args, bool merge_stderr = false) {
  const std::string cmd = std::string(SDTK_CLI) + " " + args + (merge_stderr ? " 2>&1" : " 2>/dev/null");
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) throw std::runtime_error("popen failed: " + cmd);
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), pipe)) out.append(buf.data(), n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace sdtk::test
