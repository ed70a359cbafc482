#pragma once
#include "sdtk/model/error.h"

namespace sdtk::identify {

/// The fit could not be computed (non-finite cost at the start, no free parameter).
class FitError : public NumericalError {
 public:
  using NumericalError::NumericalError;
};

}  // namespace sdtk::identify
