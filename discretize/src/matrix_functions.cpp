// The only translation unit that instantiates Eigen's matrix function templates.
#include "sdtk/discretize/matrix_functions.h"

#include <fmt/format.h>

#include <unsupported/Eigen/MatrixFunctions>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

void require_square(const Eigen::Ref<const Eigen::MatrixXd>& M, const char* what) {
  if (M.rows() != M.cols()) throw InputError(fmt::format("{}: M is {}x{}, not square", what, M.rows(), M.cols()));
}

}  // namespace

Eigen::MatrixXd matrix_exponential(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  require_square(M, "matrix_exponential");
  const Eigen::MatrixXd copy = M;
  return copy.exp();
}

Eigen::MatrixXd matrix_logarithm(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  require_square(M, "matrix_logarithm");
  const Eigen::MatrixXd copy = M;
  return copy.log();
}

}  // namespace sdtk
