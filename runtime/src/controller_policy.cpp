#include "sdtk/runtime/controller_policy.h"

#include <fmt/format.h>

#include <cmath>

#include "sdtk/model/error.h"
#include "sdtk/runtime/realtime.h"

namespace sdtk::runtime {
namespace {

InputVector safe_output(const ControllerStep& step, const ControllerNodeOptions& o) {
  InputVector safe = o.safe_output.size() == 0 ? step.trim() : InputVector(o.safe_output);
  if (safe.size() != step.inputs() || !safe.allFinite())
    throw InputError(fmt::format("safe output: {} finite values needed, one per command", step.inputs()));
  return safe;
}

}  // namespace

ControllerPolicy::ControllerPolicy(ControllerStep& step, const ControllerNodeOptions& o)
    : step_(step),
      lockstep_(o.lockstep),
      hold_periods_(o.hold_periods),
      Ts_(step.period_s()),
      period_ns_(static_cast<std::int64_t>(std::llround(Ts_ * 1e9))),
      safe_(safe_output(step, o)),
      y_used_(step.outputs()),
      deviation_(step.inputs()),
      stale_periods_(o.hold_periods + 1) {
  if (o.hold_periods < 0 || o.max_consecutive_overruns < 1)
    throw InputError("hold periods must be >= 0 and the overrun limit >= 1");
  const double default_age_s = o.compensation_model ? FallbackSettings{}.max_age_s : 3 * Ts_;
  max_age_ns_ = static_cast<std::int64_t>((o.max_age_s > 0 ? o.max_age_s : default_age_s) * 1e9);
  if (o.compensation_model)
    compensator_.emplace(*o.compensation_model, Eigen::MatrixXd(), static_cast<int>(max_age_ns_ / period_ns_));
  if (compensator_ && (compensator_->outputs() != step.outputs() || compensator_->inputs() != step.inputs()))
    throw InputError("compensation model: its inputs and outputs must be the controller's commands and measurements");
  if (o.actuator_model && step.inputs() != qball::kInputs)
    throw InputError("actuator model: the QBall-X4's motors take 4 commands");
  actuator_ = o.actuator_model;
  s_.rate_hz = 1.0 / Ts_;
}

MeasurementVerdict ControllerPolicy::judge(const Measurement& m, std::int64_t age_ns) const {
  if (m.n_outputs == 0) return MeasurementVerdict::kLost;
  if (m.n_outputs != static_cast<unsigned>(step_.outputs())) return MeasurementVerdict::kDimension;
  const bool finite = m.n_outputs <= static_cast<unsigned>(kMaxOutputs) &&
                      Eigen::Map<const Eigen::VectorXd>(m.y, m.n_outputs).allFinite() && std::isfinite(m.sample_time_s);
  if (!finite) return MeasurementVerdict::kNonfinite;
  const bool newer = !have_source_ || m.source != last_source_ || m.seq > last_seq_;
  if (!newer || (!lockstep_ && age_ns > max_age_ns_)) return MeasurementVerdict::kStale;
  return MeasurementVerdict::kUsable;
}

// A usable measurement: propagated by its age through the model (if any) into y_used_.
// Returns false when the model cannot carry it that far.
bool ControllerPolicy::use(const Measurement& m, std::int64_t age_ns) {
  const int age_steps = lockstep_ ? 0 : static_cast<int>(std::llround(static_cast<double>(age_ns) / period_ns_));
  const bool fresh = !compensator_ || compensator_->compensate(m.y, age_steps, y_used_.data());
  if (!compensator_) y_used_ = Eigen::Map<const Eigen::VectorXd>(m.y, step_.outputs());
  if (compensator_ && age_steps > 0) ++s_.compensated;
  if (fresh) last_sample_t_ = m.sample_time_s + age_steps * Ts_;
  return fresh;
}

CommandStatus ControllerPolicy::run_controller(const Measurement& m, Command& cmd, Decision& d) {
  if (stale_periods_ > 0 && s_.steps > 0) ++s_.recoveries;
  stale_periods_ = 0;
  const std::int64_t t0 = monotonic_ns();
  step_.update(last_sample_t_, y_used_.data(), cmd.u);
  d.compute_ns = monotonic_ns() - t0;
  ++s_.fresh;
  return last_sample_t_ > m.sample_time_s ? CommandStatus::kCompensated : CommandStatus::kOk;
}

// No usable measurement this period: hold, then the fallback.
CommandStatus ControllerPolicy::fallback(Command& cmd) {
  if (compensator_ && ++stale_periods_ > hold_periods_ && compensator_->predict(y_used_.data())) {
    // The stabilizing fallback after the hold periods: the controller on the model's prediction,
    // still on its set-point schedule. The set-point stays continuous both ways: a set-point
    // moved to the predicted position is a step of the position gain times the tracking error
    // (0.1 m: three times what the motors give about hover), and the saturated kick is what
    // the linear prediction then cannot follow. (A short gap holds the last command: a late
    // sample then still finds the controller at its own period.)
    last_sample_t_ += Ts_;
    step_.update(last_sample_t_, y_used_.data(), cmd.u);
    ++s_.safe;
    return CommandStatus::kSafe;
  }
  if ((compensator_ ? stale_periods_ : ++stale_periods_) <= hold_periods_) {
    ++s_.held;
    return CommandStatus::kHold;  // cmd.u keeps the last command
  }
  for (int i = 0; i < step_.inputs(); ++i) cmd.u[i] = safe_[i];
  ++s_.safe;
  return CommandStatus::kSafe;
}

ControllerPolicy::Decision ControllerPolicy::step(const Measurement* m, std::int64_t now_realtime_ns, Command& cmd) {
  Decision d;
  d.age_ns = std::nan("");
  if (m) {
    const std::int64_t age_ns = now_realtime_ns - m->write_time_ns;
    d.verdict = judge(*m, age_ns);
    if (d.verdict == MeasurementVerdict::kDimension) ++s_.rejected_dimension;
    if (d.verdict == MeasurementVerdict::kNonfinite) ++s_.rejected_nonfinite;
    if (d.verdict == MeasurementVerdict::kStale) ++s_.rejected_stale;
    d.fresh = d.verdict == MeasurementVerdict::kUsable && use(*m, age_ns);
    if (d.fresh) d.age_ns = static_cast<double>(age_ns);
    // A rejected sample is answered (lockstep waits for it) and consumed too.
    cmd.measurement_source = m->source;
    cmd.measurement_seq = m->seq;
    cmd.measurement_write_time_ns = m->write_time_ns;
    have_source_ = true;
    last_source_ = m->source;
    last_seq_ = m->seq;
  }
  d.status = d.fresh ? run_controller(*m, cmd, d) : fallback(cmd);
  cmd.step = static_cast<unsigned long long>(s_.steps);
  cmd.status = static_cast<unsigned>(d.status);
  if (compensator_) {
    // the model is driven by what the motors apply, not by commands beyond their range
    for (int i = 0; i < step_.inputs(); ++i) deviation_(i) = cmd.u[i];
    if (actuator_) deviation_ = qball::saturate(*actuator_, qball::Input(deviation_));
    deviation_ -= step_.trim();
    compensator_->advance(deviation_.data());
  }
  ++s_.steps;
  return d;
}

}  // namespace sdtk::runtime
