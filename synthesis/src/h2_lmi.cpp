#include "sdtk/synthesis/h2_lmi.h"

#include <cmath>
#include <fmt/format.h>
#include <vector>

#include "csdp_sdp.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/lyapunov.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;

// The decision variables of (5.77) with V_L = 0, in the thesis's names.
struct Variables {
  MatrixXd Q, P, W;  // symmetric
  MatrixXd X, Y, U;  // X_L (n x n), Y_L (nu x n), U_L (n x ny)
};

enum class Which { kQ, kP, kW, kX, kY, kU };

// One scalar decision variable: entry (row, col) of one matrix, mirrored when symmetric.
struct Coordinate {
  Which which;
  int row, col;
};

MatrixXd& member(Variables& v, Which w) {
  switch (w) {
    case Which::kQ: return v.Q;
    case Which::kP: return v.P;
    case Which::kW: return v.W;
    case Which::kX: return v.X;
    case Which::kY: return v.Y;
    case Which::kU: return v.U;
  }
  return v.Q;
}

bool is_symmetric(Which w) { return w == Which::kQ || w == Which::kP || w == Which::kW; }

void add(Variables& v, const Coordinate& c, double value) {
  MatrixXd& m = member(v, c.which);
  m(c.row, c.col) += value;
  if (is_symmetric(c.which) && c.row != c.col) m(c.col, c.row) += value;
}

Variables zero_variables(const GeneralizedPlant& p) {
  const int n = p.states(), nz = p.performance_outputs(), nu = p.controls(), ny = p.measurements();
  return {MatrixXd::Zero(n, n), MatrixXd::Zero(n, n),  MatrixXd::Zero(nz, nz),
          MatrixXd::Zero(n, n), MatrixXd::Zero(nu, n), MatrixXd::Zero(n, ny)};
}

std::vector<Coordinate> coordinates(const GeneralizedPlant& p) {
  std::vector<Coordinate> out;
  Variables shape = zero_variables(p);
  for (Which w : {Which::kQ, Which::kP, Which::kW, Which::kX, Which::kY, Which::kU}) {
    const MatrixXd& m = member(shape, w);
    for (int c = 0; c < m.cols(); ++c)
      for (int r = is_symmetric(w) ? c : 0; r < m.rows(); ++r) out.push_back({w, r, c});
  }
  return out;
}

// The two matrices of (5.77), affine in the variables: first >= 0 and second <= 0 (strictly).
struct Lmis {
  MatrixXd first, second;
};

Lmis evaluate(const GeneralizedPlant& p, const Variables& v) {
  const int n = p.states(), nz = p.performance_outputs(), nw = p.disturbances();
  const MatrixXd I = MatrixXd::Identity(n, n);
  Lmis l;
  l.first = MatrixXd::Zero(nz + 2 * n, nz + 2 * n);
  l.first.block(0, 0, nz, nz) = v.W;
  l.first.block(0, nz, nz, n) = p.C1 * v.Q + p.D12 * v.Y;
  l.first.block(0, nz + n, nz, n) = p.C1;
  l.first.block(nz, nz, n, n) = v.Q;
  l.first.block(nz, nz + n, n, n) = I;
  l.first.block(nz + n, nz + n, n, n) = v.P;
  l.first = l.first.selfadjointView<Eigen::Upper>();

  const MatrixXd m11 = p.A * v.Q + p.B2 * v.Y;
  const MatrixXd m22 = v.P * p.A + v.U * p.C2;
  l.second = MatrixXd::Zero(2 * n + nw, 2 * n + nw);
  l.second.block(0, 0, n, n) = m11 + m11.transpose();
  l.second.block(0, n, n, n) = p.A + v.X.transpose();
  l.second.block(0, 2 * n, n, nw) = p.B1;
  l.second.block(n, n, n, n) = m22 + m22.transpose();
  l.second.block(n, 2 * n, n, nw) = v.P * p.B1 + v.U * p.D21;
  l.second.block(2 * n, 2 * n, nw, nw) = -MatrixXd::Identity(nw, nw);
  l.second = l.second.selfadjointView<Eigen::Upper>();
  return l;
}

void append_upper(std::vector<sdtk_sdp_entry>& out, int var, int block, const MatrixXd& m) {
  for (int c = 0; c < m.cols(); ++c)
    for (int r = 0; r <= c; ++r)
      if (m(r, c) != 0.0) out.push_back({var, block, r + 1, c + 1, m(r, c)});
}

}  // namespace

std::string csdp_status_text(int status) {
  switch (status) {
    case -1: return "the problem could not be handed to CSDP (bad data or out of memory)";
    case 0: return "success";
    case 1: return "CSDP primal infeasible: the LMI objective is unbounded below";
    case 2: return "CSDP dual infeasible: the LMIs (5.77) have no solution";
    case 3: return "partial success: CSDP stopped short of full accuracy";
    case 4: return "CSDP reached its iteration limit";
    case 5: return "CSDP stuck at the edge of primal feasibility";
    case 6: return "CSDP stuck at the edge of dual feasibility (the LMIs are nearly infeasible)";
    case 7: return "CSDP made no progress";
    case 8: return "CSDP: X, Z or O became singular";
    case 9: return "CSDP detected NaN or Inf values";
  }
  return fmt::format("unknown CSDP status {}", status);
}

H2LmiDesign h2_lmi(const GeneralizedPlant& plant, const H2LmiOptions& options) {
  plant.validate();
  if (plant.is_discrete())
    throw InputError(
        fmt::format("h2 LMI route: the LMIs (5.77) are for continuous plants; this one has Ts = {} s "
                    "(use the Riccati route)",
                    plant.Ts));
  if (plant.D11.size() > 0 && plant.D11.cwiseAbs().maxCoeff() != 0.0)
    throw H2AssumptionError(H2Failure::kD11NonZero, fmt::format("h2 LMI route: {}", to_string(H2Failure::kD11NonZero)));
  if (!(options.margin > 0.0)) throw InputError(fmt::format("h2 LMI route: margin = {} must be > 0", options.margin));

  GeneralizedPlant p = plant;
  p.D22.setZero();  // loop shift, see h2.h
  const int n = p.states(), nz = p.performance_outputs(), nw = p.disturbances();
  const std::vector<Coordinate> vars = coordinates(p);
  const Variables zero = zero_variables(p);
  const Lmis base = evaluate(p, zero);
  const int s1 = nz + 2 * n, s2 = 2 * n + nw;
  const double eps = options.margin;

  // CSDP's form: sum_k y_k F_k - F_0 >= 0 with block 1 = first - eps I, block 2 = -second - eps I.
  std::vector<sdtk_sdp_entry> entries;
  append_upper(entries, 0, 1, eps * MatrixXd::Identity(s1, s1) - base.first);
  append_upper(entries, 0, 2, base.second + eps * MatrixXd::Identity(s2, s2));
  std::vector<double> objective(vars.size(), 0.0);
  for (std::size_t k = 0; k < vars.size(); ++k) {
    Variables unit = zero;
    add(unit, vars[k], 1.0);
    const Lmis l = evaluate(p, unit);
    append_upper(entries, static_cast<int>(k) + 1, 1, l.first - base.first);
    append_upper(entries, static_cast<int>(k) + 1, 2, base.second - l.second);
    if (vars[k].which == Which::kW && vars[k].row == vars[k].col) objective[k] = 1.0;
  }

  const int sizes[2] = {s1, s2};
  std::vector<double> y(vars.size(), 0.0);
  double pobj = 0.0, dobj = 0.0;
  const int status = sdtk_csdp_solve(2, sizes, static_cast<int>(vars.size()), objective.data(), entries.data(),
                                     static_cast<int>(entries.size()), y.data(), &pobj, &dobj);
  if (status != 0 && status != 3)
    throw LmiError(status, fmt::format("h2 LMI route: {} (CSDP status {})", csdp_status_text(status), status));

  Variables v = zero;
  for (std::size_t k = 0; k < vars.size(); ++k) add(v, vars[k], y[k]);

  H2LmiDesign d;
  d.csdp_status = status;
  d.Q = v.Q;
  d.P = v.P;
  d.W = v.W;
  d.bound = std::sqrt(std::max(v.W.trace(), 0.0));

  // Invert (5.75) with U = I, V = I - P_L Q_L (nonsingular since Q_L - P_L^-1 > 0).
  const Eigen::PartialPivLU<MatrixXd> V((MatrixXd::Identity(n, n) - v.P * v.Q).eval());
  StateSpace& k = d.controller;
  k.C = v.Y;
  k.B = V.solve(v.U);
  k.A = V.solve(v.X - v.P * p.A * v.Q - v.P * p.B2 * v.Y - v.U * p.C2 * v.Q);
  k.D = MatrixXd::Zero(p.controls(), p.measurements());
  k.Ts = 0.0;
  if (!k.A.allFinite() || !k.B.allFinite())
    throw LmiError(status, "h2 LMI route: I - P_L Q_L is singular; the controller cannot be recovered");

  const StateSpace cl = closed_loop(p, k);
  d.closed_loop_eigenvalues = cl.A.eigenvalues();
  std::string reason;
  d.gamma = h2_norm(cl, &reason);
  if (!std::isfinite(d.gamma))
    throw NumericalError("h2 LMI route: the recovered controller does not give a finite H2 norm: " + reason);

  if (plant.D22.size() > 0 && plant.D22.cwiseAbs().maxCoeff() != 0.0) k.A -= k.B * plant.D22 * k.C;
  return d;
}

}  // namespace sdtk
