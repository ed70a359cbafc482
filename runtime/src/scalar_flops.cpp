// The benchmark's scalar flop baseline, in a file of its own so that its build can forbid
// vectorization for both compilers (runtime/CMakeLists.txt): gcc's optimize attribute has no
// clang counterpart (clang ignored it and its SLP vectorizer may pack the eight chains).
#include <chrono>

#include "sdtk/runtime/bench.h"

namespace sdtk::runtime {

double measure_scalar_flop_rate() {
  // Eight independent multiply-add chains hide the latency; two flops per element and step.
  constexpr int kChains = 8;
  constexpr long kSteps = 20'000'000;
  volatile double seed = 0.999999;
  double acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = 1.0 + c * 1e-3;
  const double a = seed, b = 1e-7;
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < kSteps; ++i)
    for (int c = 0; c < kChains; ++c) acc[c] = acc[c] * a + b;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double sink = 0;
  for (double v : acc) sink += v;
  seed = sink;  // keep the result alive
  return 2.0 * kChains * static_cast<double>(kSteps) / s;
}

}  // namespace sdtk::runtime
