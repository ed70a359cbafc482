// CARE and DARE: sdtk's default path (care / dare: verified structured doubling, QZ where it
// does not deliver) and its QZ path alone against SLICOT's SB02OD on random stabilizable
// problems (fixed seed), n = 2 ... 100. The solvers are called alternately, so a load change on
// the machine hits all of them alike; each column is the median over the repetitions. Residuals
// use one definition for all (care_relative_residual / dare_relative_residual).
//
//   bench_riccati [--quick] [--json]
//     markdown table (default), or with --json one object
//     {"cases": [{eq, n, m, sdtk_median_s, sb02od_median_s, sdtk_residual, sb02od_residual,
//                 sdtk_method, qz_median_s, qz_residual}]}   (times in s)
#include <algorithm>
#include <chrono>
#include <cstring>
#include <functional>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "sdtk/synthesis/riccati.h"
#include "slicot_routines.h"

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

double seconds(const std::function<void()>& f) {
  const auto start = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double median(std::vector<double> t) {
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

struct Row {
  bool discrete;
  int n, m;
  double sdtk_s, sb02od_s, qz_s, sdtk_residual, sb02od_residual, qz_residual;
  sdtk::RiccatiMethod method;
};

Row measure(const Problem& p, bool discrete, int repetitions, sdtk::slicot::Sb02od& sb02od) {
  const int n = static_cast<int>(p.A.rows());
  const MatrixXd I = MatrixXd::Identity(n, n), none;
  const sdtk::RiccatiOptions qz_only{.method = sdtk::RiccatiMethod::kSchur};
  sdtk::RiccatiSolution ours, qz;
  sdtk::slicot::Sb02odResult theirs;
  std::vector<double> t_ours, t_qz, t_slicot;
  for (int k = 0; k < repetitions; ++k) {
    t_ours.push_back(
        seconds([&] { ours = discrete ? sdtk::dare(p.A, p.B, p.Q, p.R) : sdtk::care(p.A, p.B, p.Q, p.R); }));
    t_slicot.push_back(seconds([&] { theirs = sb02od(discrete ? 'D' : 'C', p.A, p.B, p.Q, p.R, p.S); }));
    t_qz.push_back(seconds([&] {
      qz = discrete ? sdtk::dare(p.A, p.B, p.Q, p.R, none, none, qz_only)
                    : sdtk::care(p.A, p.B, p.Q, p.R, none, none, qz_only);
    }));
  }
  const double res_slicot = theirs.info != 0 ? std::numeric_limits<double>::quiet_NaN()
                            : discrete       ? sdtk::dare_relative_residual(p.A, p.B, p.Q, p.R, p.S, I, theirs.X)
                                             : sdtk::care_relative_residual(p.A, p.B, p.Q, p.R, p.S, I, theirs.X);
  return {discrete,
          n,
          static_cast<int>(p.B.cols()),
          median(t_ours),
          median(t_slicot),
          median(t_qz),
          ours.relative_residual,
          res_slicot,
          qz.relative_residual,
          ours.method};
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, json = false;
  for (int k = 1; k < argc; ++k) {
    if (std::strcmp(argv[k], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[k], "--json") == 0) {
      json = true;
    } else {
      fmt::print(stderr, "bench_riccati: unknown option '{}' (known: --quick, --json)\n", argv[k]);
      return 1;
    }
  }
  std::mt19937 rng(20261213);
  sdtk::slicot::Sb02od sb02od;
  std::vector<Row> rows;
  for (const bool discrete : {false, true}) {
    for (const int n : {2, 5, 10, 20, 50, 100}) {
      const Problem p = random_problem(n, discrete, rng);
      const int reps = std::max(7, (quick ? 40 : 400) / std::max(1, n / 5));
      rows.push_back(measure(p, discrete, reps, sb02od));
    }
  }
  if (json) {
    nlohmann::json cases = nlohmann::json::array();
    for (const Row& r : rows)
      cases.push_back({{"eq", r.discrete ? "DARE" : "CARE"},
                       {"n", r.n},
                       {"m", r.m},
                       {"sdtk_median_s", r.sdtk_s},
                       {"sb02od_median_s", r.sb02od_s},
                       {"sdtk_residual", r.sdtk_residual},
                       {"sb02od_residual", r.sb02od_residual},
                       {"sdtk_method", r.method == sdtk::RiccatiMethod::kDoubling ? "doubling" : "qz"},
                       {"qz_median_s", r.qz_s},
                       {"qz_residual", r.qz_residual}});
    fmt::print("{}\n", nlohmann::json{{"cases", cases}}.dump(2));
    return 0;
  }
  fmt::print(
      "| eq. | n | m | sdtk (default) | path | SB02OD | SB02OD / sdtk | sdtk residual | SB02OD residual "
      "| sdtk QZ only | SB02OD / QZ | QZ residual |\n");
  fmt::print("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows)
    fmt::print(
        "| {} | {} | {} | {:.1f} us | {} | {:.1f} us | {:.2f} | {:.1e} | {:.1e} | {:.1f} us | {:.2f} | {:.1e} |\n",
        r.discrete ? "DARE" : "CARE", r.n, r.m, r.sdtk_s * 1e6,
        r.method == sdtk::RiccatiMethod::kDoubling ? "SDA" : "QZ", r.sb02od_s * 1e6, r.sb02od_s / r.sdtk_s,
        r.sdtk_residual, r.sb02od_residual, r.qz_s * 1e6, r.sb02od_s / r.qz_s, r.qz_residual);
  return 0;
}
