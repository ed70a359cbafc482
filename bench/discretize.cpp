// c2d per method for the QBall-X4 X subsystem (5 states, SISO from u_theta to X, so that
// matched applies) and the decoupled 15-state plant (matched skipped: MIMO), plus lqrd.
// Google Benchmark; run with --benchmark_repetitions=5 --benchmark_report_aggregates_only
// for medians.
#include <benchmark/benchmark.h>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/model/qball_x4.h"

namespace {

sdtk::StateSpace x_subsystem_siso() {
  auto s = sdtk::qball::x_position(sdtk::qball::Parameters{});
  s.C = Eigen::MatrixXd::Zero(1, 5);
  s.C(0, 0) = 1.0;
  s.D = Eigen::MatrixXd::Zero(1, 1);
  return s;
}

void c2d_method(benchmark::State& state, const sdtk::StateSpace& plant) {
  const auto method = sdtk::all_c2d_methods()[state.range(0)];
  state.SetLabel(sdtk::to_string(method));
  for (auto _ : state) benchmark::DoNotOptimize(sdtk::c2d(plant, 0.002, method, {10.0}));
}

void BM_c2d_qball_x(benchmark::State& state) { c2d_method(state, x_subsystem_siso()); }
void BM_c2d_15_states(benchmark::State& state) { c2d_method(state, sdtk::qball::decoupled(sdtk::qball::Parameters{})); }
void BM_lqrd_qball_x(benchmark::State& state) {
  const auto p = sdtk::qball::x_position(sdtk::qball::Parameters{});
  const auto w = sdtk::output_weights(p.C, 1, 1.0);
  for (auto _ : state) benchmark::DoNotOptimize(sdtk::lqrd(p.A, p.B, w, 0.002));
}

}  // namespace

BENCHMARK(BM_c2d_qball_x)->DenseRange(0, 7)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_c2d_15_states)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Arg(5)->Arg(6)->Arg(7)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_lqrd_qball_x)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
