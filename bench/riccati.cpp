// CARE and DARE: sdtk's care/dare against SLICOT's SB02OD on random stabilizable problems
// (fixed seed), n = 2 ... 100. Prints one table row per (equation, n): median wall time of each
// solver over repeated calls, the ratio SB02OD / sdtk (> 1: sdtk is faster) and both
// relative residuals (same definition for both, care_relative_residual / dare_relative_residual).
// The structured doubling fast path (riccati_doubling.h) is timed in the same run: its
// dynamic-size median, the ratio SB02OD / doubling, its residual, and the fixed-size
// instantiation's median where one exists (n = 2, 5; "-" elsewhere).
//
//   bench_riccati [--quick]     (--quick: fewer repetitions)
#include <algorithm>
#include <chrono>
#include <cstring>
#include <fmt/format.h>
#include <random>
#include <string>
#include <vector>

#include "../tests/synthesis/slicot_routines.h"
#include "sdtk/synthesis/riccati.h"
#include "sdtk/synthesis/riccati_doubling.h"

namespace {

using Eigen::MatrixXd;
using Clock = std::chrono::steady_clock;

struct Problem {
  MatrixXd A, B, Q, R, S;
};

/// A random problem with unstable modes: A ~ N(0, 1/n) entries (spectral radius about 1),
/// shifted to put some eigenvalues right of the axis (continuous) or outside the unit circle
/// (discrete); B dense, hence (A, B) controllable; Q = C'C + I, R = I.
Problem random_problem(int n, bool discrete, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  const int m = std::max(1, n / 5);
  auto random = [&](int r, int c) {
    MatrixXd M(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) M(i, j) = normal(rng);
    return M;
  };
  Problem p;
  p.A = random(n, n) / std::sqrt(static_cast<double>(n));
  p.A *= discrete ? 1.1 : 1.0;
  if (!discrete) p.A += 0.2 * MatrixXd::Identity(n, n);
  p.B = random(n, m);
  const MatrixXd C = random(std::max(1, n / 2), n);
  p.Q = C.transpose() * C + MatrixXd::Identity(n, n);
  p.R = MatrixXd::Identity(m, m);
  p.S = MatrixXd::Zero(n, m);
  return p;
}

template <class F>
double median_seconds(F f, int repetitions) {
  std::vector<double> t(repetitions);
  for (auto& ti : t) {
    const auto start = Clock::now();
    f();
    ti = std::chrono::duration<double>(Clock::now() - start).count();
  }
  std::nth_element(t.begin(), t.begin() + repetitions / 2, t.end());
  return t[repetitions / 2];
}

/// Median time of the fixed-size doubling solver instantiated for (N, M) on p.
template <int N, int M>
double fixed_doubling_seconds(const Problem& p, bool discrete, int repetitions) {
  const Eigen::Matrix<double, N, N> A(p.A), Q(p.Q);
  const Eigen::Matrix<double, N, M> B(p.B), S(p.S);
  const Eigen::Matrix<double, M, M> R(p.R);
  return median_seconds(
      [&] { discrete ? sdtk::dare_doubling_fixed<N, M>(A, B, Q, R, S) : sdtk::care_doubling_fixed<N, M>(A, B, Q, R, S); },
      repetitions);
}

/// The fixed-size median as a table cell, "-" for sizes without an instantiation.
std::string fixed_doubling_cell(const Problem& p, bool discrete, int repetitions) {
  double t = 0;
  switch (p.A.rows()) {
    case 2: t = fixed_doubling_seconds<2, 1>(p, discrete, repetitions); break;
    case 5: t = fixed_doubling_seconds<5, 1>(p, discrete, repetitions); break;
    default: return "-";
  }
  return fmt::format("{:.1f} us", t * 1e6);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  std::mt19937 rng(20261213);
  sdtk::slicot::Sb02od sb02od;
  const MatrixXd none;
  fmt::print(
      "| eq.  |   n |  m | sdtk median | SB02OD median | SB02OD / sdtk | sdtk residual | SB02OD residual "
      "| SDA median | SB02OD / SDA | SDA residual | SDA fixed-size median |\n");
  fmt::print(
      "|------|-----|----|-------------|---------------|---------------|---------------|-----------------"
      "|------------|--------------|--------------|-----------------------|\n");
  for (const bool discrete : {false, true}) {
    for (const int n : {2, 5, 10, 20, 50, 100}) {
      const Problem p = random_problem(n, discrete, rng);
      const int reps = std::max(5, (quick ? 20 : 200) / std::max(1, n / 5));
      const MatrixXd I = MatrixXd::Identity(n, n);
      sdtk::RiccatiSolution ours;
      const double t_ours = median_seconds(
          [&] { ours = discrete ? sdtk::dare(p.A, p.B, p.Q, p.R) : sdtk::care(p.A, p.B, p.Q, p.R); }, reps);
      sdtk::slicot::Sb02odResult theirs;
      const double t_slicot =
          median_seconds([&] { theirs = sb02od(discrete ? 'D' : 'C', p.A, p.B, p.Q, p.R, p.S); }, reps);
      const double res_slicot =
          theirs.info != 0 ? std::numeric_limits<double>::quiet_NaN()
          : discrete       ? sdtk::dare_relative_residual(p.A, p.B, p.Q, p.R, p.S, I, theirs.X)
                           : sdtk::care_relative_residual(p.A, p.B, p.Q, p.R, p.S, I, theirs.X);
      // The doubling path refuses (RiccatiError) where it cannot reach its residual bound;
      // a caller then falls back to the QZ solver, so the table says "refused".
      const auto solve_sda = [&] {
        return discrete ? sdtk::dare_doubling(p.A, p.B, p.Q, p.R, p.S) : sdtk::care_doubling(p.A, p.B, p.Q, p.R, p.S);
      };
      std::string sda_time = "refused", sda_ratio = "-", sda_residual = "-", fixed = "-";
      try {
        sdtk::RiccatiSolution sda = solve_sda();
        const double t_sda = median_seconds([&] { sda = solve_sda(); }, reps);
        sda_time = fmt::format("{:.1f} us", t_sda * 1e6);
        sda_ratio = fmt::format("{:.2f}", t_slicot / t_sda);
        sda_residual = fmt::format("{:.2e}", sda.relative_residual);
        fixed = fixed_doubling_cell(p, discrete, reps);
      } catch (const sdtk::RiccatiError&) {
      }
      fmt::print(
          "| {} | {:3d} | {:2d} | {:9.1f} us | {:11.1f} us | {:13.2f} | {:13.2e} | {:15.2e} "
          "| {:>11} | {:>12} | {:>12} | {:>21} |\n",
          discrete ? "DARE" : "CARE", n, static_cast<int>(p.B.cols()), t_ours * 1e6, t_slicot * 1e6,
          t_slicot / t_ours, ours.relative_residual, res_slicot, sda_time, sda_ratio, sda_residual, fixed);
    }
  }
  return 0;
}
