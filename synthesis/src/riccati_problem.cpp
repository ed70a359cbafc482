// The Riccati problem file (riccati_problem.h) through the generic YAML readers of model/io.h.
#include "sdtk/synthesis/riccati_problem.h"

#include <algorithm>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk {
namespace {

void check_symmetric(const Eigen::MatrixXd& m, const std::string& file, const std::string& key) {
  if (m.rows() != m.cols())
    throw InputError(fmt::format("{}: key '{}' is {}x{}, must be square", file, key, m.rows(), m.cols()));
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw InputError(fmt::format("{}: key '{}' is not symmetric", file, key));
}

}  // namespace

RiccatiProblem load_riccati_problem(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root, {"A", "B", "Q", "R", "S", "E", "provenance"}, path);
  RiccatiProblem p;
  p.A = matrix_from_yaml(root, "A", path);
  require_yaml_shape(p.A, p.A.rows(), p.A.rows(), path, "A", "A must be square");
  const auto n = p.A.rows();
  p.B = matrix_from_yaml(root, "B", path);
  require_yaml_shape(p.B, n, p.B.cols(), path, "B", "rows of A");
  const auto m = p.B.cols();
  p.Q = matrix_from_yaml(root, "Q", path);
  require_yaml_shape(p.Q, n, n, path, "Q", "n x n with n the order of A");
  check_symmetric(p.Q, path, "Q");
  p.R = matrix_from_yaml(root, "R", path);
  require_yaml_shape(p.R, m, m, path, "R", "m x m with m the columns of B");
  check_symmetric(p.R, path, "R");
  p.S = optional_matrix_from_yaml(root, "S", path).value_or(Eigen::MatrixXd::Zero(n, m));
  require_yaml_shape(p.S, n, m, path, "S", "rows of A by columns of B");
  p.E = optional_matrix_from_yaml(root, "E", path).value_or(Eigen::MatrixXd::Identity(n, n));
  require_yaml_shape(p.E, n, n, path, "E", "same as A");
  return p;
}

}  // namespace sdtk
