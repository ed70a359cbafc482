// The controller update as the runtime executes it (ControllerStep, bounded fixed-capacity
// Eigen storage) for the 6-state H2 X-position controller and the demo's composed 15-in /
// 4-out controller, beside the same product with compile-time sizes as the floor.
// The loop latencies with their baselines are `sdtk bench runtime` (needs two processes).
#include <benchmark/benchmark.h>

#include "sdtk/discretize/c2d.h"
#include "sdtk/runtime/controller_step.h"
#include "sdtk/lab/demo.h"
#include "sdtk/synthesis/h2.h"

namespace {

using namespace sdtk;

constexpr double kTs = 0.002;  // the lab rate, 500 Hz

StateSpace h2_x_controller() {
  return discretize_controller(h2_synthesis(qball::h2_seed_plant(qball::Parameters{})).controller, kTs,
                               C2dMethod::kTustin);
}

void run_step(benchmark::State& state, const StateSpace& k) {
  runtime::ControllerStep step(k, Eigen::VectorXd::Zero(k.outputs()));
  std::vector<double> y(k.inputs(), 0.01), u(k.outputs());
  for (auto _ : state) {
    step.update(0.0, y.data(), u.data());
    benchmark::DoNotOptimize(u.data());
    benchmark::ClobberMemory();
  }
  state.counters["flops"] = static_cast<double>(step.flops());
}

void BM_ControllerStep_H2_X(benchmark::State& state) { run_step(state, h2_x_controller()); }
BENCHMARK(BM_ControllerStep_H2_X);

void BM_ControllerStep_Demo(benchmark::State& state) {
  run_step(state, lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kH2, kTs).controller);
}
BENCHMARK(BM_ControllerStep_Demo);

// [xk'; u] = [Ak Bk; Ck Dk] [xk; y] with sizes known at compile time (6 states, 5 in, 1 out).
void BM_FixedSize_H2_X(benchmark::State& state) {
  const StateSpace k = h2_x_controller();
  Eigen::Matrix<double, 7, 11> M;
  M << k.A, k.B, k.C, k.D;
  Eigen::Matrix<double, 11, 1> z = Eigen::Matrix<double, 11, 1>::Constant(0.01);
  Eigen::Matrix<double, 7, 1> next;
  for (auto _ : state) {
    next.noalias() = M * z;
    z.head<6>() = next.head<6>();
    benchmark::DoNotOptimize(next.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_FixedSize_H2_X);

}  // namespace

BENCHMARK_MAIN();
