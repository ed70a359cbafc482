#pragma once
// gnuplot figures of a fit: for each log, the measured and simulated output over time and
// the residual below it.
#include <string>
#include <vector>

#include "sdtk/identify/fit.h"

namespace sdtk::identify {

/// Writes <dir>/<stem>.dat (t, measured, simulated, residual), <stem>.gp and, through
/// gnuplot, <stem>.png for each log (stems[i] for logs[i]). Returns the PNG paths.
/// Precondition: dir exists, result comes from fit_motor(logs). Throws InputError when a
/// file cannot be written and Error when gnuplot fails.
std::vector<std::string> write_fit_figures(const std::string& dir, const std::vector<std::string>& stems,
                                           const std::vector<MotorLog>& logs, const FitResult& result);

}  // namespace sdtk::identify
