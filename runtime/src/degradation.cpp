#include "sdtk/runtime/degradation.h"

#include <fmt/format.h>

#include <cmath>

#include "sdtk/model/error.h"

namespace sdtk::runtime {

void FallbackSettings::validate() const {
  const std::pair<const char*, double> positive[] = {{"hold_s", hold_s},         {"level_s", level_s},
                                                     {"max_age_s", max_age_s},   {"watchdog_s", watchdog_s},
                                                     {"leveller_s", leveller_s}, {"rejoin_s", rejoin_s}};
  for (const auto& [name, v] : positive)
    if (!std::isfinite(v) || v <= 0)
      throw InputError(fmt::format("fallback: {} = {} must be finite and positive", name, v));
  if (leveller_s >= watchdog_s)
    throw InputError(
        fmt::format("fallback: leveller_s = {} s must be below watchdog_s = {} s (the leveller flies "
                    "between the two)",
                    leveller_s, watchdog_s));
  if (!std::isfinite(descent_rate_m_s) || descent_rate_m_s < 0)
    throw InputError(fmt::format("fallback: descent_rate_m_s = {} must be finite and >= 0", descent_rate_m_s));
  if (!std::isfinite(brake_gain_1_s) || brake_gain_1_s < 0 || brake_gain_1_s > kMaxBrakeGain)
    throw InputError(
        fmt::format("fallback: brake_gain_1_s = {} must be within [0, {}] 1/s (the braking loop must "
                    "stay well below the attitude loop's bandwidth)",
                    brake_gain_1_s, kMaxBrakeGain));
}

VelocityTracker::VelocityTracker(double period_s, double time_constant_s) : T_(period_s) {
  if (!std::isfinite(period_s) || period_s <= 0 || !std::isfinite(time_constant_s) || time_constant_s <= 0)
    throw InputError(fmt::format("velocity tracker: period {} s and time constant {} s must be finite and positive",
                                 period_s, time_constant_s));
  const double theta = std::exp(-period_s / time_constant_s);
  g_ = 1 - theta * theta * theta;
  h_ = 1.5 * (1 - theta * theta) * (1 - theta);
  k_ = 0.25 * (1 - theta) * (1 - theta) * (1 - theta);
}

void VelocityTracker::predict() {
  x_ += T_ * v_ + 0.5 * T_ * T_ * a_;
  v_ += T_ * a_;
}

void VelocityTracker::update(const Eigen::Vector3d& y) {
  if (!started_) {
    x_ = y;
    started_ = true;
    return;
  }
  predict();
  const Eigen::Vector3d r = y - x_;
  x_ += g_ * r;
  v_ += (h_ / T_) * r;
  a_ += (2 * k_ / (T_ * T_)) * r;
}

void VelocityTracker::coast() {
  if (started_) predict();
}

CommandStatus flight_stage(double lost_s, const FallbackSettings& f) {
  if (lost_s <= 0) return CommandStatus::kOk;
  if (lost_s < f.hold_s) return CommandStatus::kHoldSetpoint;
  if (lost_s < f.hold_s + f.level_s) return CommandStatus::kLevel;
  return CommandStatus::kDescend;
}

double descent_offset_m(double lost_s, const FallbackSettings& f) {
  return -f.descent_rate_m_s * std::max(0.0, lost_s - f.hold_s - f.level_s);
}

DelayCompensator::DelayCompensator(const StateSpace& model, Eigen::MatrixXd L, int max_age_steps)
    : Ad_(model.A), Bd_(model.B), C_(model.C), L_(std::move(L)), max_age_(max_age_steps) {
  model.validate("compensation model");
  if (!model.is_discrete()) throw InputError("compensation model: must be discrete (Ts > 0)");
  const auto n = Ad_.rows();
  if (L_.size() == 0) {
    if (C_.rows() != n || !C_.isIdentity())
      throw InputError("compensation model: without an observer gain L the model must measure every state (C = I)");
    L_ = Eigen::MatrixXd::Identity(n, n);
  }
  if (L_.rows() != n || L_.cols() != C_.rows())
    throw InputError(fmt::format("compensation model: L is {}x{}, needs {}x{} (states x outputs)", L_.rows(), L_.cols(),
                                 n, C_.rows()));
  if (max_age_ < 0) throw InputError("compensation model: the history must not be negative");
  history_.assign(static_cast<std::size_t>(max_age_) + 1, Eigen::VectorXd::Zero(n));
  anchor_y_ = Eigen::VectorXd::Zero(C_.rows());
  anchor_x_ = Eigen::VectorXd::Zero(n);
  scratch_ = Eigen::VectorXd::Zero(n);
}

void DelayCompensator::advance(const double* u) {
  scratch_.noalias() = Ad_ * history_[head_] + Bd_ * Eigen::Map<const Eigen::VectorXd>(u, Bd_.cols());
  head_ = (head_ + 1) % history_.size();
  history_[head_] = scratch_;
  filled_ = std::min(filled_ + 1, max_age_);
}

bool DelayCompensator::compensate(const double* y, int age, double* out) {
  if (age < 0 || age > max_age_) return false;
  age = std::min(age, filled_);  // just after the start: as much history as there is
  const Eigen::Map<const Eigen::VectorXd> ym(y, C_.rows());
  // Correct x_m at the sample instant and carry the correction forward to now.
  Eigen::VectorXd delta = L_ * (ym - C_ * at(age));
  for (int a = age; a >= 0; --a) {
    at(a) += delta;
    if (a > 0) delta = Ad_ * delta;
  }
  Eigen::Map<Eigen::VectorXd>(out, C_.rows()) = ym + C_ * (at(0) - at(age));
  anchor_y_ = Eigen::Map<Eigen::VectorXd>(out, C_.rows());
  anchor_x_ = at(0);
  anchored_ = true;
  return true;
}

bool DelayCompensator::predict(double* out) const {
  if (!anchored_) return false;
  const Eigen::VectorXd& now = history_[head_];
  Eigen::Map<Eigen::VectorXd>(out, C_.rows()) = anchor_y_ + C_ * (now - anchor_x_);
  return true;
}

void DelayCompensator::reset() {
  for (auto& x : history_) x.setZero();
  filled_ = 0;
  anchored_ = false;
}

}  // namespace sdtk::runtime
