#include <fmt/format.h>

#include <cmath>
#include <exception>
#include <memory>
#include <mutex>

#include "backlog_rule.h"
#include "sdtk/runtime/controller_policy.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/peer_pin.h"
#include "pinned_take.h"

namespace sdtk::runtime {

namespace {

constexpr const char* kStateNames[] = {"X",    "dX",    "theta", "dtheta", "v_theta", "Y",   "dY",  "phi",
                                       "dphi", "v_phi", "Z",     "dZ",     "v_z",     "psi", "dpsi"};
constexpr const char* kInputNames[] = {"u_theta", "u_phi", "u_z", "u_psi"};

}  // namespace

std::vector<std::string> controller_log_header() {
  std::vector<std::string> h{"t", "step", "seq"};
  for (const char* s : kStateNames) h.emplace_back(s);
  for (const char* u : kInputNames) h.emplace_back(u);
  for (const char* c : {"status", "compute_ns", "wake_error_ns", "age_ns"}) h.emplace_back(c);
  return h;
}

std::vector<std::string> plant_log_header() {
  std::vector<std::string> h{"t", "seq"};
  for (const char* s : kStateNames) h.emplace_back(s);
  for (const char* u : kInputNames) h.emplace_back(u);
  for (const char* c : {"status", "latency_ns"}) h.emplace_back(c);
  return h;
}

nlohmann::json to_json(const RealtimeState& r) {
  return {{"fifo", r.fifo},
          {"priority", r.priority},
          {"cpu", r.cpu},
          {"memory_locked", r.memory_locked},
          {"warnings", r.warnings}};
}

nlohmann::json ControllerSummary::to_json() const {
  return {{"steps", steps},
          {"fresh", fresh},
          {"held", held},
          {"safe", safe},
          {"rejected_nonfinite", rejected_nonfinite},
          {"rejected_stale", rejected_stale},
          {"compensated", compensated},
          {"skipped_backlog", skipped_backlog},
          {"rejected_dimension", rejected_dimension},
          {"rejected_foreign", rejected_foreign},
          {"peer_switches", peer_switches},
          {"recoveries", recoveries},
          {"missed_periods", missed_periods},
          {"overruns", overruns},
          {"max_consecutive_overruns", max_consecutive_overruns},
          {"log_dropped", log_dropped},
          {"stop_reason", to_string(stop_reason)},
          {"rate_hz", rate_hz},
          {"realtime", runtime::to_json(realtime)},
          {"compute_ns", runtime::to_json(compute_ns)},
          {"wake_error_ns", runtime::to_json(wake_error_ns)},
          {"age_ns", runtime::to_json(age_ns)},
          {"wake", wake ? to_string(*wake) : "lockstep"},
          {"arrival_wait_ns", runtime::to_json(arrival_wait_ns)}};
}

std::string to_string(ControllerWake wake) { return enum_name(kControllerWakeNames, wake); }

ControllerWake parse_controller_wake(const std::string& text) {
  return parse_enum(kControllerWakeNames, text, "--wake");
}

namespace {

// The node around the policy: the measurement and command buffers, the log, the
// distributions and the node's own counters (overruns, backlog, stop reason). With wake =
// arrival the step runs in Cyclone's receive thread and the watchdog on the node's, so all of
// it is guarded by `mutex` (uncontended in the other modes).
class ControllerLoop {
 public:
  ControllerLoop(ControllerStep& step, const ControllerNodeOptions& o)
      : options(o),
        policy(step, o),
        period_ns(policy.period_ns()),
        pin(static_cast<std::int64_t>(o.dds.peer_timeout_s * 1e9)),
        ny_(step.outputs()),
        nu_(step.inputs()) {
    if (!o.log_path.empty()) log_ = std::make_unique<CsvLog>(o.log_path, controller_log_header());
    if (log_ && (ny_ > kMaxOutputs || 7 + ny_ + nu_ > static_cast<int>(CsvLog::kMaxColumns)))
      throw InputError("controller too large for the step log");
    s.rate_hz = policy.counters().rate_hz;
    if (!o.lockstep) s.wake = o.wake;
    const long expected = o.duration_s > 0 ? static_cast<long>(o.duration_s / step.period_s()) + 2 : 1 << 20;
    compute.reserve(expected);
    wake_error.reserve(expected);
    age.reserve(expected);
    if (!o.lockstep && o.wake == ControllerWake::kPhaseLock) arrival_wait.reserve(expected);
    cmd.n_inputs = static_cast<unsigned>(nu_);
    for (int i = 0; i < nu_; ++i) cmd.u[i] = step.trim()[i];  // nothing computed yet: hover
  }

  /// The newest measurement of the pinned plant writer into `m` (pinned_take.h); the loop's
  /// only way to read. Returns how many were accepted.
  int take_pinned(const Reader& reader) { return take_newest_pinned(reader, m, pin); }
  /// One step on the measurement just taken (taken > 0) or none; publishes and logs the
  /// command. Returns "fresh".
  bool run_step(int taken, std::int64_t wake, std::int64_t wake_error_ns) {
    const ControllerPolicy::Decision d = policy.step(taken > 0 ? &m : nullptr, realtime_ns(), cmd);
    if (d.fresh) {
      compute.push_back(static_cast<double>(d.compute_ns));
      age.push_back(d.age_ns);
    }
    writer->write(&cmd);
    if (log_) log_step(d, wake, wake_error_ns);
    return d.fresh;
  }
  /// Counts a step that overran (or did not); true when the consecutive ones exceed the limit.
  bool count_overrun(bool overran) {
    if (!overran) {
      consecutive_overruns = 0;
      return false;
    }
    ++s.overruns;
    s.max_consecutive_overruns = std::max(s.max_consecutive_overruns, ++consecutive_overruns);
    return consecutive_overruns > options.max_consecutive_overruns;
  }
  long steps() const { return policy.counters().steps; }
  ControllerSummary finish();

  const ControllerNodeOptions& options;
  ControllerPolicy policy;
  const std::int64_t period_ns;
  ControllerSummary s;  // the node's counters; the policy's are merged by finish()
  std::vector<double> compute, wake_error, age, arrival_wait;
  std::mutex mutex;
  Measurement m{};
  Command cmd{};
  long consecutive_overruns = 0;
  std::int64_t start = 0;
  const Writer* writer = nullptr;
  PeerPin pin;

 private:
  void log_step(const ControllerPolicy::Decision& d, std::int64_t wake, std::int64_t wake_error_ns) {
    std::size_t c = 0;
    row_[c++] = d.fresh ? m.sample_time_s : static_cast<double>(wake - start) * 1e-9;
    row_[c++] = static_cast<double>(cmd.step);
    row_[c++] = static_cast<double>(cmd.measurement_seq);
    for (int i = 0; i < ny_; ++i) row_[c++] = d.fresh ? policy.used()(i) : std::nan("");
    for (int i = 0; i < nu_; ++i) row_[c++] = cmd.u[i];
    row_[c++] = static_cast<double>(cmd.status);
    row_[c++] = static_cast<double>(d.compute_ns);
    row_[c++] = static_cast<double>(wake_error_ns);
    row_[c++] = d.fresh ? d.age_ns : std::nan("");
    log_->push(row_);
  }

  const int ny_, nu_;
  std::unique_ptr<CsvLog> log_;
  CsvLog::Row row_{};
};

ControllerSummary ControllerLoop::finish() {
  if (log_) {
    log_->close();
    s.log_dropped = static_cast<long>(log_->dropped());
  }
  {
    std::lock_guard<std::mutex> lock(mutex);  // the receive thread may still be judging a sample
    s.rejected_foreign = pin.rejected_foreign();
    s.peer_switches = pin.switches();
  }
  const ControllerSummary& p = policy.counters();
  s.steps = p.steps;
  s.fresh = p.fresh;
  s.held = p.held;
  s.safe = p.safe;
  s.rejected_nonfinite = p.rejected_nonfinite;
  s.rejected_stale = p.rejected_stale;
  s.rejected_dimension = p.rejected_dimension;
  s.compensated = p.compensated;
  s.recoveries = p.recoveries;
  s.compute_ns = summarize(std::move(compute));
  s.wake_error_ns = summarize(std::move(wake_error));
  s.age_ns = summarize(std::move(age));
  s.arrival_wait_ns = summarize(std::move(arrival_wait));
  return s;
}

// wake = arrival, the receive thread's step, with the backlog rule of backlog_rule.h. It may not
// throw; a failure ends the loop.
class ArrivalStep {
 public:
  explicit ArrivalStep(ControllerLoop& loop) : backlog(loop.period_ns), loop_(loop) {}
  void attach(const Reader* reader) { reader_.store(reader); }
  void operator()() {
    const Reader* reader = reader_.load();
    if (!reader) return;
    std::lock_guard<std::mutex> lock(loop_.mutex);
    if (finished) return;
    const std::int64_t wake = monotonic_ns();
    if (!backlog.admit(wake)) return;
    try {
      const int taken = loop_.take_pinned(*reader);
      if (taken == 0) return;
      loop_.run_step(taken, wake, 0);
    } catch (...) {
      failure = std::current_exception();
      finished = true;
      return;
    }
    backlog.stepped(wake, false);
    loop_.count_overrun(monotonic_ns() - wake > loop_.period_ns);
  }

  bool finished = false;  // guarded by the loop's mutex, as the rest
  std::exception_ptr failure;
  BacklogRule backlog;

 private:
  ControllerLoop& loop_;
  std::atomic<const Reader*> reader_{nullptr};
};

// wake = arrival, the watchdog: a measurement is missing when none came within 1.5 periods of
// the last step; then one held (or safe) step per period until one comes.
void run_arrival(ControllerLoop& loop, ArrivalStep& arrival, const Reader& reader, std::int64_t end,
                 const std::atomic<bool>& stop) {
  const std::int64_t grace_ns = loop.period_ns + loop.period_ns / 2;
  std::int64_t deadline = loop.start + grace_ns;
  long steps_seen = 0;
  {
    std::lock_guard<std::mutex> lock(loop.mutex);
    arrival.backlog.start(loop.start);
  }
  arrival.attach(&reader);
  for (;;) {
    sleep_until(deadline, &stop);
    const std::int64_t wake = monotonic_ns();
    std::lock_guard<std::mutex> lock(loop.mutex);
    if (arrival.failure) break;
    if (stop.load()) {  // a signal may end the sleep early: no wake-up error to record
      loop.s.stop_reason = StopReason::kSignal;
      break;
    }
    loop.wake_error.push_back(static_cast<double>(wake - deadline));
    if (loop.consecutive_overruns > loop.options.max_consecutive_overruns) {
      loop.s.stop_reason = StopReason::kOverruns;
      break;
    }
    if (wake >= end) {
      loop.s.stop_reason = StopReason::kDuration;
      break;
    }
    if (loop.steps() != steps_seen) {
      deadline = arrival.backlog.last_step_ns() + grace_ns;
    } else {
      loop.run_step(loop.take_pinned(reader), wake, wake - deadline);  // a sample left by the backlog rule, if any
      arrival.backlog.stepped(wake, true);
      deadline += loop.period_ns;
    }
    steps_seen = loop.steps();
  }
  std::lock_guard<std::mutex> lock(loop.mutex);
  arrival.finished = true;
  loop.s.skipped_backlog = arrival.backlog.skipped();
  if (arrival.failure) std::rethrow_exception(arrival.failure);
}

// Lockstep: the plant waits for each answer, so arrival drives the step; wait in slices to see
// `stop`. Ends at the plant's last sample.
void run_lockstep(ControllerLoop& loop, const Reader& reader, WaitSet& waitset, const std::atomic<bool>& stop) {
  const auto wait = std::chrono::nanoseconds(static_cast<std::int64_t>(loop.options.wait_s * 1e9));
  for (;;) {
    const std::int64_t give_up = monotonic_ns() + wait.count();
    while (!stop.load() && !waitset.wait(std::chrono::milliseconds(100))) {
      if (monotonic_ns() > give_up)
        throw Error(fmt::format("lockstep: no measurement within {} s after sample {}", loop.options.wait_s,
                                loop.policy.last_seq()));
    }
    const std::int64_t wake = monotonic_ns();
    if (stop.load()) {
      loop.s.stop_reason = StopReason::kSignal;
      return;
    }
    const int taken = loop.take_pinned(reader);
    loop.run_step(taken, wake, 0);
    if (taken > 0 && loop.m.last) {
      loop.s.stop_reason = StopReason::kPlantFinished;
      return;
    }
  }
}

// Phase lock: wake this long before the measurement is due (a margin for its arrival jitter),
// and wait for it almost until the next deadline: a late measurement is used the moment it
// comes (a held step would leave a dynamic controller's state a sample behind).
struct PhaseLock {
  std::int64_t lead_ns, window_ns;
  explicit PhaseLock(std::int64_t period_ns) : lead_ns(period_ns / 5), window_ns(period_ns - period_ns / 10) {}

  /// After waking at `wake` for `deadline`: the arrival time waited for, `deadline + window`
  /// when nothing came, or -1 when the measurement was already there (we woke late).
  std::int64_t wait(ControllerLoop& loop, WaitSet& waitset, std::int64_t deadline, std::int64_t wake) const {
    if (waitset.wait(std::chrono::nanoseconds(0))) return -1;
    const std::int64_t window_end = deadline + window_ns;
    if (!waitset.wait(std::chrono::nanoseconds(std::max<std::int64_t>(window_end - wake, 0))))
      return window_end;  // nothing came: keep the schedule
    const std::int64_t arrival = monotonic_ns();
    loop.arrival_wait.push_back(static_cast<double>(arrival - wake));
    return arrival;
  }
  /// Re-anchors on an arrival waited for; after one that was already there, a quarter
  /// period earlier to find the arrival again.
  std::int64_t next(std::int64_t deadline, std::int64_t arrival, std::int64_t period_ns) const {
    return arrival >= 0 ? arrival + period_ns - lead_ns : deadline + period_ns - period_ns / 4;
  }
};

// wake = clock or phase-lock: the node's own thread on absolute deadlines; a step that ends
// after the next deadline is an overrun, and the periods it covered are skipped.
void run_timed(ControllerLoop& loop, const Reader& reader, WaitSet& waitset, std::int64_t end, bool phase_lock,
               const std::atomic<bool>& stop) {
  const PhaseLock lock(loop.period_ns);
  std::int64_t deadline = loop.start + loop.period_ns;
  for (;;) {
    sleep_until(deadline, &stop);
    const std::int64_t wake = monotonic_ns();
    const std::int64_t arrival = phase_lock && !stop.load() ? lock.wait(loop, waitset, deadline, wake) : -1;
    if (stop.load()) {
      loop.s.stop_reason = StopReason::kSignal;
      return;
    }
    const int taken = loop.take_pinned(reader);
    loop.wake_error.push_back(static_cast<double>(wake - deadline));
    const bool fresh = loop.run_step(taken, wake, wake - deadline);
    deadline =
        phase_lock && taken > 0 && fresh ? lock.next(deadline, arrival, loop.period_ns) : deadline + loop.period_ns;
    const std::int64_t done = monotonic_ns();
    const bool overran = done > deadline;
    if (overran) {
      const std::int64_t missed = (done - deadline) / loop.period_ns + 1;
      loop.s.missed_periods += missed;
      deadline += missed * loop.period_ns;
    }
    if (loop.count_overrun(overran)) {
      loop.s.stop_reason = StopReason::kOverruns;
      return;
    }
    if (deadline > end) {
      loop.s.stop_reason = StopReason::kDuration;
      return;
    }
  }
}

}  // namespace

ControllerSummary run_controller_node(ControllerStep& step, const ControllerNodeOptions& o,
                                      const std::atomic<bool>& stop) {
  ControllerLoop loop(step, o);
  ArrivalStep arrival(loop);
  const bool on_arrival = !o.lockstep && o.wake == ControllerWake::kArrival;
  Participant participant(o.dds.domain, o.dds.cyclone_config, on_arrival ? o.receive_fifo_priority : 0);
  Topic mtopic(participant, &sdtk_msgs_Measurement_desc, kMeasurementTopic);
  Topic ctopic(participant, &sdtk_msgs_Command_desc, kCommandTopic);
  Writer writer(participant, ctopic, o.dds.qos);
  loop.writer = &writer;
  QosSettings pinned_qos = o.dds.qos;  // every writer's sample is judged (peer_pin.h)
  pinned_qos.history_depth = std::max(pinned_qos.history_depth, kPinnedReaderDepth);
  Reader reader(participant, mtopic, pinned_qos,
                on_arrival ? std::function<void()>([&arrival] { arrival(); }) : std::function<void()>{});
  WaitSet waitset(participant);
  if (!on_arrival) waitset.attach(reader);
  const auto wait = std::chrono::nanoseconds(static_cast<std::int64_t>(o.wait_s * 1e9));
  if (o.lockstep && !wait_for_match(writer, reader, wait, stop) && !stop.load())
    throw Error(
        fmt::format("lockstep: no plant node matched within {} s (domain, partition and network "
                    "settings must agree)",
                    o.wait_s));

  loop.s.realtime = apply_realtime(o.realtime);
  if (!participant.warning().empty()) loop.s.realtime.warnings.push_back(participant.warning());
  loop.start = monotonic_ns();
  const std::int64_t end = o.duration_s > 0 ? loop.start + static_cast<std::int64_t>(o.duration_s * 1e9) : INT64_MAX;
  if (o.lockstep) run_lockstep(loop, reader, waitset, stop);
  else if (on_arrival) run_arrival(loop, arrival, reader, end, stop);
  else run_timed(loop, reader, waitset, end, o.wake == ControllerWake::kPhaseLock, stop);
  return loop.finish();
}

}  // namespace sdtk::runtime
