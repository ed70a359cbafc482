#pragma once
// The CLI's face of `sdtk compare --structure cascade` (lab/cascade_analysis.h): its JSON, the
// terminal summary and the report folder.
#include <nlohmann/json.hpp>
#include <string>

#include "sdtk/lab/cascade_analysis.h"

namespace sdtk::cli {

/// The JSON object of `sdtk compare --structure cascade --json` (keys in docs/compare.md).
nlohmann::json to_json(const lab::CascadeAnalysis& a);
/// The terminal summary.
void print_cascade(const lab::CascadeAnalysis& a);
/// report.md, CSV and the sweep figure into dir.
void write_cascade_report(const lab::CascadeAnalysis& a, const std::string& dir);

}  // namespace sdtk::cli
