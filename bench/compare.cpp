// The whole default `sdtk compare` (QBall-X4 LQR and H2, default rates 10 Hz .. 1 kHz plus
// 500 and 100 Hz, every method, Ts_max, cost, H2 norm, clean and disturbed nonlinear runs),
// timed without the CLI's printing and figures; the same with 500 parameter draws
// (--uncertainty); and its parts, to see where the time goes.
#include <benchmark/benchmark.h>

#include "sdtk/discretize/compare.h"
#include "sdtk/lab/axis_hybrid.h"
#include "sdtk/lab/qball_designs.h"
#include "sdtk/synthesis/h2.h"

namespace {

using namespace sdtk;

CompareOptions default_options() {
  CompareOptions o;
  o.rates_hz = default_rates_hz(o.lab_rate_hz);
  return o;
}

void BM_DefaultCompare(benchmark::State& state) {
  const qball::Parameters p;
  for (auto _ : state) {
    const std::vector<CompareDesign> designs = {lab::qball_lqr_design(p), lab::qball_h2_design(p)};
    benchmark::DoNotOptimize(compare(designs, default_options()));
  }
}
BENCHMARK(BM_DefaultCompare)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();

void BM_DefaultCompareWithoutSimulation(benchmark::State& state) {
  const qball::Parameters p;
  CompareOptions o = default_options();
  o.simulate = false;
  for (auto _ : state) {
    const std::vector<CompareDesign> designs = {lab::qball_lqr_design(p), lab::qball_h2_design(p)};
    benchmark::DoNotOptimize(compare(designs, o));
  }
}
BENCHMARK(BM_DefaultCompareWithoutSimulation)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The default compare with parameter uncertainty: every sampled controller at every rate also
// on 500 plants drawn around Table 3.1 (delta 10 %, Kf 5 %, correlation -0.5, as a fit.json
// covariance would give), stable fraction, cost and H2 norm percentiles.
void BM_CompareWithUncertainty(benchmark::State& state) {
  const qball::Parameters p;
  CompareOptions o = default_options();
  o.uncertainty.source = "bench: delta 10 %, Kf 5 %, correlation -0.5";
  o.uncertainty.names = lab::qball_parameter_names();
  o.uncertainty.relative_covariance = (Eigen::Matrix2d() << 0.01, -0.0025, -0.0025, 0.0025).finished();
  o.robust_samples = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const std::vector<CompareDesign> designs = {lab::qball_lqr_design(p), lab::qball_h2_design(p)};
    benchmark::DoNotOptimize(compare(designs, o));
  }
}
BENCHMARK(BM_CompareWithUncertainty)->Arg(500)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();

// The margins alone: delay and gain margin of the lab-rate H2 controllers (6 states).
void BM_MarginsH2LabRate(benchmark::State& state) {
  const CompareDesign d = lab::qball_h2_design({});
  const StateSpace k = h2_synthesis(sampled_h2_plant(d.plant, 0.002), DiscreteH2Form::kCurrent).controller;
  for (auto _ : state) {
    benchmark::DoNotOptimize(delay_margin(d.plant, k, false));
    benchmark::DoNotOptimize(gain_margin(d.plant, k, false));
  }
}
BENCHMARK(BM_MarginsH2LabRate)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LabRateNonlinearRun(benchmark::State& state) {
  const CompareDesign d = lab::qball_h2_design({});
  lab::QballAxisSetup s;
  s.measurement = d.plant.C2.leftCols(5);  // as qball_h2_design flies it (qball_axis_vehicle)
  const StateSpace k = h2_synthesis(sampled_h2_plant(d.plant, 0.002)).controller;
  for (auto _ : state) benchmark::DoNotOptimize(lab::simulate_qball_axis(k, s));
}
BENCHMARK(BM_LabRateNonlinearRun)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
