#include "sdtk/discretize/matrix_exponential.h"

#include <fmt/format.h>

#include <unsupported/Eigen/MatrixFunctions>

#include "sdtk/model/error.h"

namespace sdtk {

Eigen::MatrixXd matrix_exponential(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  if (M.rows() != M.cols())
    throw InputError(fmt::format("matrix_exponential: M is {}x{}, not square", M.rows(), M.cols()));
  const Eigen::MatrixXd copy = M;
  return copy.exp();
}

}  // namespace sdtk
