// The whole default `sdtk compare` (QBall-X4 LQR and H2, default rates 10 Hz .. 1 kHz plus
// 500 and 100 Hz, every method, Ts_max, cost, H2 norm, clean and disturbed nonlinear runs),
// timed without the CLI's printing and figures; and its parts, to see where the time goes.
#include <benchmark/benchmark.h>

#include "sdtk/discretize/compare.h"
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
    const std::vector<CompareDesign> designs = {qball_lqr_design(p), qball_h2_design(p)};
    benchmark::DoNotOptimize(compare(designs, default_options()));
  }
}
BENCHMARK(BM_DefaultCompare)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();

void BM_DefaultCompareWithoutSimulation(benchmark::State& state) {
  const qball::Parameters p;
  CompareOptions o = default_options();
  o.simulate = false;
  for (auto _ : state) {
    const std::vector<CompareDesign> designs = {qball_lqr_design(p), qball_h2_design(p)};
    benchmark::DoNotOptimize(compare(designs, o));
  }
}
BENCHMARK(BM_DefaultCompareWithoutSimulation)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

void BM_LabRateNonlinearRun(benchmark::State& state) {
  const CompareDesign d = qball_h2_design({});
  HybridSetup s;
  s.measurement = *d.qball_measurement;
  const StateSpace k = h2_synthesis(sampled_h2_plant(d.plant, 0.002)).controller;
  for (auto _ : state) benchmark::DoNotOptimize(simulate_hybrid(k, s));
}
BENCHMARK(BM_LabRateNonlinearRun)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
