#pragma once
// The controller node's policy for one period, without DDS (unit-tested without processes):
// judge the measurement taken (size, finite values, newer than the last, age), then command
// from it (fresh, or compensated by its age through the loop model), else hold, else the
// fallback (with a model: after hold_periods the controller on the model's prediction, on its
// set-point schedule; without: the last command, then the safe output), and count each
// decision and each return to fresh data. run_controller_node
// (nodes.h) feeds it what the reader took and publishes the command it fills.
#include <cstdint>
#include <optional>

#include "sdtk/runtime/controller_step.h"
#include "sdtk/runtime/degradation.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"

namespace sdtk::runtime {

/// What the policy made of the measurement of a period.
enum class MeasurementVerdict {
  kNone,       ///< nothing taken this period
  kLost,       ///< lockstep: a sample the plant lost (no outputs), answered as a missing one
  kDimension,  ///< the wrong number of outputs
  kNonfinite,  ///< a NaN or Inf value or sample time
  kStale,      ///< not newer than the last of its source, or older than the age limit
  kUsable,     ///< used (fresh, or compensated by its age)
};

class ControllerPolicy {
 public:
  /// Reads the step's sizes, period and trim and the options' safe output, hold periods,
  /// overrun limit, age limit, compensation and actuator models. Throws InputError for a safe
  /// output that is not one finite value per command, hold_periods < 0,
  /// max_consecutive_overruns < 1, a compensation model whose inputs and outputs are not the
  /// controller's, or an actuator model for other than 4 commands.
  ControllerPolicy(ControllerStep& step, const ControllerNodeOptions& options);

  struct Decision {
    MeasurementVerdict verdict = MeasurementVerdict::kNone;
    bool fresh = false;  ///< the controller ran on a measurement (fresh or compensated)
    CommandStatus status = CommandStatus::kOk;
    std::int64_t compute_ns = 0;  ///< the controller update alone (0 unless fresh)
    double age_ns = 0;            ///< write stamp to now of the measurement used (NaN unless fresh)
  };

  /// One period: `m` is the measurement taken (nullptr: none), `now_realtime_ns` the
  /// CLOCK_REALTIME now its write stamp is compared with. Fills cmd.u, cmd.status, cmd.step
  /// and, when a measurement was taken, the measurement_* fields it answers; advances the
  /// compensation model by the command and counts the decision in counters().
  Decision step(const Measurement* m, std::int64_t now_realtime_ns, Command& cmd);

  /// steps, fresh, held, safe, rejected_nonfinite, rejected_stale, rejected_dimension,
  /// compensated, recoveries; the other fields are the node's.
  const ControllerSummary& counters() const { return s_; }
  /// The measurement the last fresh step used (compensated to now), for the log.
  const OutputVector& used() const { return y_used_; }
  /// The plant time of the last controller update (the sample's, plus its age).
  double sample_time_s() const { return last_sample_t_; }
  std::int64_t period_ns() const { return period_ns_; }
  std::int64_t max_age_ns() const { return max_age_ns_; }
  unsigned long long last_seq() const { return last_seq_; }

 private:
  MeasurementVerdict judge(const Measurement& m, std::int64_t age_ns) const;
  bool use(const Measurement& m, std::int64_t age_ns);
  CommandStatus fallback(Command& cmd);
  CommandStatus run_controller(const Measurement& m, Command& cmd, Decision& d);

  ControllerStep& step_;
  const bool lockstep_;
  const int hold_periods_;
  const double Ts_;
  const std::int64_t period_ns_;
  std::int64_t max_age_ns_ = 0;
  InputVector safe_;
  std::optional<DelayCompensator> compensator_;
  std::optional<qball::Parameters> actuator_;
  OutputVector y_used_;
  InputVector deviation_;
  double last_sample_t_ = 0;
  bool have_source_ = false;
  unsigned long long last_source_ = 0, last_seq_ = 0;
  long stale_periods_;  // periods without a fresh measurement (none computed yet: past the hold)
  ControllerSummary s_;
};

}  // namespace sdtk::runtime
