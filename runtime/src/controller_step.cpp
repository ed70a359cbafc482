#include "sdtk/runtime/controller_step.h"

#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk::runtime {

ControllerStep::ControllerStep(const StateSpace& k, const Eigen::Ref<const Eigen::VectorXd>& trim,
                               std::vector<Setpoint> schedule)
    : n_(k.states()), ny_(k.inputs()), nu_(k.outputs()), Ts_(k.Ts) {
  k.validate("controller");
  if (!k.is_discrete())
    throw InputError("controller: Ts = 0 (continuous); discretize it first with `sdtk c2d --controller FILE --Ts T`");
  if (n_ > kMaxControllerStates || ny_ > kMaxOutputs || nu_ > kMaxInputs)
    throw InputError(fmt::format("controller: {} states, {} measurements, {} commands exceed the runtime's {}, {}, {}",
                                 n_, ny_, nu_, kMaxControllerStates, kMaxOutputs, kMaxInputs));
  if (trim.size() != nu_)
    throw InputError(fmt::format("controller: trim has {} entries, the controller {} commands", trim.size(), nu_));
  M_.resize(n_ + nu_, n_ + ny_);
  M_ << k.A, k.B, k.C, k.D;
  z_ = Stacked::Zero(n_ + ny_);
  next_ = StackedOut::Zero(n_ + nu_);
  trim_ = trim;
  zero_setpoint_ = OutputVector::Zero(ny_);
  for (std::size_t i = 0; i < schedule.size(); ++i) {
    const auto& s = schedule[i];
    if (s.setpoint.size() != ny_)
      throw InputError(
          fmt::format("set-point {} has {} entries, the controller reads {} measurements", i, s.setpoint.size(), ny_));
    if (!std::isfinite(s.from_s) || (i > 0 && s.from_s <= schedule[i - 1].from_s))
      throw InputError(fmt::format("set-point {}: start time {} s must be finite and increasing", i, s.from_s));
    from_s_.push_back(s.from_s);
    setpoints_.emplace_back(s.setpoint);
  }
}

long ControllerStep::flops() const { return 2L * (n_ + nu_) * (n_ + ny_) + ny_ + nu_; }

const OutputVector& ControllerStep::setpoint_at(double t_s) noexcept {
  if (from_s_.empty() || t_s < from_s_.front()) return zero_setpoint_;
  if (t_s < from_s_[current_]) current_ = 0;  // time went back: a restarted plant
  while (current_ + 1 < from_s_.size() && from_s_[current_ + 1] <= t_s) ++current_;
  return setpoints_[current_];
}

void ControllerStep::update(double t_s, const double* y, double* u) noexcept {
  z_.tail(ny_) = Eigen::Map<const Eigen::VectorXd>(y, ny_) - setpoint_at(t_s);
  next_.noalias() = M_ * z_;
  z_.head(n_) = next_.head(n_);
  Eigen::Map<Eigen::VectorXd>(u, nu_) = trim_ + next_.tail(nu_);
}

void ControllerStep::update_with(const double* y, const double* r, double* u) noexcept {
  z_.tail(ny_) = Eigen::Map<const Eigen::VectorXd>(y, ny_) - Eigen::Map<const Eigen::VectorXd>(r, ny_);
  next_.noalias() = M_ * z_;
  z_.head(n_) = next_.head(n_);
  Eigen::Map<Eigen::VectorXd>(u, nu_) = trim_ + next_.tail(nu_);
}

void ControllerStep::align_output(const double* e, const double* u) {
  if (n_ == 0) return;
  const Eigen::MatrixXd Ck = M_.block(n_, 0, nu_, n_), Dk = M_.block(n_, n_, nu_, ny_);
  const Eigen::VectorXd target =
      Eigen::Map<const Eigen::VectorXd>(u, nu_) - trim_ - Dk * Eigen::Map<const Eigen::VectorXd>(e, ny_);
  z_.head(n_) = Ck.completeOrthogonalDecomposition().solve(target);
}

void ControllerStep::reset() noexcept { z_.head(n_).setZero(); }

}  // namespace sdtk::runtime
