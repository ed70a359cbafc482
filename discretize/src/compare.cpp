// compare() as the pipeline of its stages (compare_stages.h): validate, summarize each design
// and lay out its results, draw the parameter plants, sweep, recommend.
#include "sdtk/discretize/compare.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

#include "sdtk/discretize/compare_stages.h"

namespace sdtk {
namespace {

std::size_t lab_position(const CompareOptions& o) {
  const auto lab = std::find(o.rates_hz.begin(), o.rates_hz.end(), o.lab_rate_hz);
  if (lab == o.rates_hz.end())
    throw InputError(fmt::format("compare: the lab rate {} Hz is not among the rates", o.lab_rate_hz));
  return static_cast<std::size_t>(lab - o.rates_hz.begin());
}

void validate(const std::vector<CompareDesign>& designs, const CompareOptions& o) {
  o.validate();
  if (o.rates_hz.empty()) throw InputError("compare: no sample rates given");
  for (double f : o.rates_hz)
    if (!(f > 0.0) || !std::isfinite(f)) throw InputError(fmt::format("compare: rate {} Hz must be positive", f));
  lab_position(o);
  for (const auto& d : designs) {
    d.plant.validate(fmt::format("compare: design '{}' plant", d.name));
    d.controller.validate(fmt::format("compare: design '{}' controller", d.name));
    if (d.plant.is_discrete() || d.controller.is_discrete())
      throw InputError(fmt::format("compare: design '{}' must be continuous (plant and controller Ts = 0)", d.name));
    if (d.x0.size() != d.plant.states())
      throw InputError(fmt::format("compare: design '{}' x0 has {} entries, the plant {} states", d.name, d.x0.size(),
                                   d.plant.states()));
    if (d.vehicle && !d.vehicle->simulate)
      throw InputError(fmt::format("compare: design '{}' has a vehicle without a simulation", d.name));
    if (d.vehicle && d.vehicle->check) d.vehicle->check(d);
    if (!o.uncertainty.empty() && !d.plant_of)
      throw InputError(fmt::format("compare: parameter uncertainty ({}) needs a parameter model; design '{}' has none",
                                   o.uncertainty.source, d.name));
    if (!o.uncertainty.empty() && o.uncertainty.names != d.parameter_names)
      throw InputError(fmt::format(
          "compare: parameter uncertainty ({}) is over [{}]; design '{}' has the parameters [{}]", o.uncertainty.source,
          fmt::join(o.uncertainty.names, ", "), d.name, fmt::join(d.parameter_names, ", ")));
  }
  o.delay_margin.validate();
  o.gain_margin.validate();
  if (!o.uncertainty.empty() && o.robust_samples < 1)
    throw InputError(fmt::format("compare: {} robustness samples; at least 1", o.robust_samples));
}

}  // namespace

bool is_emulation(CompareMethod m) {
  return m == CompareMethod::kZoh || m == CompareMethod::kTustin || m == CompareMethod::kPrewarp;
}

void CompareOptions::validate() const {
  if (!(max_saturated_fraction >= 0.0 && max_saturated_fraction <= 1.0))
    throw InputError(fmt::format("compare: max_saturated_fraction = {} must be within [0, 1]", max_saturated_fraction));
  if (!(max_tilt_rad > 0.0 && max_tilt_rad <= 1.5))
    throw InputError(fmt::format("compare: max_tilt_rad = {} must be within (0, 1.5] rad", max_tilt_rad));
  if (!(simulation_s > 0.0) || !std::isfinite(simulation_s))
    throw InputError(fmt::format("compare: simulation_s = {} must be positive", simulation_s));
}

std::vector<double> default_rates_hz(double lab_rate_hz) {
  std::vector<double> rates;
  for (int i = 0; i <= 8; ++i) rates.push_back(std::round(std::pow(10.0, 1.0 + i / 4.0) * 1e6) / 1e6);
  rates.push_back(lab_rate_hz);
  rates.push_back(100.0);
  std::sort(rates.begin(), rates.end(), std::greater<>());
  rates.erase(std::unique(rates.begin(), rates.end()), rates.end());
  return rates;
}

std::size_t Comparison::lab_index() const { return lab_position(options); }

Comparison compare(const std::vector<CompareDesign>& designs, const CompareOptions& o,
                   const CompareProgress& progress) {
  validate(designs, o);
  Comparison c;
  c.options = o;
  // Slots first (the sweep's tasks hold references into them), then the work.
  for (const auto& d : designs) {
    c.summaries.push_back(compare_stages::summarize(d, o));
    for (CompareMethod m : d.methods) c.results.push_back(compare_stages::method_slot(d, m, c.summaries.back(), o));
  }
  // The parameter draws' plants first: every method at a rate evaluates on the same ones.
  const compare_stages::DrawnPlants draws = compare_stages::draw_plants(designs, o);
  compare_stages::sweep(designs, o, draws, c, progress);
  c.recommendations = recommend(c);
  return c;
}

}  // namespace sdtk
