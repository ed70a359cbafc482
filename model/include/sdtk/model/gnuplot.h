#pragma once
// Running gnuplot on a script written beside its data, for every figure sdtk writes
// (`compare --out`, `run demo --out`, `plot-flight`, `bench runtime --out`).
#include <string>

namespace sdtk {

/// Runs `gnuplot <script>` with `dir` as the working folder (the script names its data and
/// PNGs relative to it), gnuplot's messages going to `dir`/`log`. Throws Error naming that
/// log when gnuplot cannot be run or fails.
void run_gnuplot(const std::string& dir, const std::string& script, const std::string& log);

/// A string as a gnuplot single-quoted string literal ('' for a quote inside), printed as is.
std::string gnuplot_quoted(const std::string& text);
/// A string as a gnuplot double-quoted literal: its newlines become line breaks of a title.
std::string gnuplot_text(const std::string& text);

}  // namespace sdtk
