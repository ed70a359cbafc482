#include "sdtk/model/state_space.h"

#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

void require_shape(const std::string& what, const char* name, const Eigen::MatrixXd& m, Eigen::Index rows,
                   Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) {
    throw InputError(fmt::format("{}: {} is {}x{}, expected {}x{}", what, name, m.rows(), m.cols(), rows, cols));
  }
  if (!all_finite(m)) throw InputError(fmt::format("{}: {} has a non-finite entry", what, name));
}

}  // namespace

bool all_finite(const Eigen::Ref<const Eigen::MatrixXd>& m) { return m.allFinite(); }

void StateSpace::validate(const std::string& what) const {
  const auto n = A.rows();
  require_shape(what, "A", A, n, n);
  require_shape(what, "B", B, n, B.cols());
  require_shape(what, "C", C, C.rows(), n);
  require_shape(what, "D", D, C.rows(), B.cols());
  if (!(Ts >= 0.0) || !std::isfinite(Ts))
    throw InputError(fmt::format("{}: Ts = {} must be finite and >= 0 s", what, Ts));
}

void GeneralizedPlant::validate(const std::string& what) const {
  const auto n = A.rows(), nw = B1.cols(), nu = B2.cols(), nz = C1.rows(), ny = C2.rows();
  require_shape(what, "A", A, n, n);
  require_shape(what, "B1", B1, n, nw);
  require_shape(what, "B2", B2, n, nu);
  require_shape(what, "C1", C1, nz, n);
  require_shape(what, "C2", C2, ny, n);
  require_shape(what, "D11", D11, nz, nw);
  require_shape(what, "D12", D12, nz, nu);
  require_shape(what, "D21", D21, ny, nw);
  require_shape(what, "D22", D22, ny, nu);
  if (!(Ts >= 0.0) || !std::isfinite(Ts))
    throw InputError(fmt::format("{}: Ts = {} must be finite and >= 0 s", what, Ts));
}

StateSpace GeneralizedPlant::as_state_space() const {
  StateSpace s;
  const auto nw = B1.cols(), nu = B2.cols(), nz = C1.rows(), ny = C2.rows();
  s.A = A;
  s.B.resize(A.rows(), nw + nu);
  s.B << B1, B2;
  s.C.resize(nz + ny, A.cols());
  s.C << C1, C2;
  s.D.resize(nz + ny, nw + nu);
  s.D << D11, D12, D21, D22;
  s.Ts = Ts;
  return s;
}

GeneralizedPlant GeneralizedPlant::from_state_space(const StateSpace& s, int nw, int nz) {
  GeneralizedPlant p;
  const int nu = s.inputs() - nw, ny = s.outputs() - nz;
  p.A = s.A;
  p.B1 = s.B.leftCols(nw);
  p.B2 = s.B.rightCols(nu);
  p.C1 = s.C.topRows(nz);
  p.C2 = s.C.bottomRows(ny);
  p.D11 = s.D.topLeftCorner(nz, nw);
  p.D12 = s.D.topRightCorner(nz, nu);
  p.D21 = s.D.bottomLeftCorner(ny, nw);
  p.D22 = s.D.bottomRightCorner(ny, nu);
  p.Ts = s.Ts;
  return p;
}

StateSpace closed_loop(const GeneralizedPlant& p, const StateSpace& k) {
  p.validate();
  k.validate("controller");
  if (k.inputs() != p.measurements() || k.outputs() != p.controls()) {
    throw InputError(
        fmt::format("controller has {} inputs and {} outputs; the plant has {} measurements and {} controls",
                    k.inputs(), k.outputs(), p.measurements(), p.controls()));
  }
  if (p.D22.size() > 0 && p.D22.cwiseAbs().maxCoeff() != 0.0) throw InputError("closed loop (5.62) requires D22 = 0");
  if (p.Ts != k.Ts) throw InputError(fmt::format("plant Ts = {} s and controller Ts = {} s differ", p.Ts, k.Ts));
  const int n = p.states(), nk = k.states();
  StateSpace cl;
  cl.A.resize(n + nk, n + nk);
  cl.A << p.A + p.B2 * k.D * p.C2, p.B2 * k.C, k.B * p.C2, k.A;
  // Eigen's comma initializer offsets the data pointer of an empty destination, a null one
  // (undefined behaviour, UBSan: a plant without disturbance inputs or performance outputs).
  cl.B.resize(n + nk, p.disturbances());
  if (cl.B.size() > 0) cl.B << p.B1 + p.B2 * k.D * p.D21, k.B * p.D21;
  cl.C.resize(p.performance_outputs(), n + nk);
  if (cl.C.size() > 0) cl.C << p.C1 + p.D12 * k.D * p.C2, p.D12 * k.C;
  cl.D = p.D11 + p.D12 * k.D * p.D21;
  cl.Ts = p.Ts;
  return cl;
}

StateSpace block_diagonal(const std::vector<StateSpace>& systems) {
  int n = 0, m = 0, q = 0;
  for (const auto& s : systems) {
    if (s.Ts != systems.front().Ts) throw InputError("block_diagonal: systems have different sample periods");
    n += s.states();
    m += s.inputs();
    q += s.outputs();
  }
  StateSpace out;
  out.A = Eigen::MatrixXd::Zero(n, n);
  out.B = Eigen::MatrixXd::Zero(n, m);
  out.C = Eigen::MatrixXd::Zero(q, n);
  out.D = Eigen::MatrixXd::Zero(q, m);
  out.Ts = systems.empty() ? 0.0 : systems.front().Ts;
  // An empty block is not placed: Eigen offsets the null data pointer of an empty destination
  // (undefined behaviour, UBSan: static-gain controllers have no states).
  auto place = [](Eigen::MatrixXd& dst, int row, int col, const Eigen::MatrixXd& src) {
    if (src.size() > 0) dst.block(row, col, src.rows(), src.cols()) = src;
  };
  int i = 0, j = 0, k = 0;
  for (const auto& s : systems) {
    place(out.A, i, i, s.A);
    place(out.B, i, j, s.B);
    place(out.C, k, i, s.C);
    place(out.D, k, j, s.D);
    i += s.states();
    j += s.inputs();
    k += s.outputs();
  }
  return out;
}

}  // namespace sdtk
