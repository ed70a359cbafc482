// The attitude and position nodes over DDS (cascade.h): the loops of cascade_loops.cpp, driven
// by sample arrivals (real time: in Cyclone's receive thread, with a watchdog thread for missing
// samples; lockstep: as each sample arrives).
#include <fmt/format.h>

#include <cmath>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>

#include "sdtk/runtime/cascade.h"
#include "sdtk/runtime/csv_log.h"
#include "backlog_rule.h"
#include "sdtk/runtime/peer_pin.h"
#include "pinned_take.h"

namespace sdtk::runtime {
namespace {

// Runs a node's step on arrivals and, in real time, on a watchdog; which arrivals are stepped
// after a stall: backlog_rule.h.
class ArrivalDriver {
 public:
  using Step = std::function<void(const Measurement*, std::int64_t wake_ns, std::int64_t wake_error_ns)>;

  ArrivalDriver(double period_s, std::int64_t peer_timeout_ns, Step step)
      : period_ns_(static_cast<std::int64_t>(std::llround(period_s * 1e9))),
        backlog_(period_ns_),
        pin_(peer_timeout_ns),
        step_(std::move(step)) {}

  std::mutex& mutex() { return mutex_; }
  long skipped() const { return backlog_.skipped(); }
  const PeerPin& pin() const { return pin_; }
  void attach(const Reader* reader) { reader_.store(reader); }

  void on_data() noexcept {
    const Reader* reader = reader_.load();
    if (!reader) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (finished_) return;
    const std::int64_t now = monotonic_ns();
    if (!backlog_.admit(now)) return;
    try {
      if (take(*reader) == 0) return;
      step_(&m_, now, 0);
    } catch (...) {
      failure_ = std::current_exception();
      finished_ = true;
      return;
    }
    backlog_.stepped(now, false);
    ++steps_;
  }

  StopReason run_realtime(const Reader& reader, double duration_s, const std::atomic<bool>& stop,
                          std::vector<double>& wake_error);
  StopReason run_lockstep(const Reader& reader, WaitSet& waitset, double wait_s, const std::atomic<bool>& stop);

 private:
  // The newest sample of the pinned plant writer (a rival's are counted and dropped).
  int take(const Reader& reader) { return take_newest_pinned(reader, m_, pin_); }

  const std::int64_t period_ns_;
  BacklogRule backlog_;
  PeerPin pin_;
  Step step_;
  std::mutex mutex_;
  std::atomic<const Reader*> reader_{nullptr};
  Measurement m_{};
  long steps_ = 0;
  bool finished_ = false;
  std::exception_ptr failure_;
};

StopReason ArrivalDriver::run_realtime(const Reader& reader, double duration_s, const std::atomic<bool>& stop,
                                       std::vector<double>& wake_error) {
  const std::int64_t grace_ns = period_ns_ + period_ns_ / 2;
  const std::int64_t start = monotonic_ns();
  const std::int64_t end = duration_s > 0 ? start + static_cast<std::int64_t>(duration_s * 1e9) : INT64_MAX;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    backlog_.start(start);
  }
  attach(&reader);
  std::int64_t deadline = start + grace_ns;
  long seen = 0;
  StopReason reason = StopReason::kDuration;
  for (;;) {
    sleep_until(deadline, &stop);
    const std::int64_t wake = monotonic_ns();
    std::lock_guard<std::mutex> lock(mutex_);
    if (failure_) break;
    if (stop.load()) {
      reason = StopReason::kSignal;
      break;
    }
    wake_error.push_back(static_cast<double>(wake - deadline));
    if (wake >= end) {
      reason = StopReason::kDuration;
      break;
    }
    if (steps_ != seen) {
      deadline = backlog_.last_step_ns() + grace_ns;
    } else {
      step_(take(reader) > 0 ? &m_ : nullptr, wake, wake - deadline);
      backlog_.stepped(wake, true);
      ++steps_;
      deadline += period_ns_;
    }
    seen = steps_;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  finished_ = true;
  if (failure_) std::rethrow_exception(failure_);
  return reason;
}

StopReason ArrivalDriver::run_lockstep(const Reader& reader, WaitSet& waitset, double wait_s,
                                       const std::atomic<bool>& stop) {
  for (;;) {
    const std::int64_t give_up = monotonic_ns() + static_cast<std::int64_t>(wait_s * 1e9);
    while (!stop.load() && !waitset.wait(std::chrono::milliseconds(100)))
      if (monotonic_ns() > give_up) throw Error(fmt::format("lockstep: no sample within {} s", wait_s));
    if (stop.load()) return StopReason::kSignal;
    if (take(reader) == 0) continue;
    step_(&m_, monotonic_ns(), 0);
    if (m_.last) return StopReason::kPlantFinished;
  }
}

// Judges a sample as every node does: its size, finite values, newer than the last, and its age
// (lockstep: 0) against the compensation limit. Returns the age in periods, or -1 (rejected, counted).
struct SampleJudge {
  int channels;
  double period_s, max_age_s;
  bool lockstep;
  bool have = false;
  unsigned long long source = 0, seq = 0;

  int judge(const Measurement& m, CascadeNodeSummary& s, double& age_ns) {
    age_ns = lockstep ? 0.0 : static_cast<double>(realtime_ns() - m.write_time_ns);
    if (m.n_outputs == 0) return -1;  // lockstep: a lost sample (nothing measured)
    if (m.n_outputs != static_cast<unsigned>(channels)) return ++s.rejected_dimension, -1;
    bool finite = std::isfinite(m.sample_time_s);
    for (int i = 0; i < channels; ++i) finite = finite && std::isfinite(m.y[i]);
    if (!finite) return ++s.rejected_nonfinite, -1;
    const bool newer = !have || m.source != source || m.seq > seq;
    have = true;
    source = m.source;
    seq = m.seq;
    if (!newer || age_ns > max_age_s * 1e9) return ++s.rejected_stale, -1;
    return static_cast<int>(std::llround(age_ns * 1e-9 / period_s));
  }
};

void count(CascadeNodeSummary& s, CommandStatus status, int age, bool usable, CommandStatus& previous) {
  ++s.steps;
  ++s.status_steps[static_cast<unsigned>(status)];
  if (!usable) ++s.without_sample;
  else if (age > 0) ++s.compensated;
  else ++s.fresh;
  if (previous != CommandStatus::kOk && status == CommandStatus::kOk && s.steps > 1) ++s.recoveries;
  previous = status;
}

// Counts the step and publishes `c` (answering m, if any) with its status.
void publish_step(CascadeNodeSummary& s, CommandStatus& previous, Command& c, const Measurement* m,
                  CommandStatus status, int age, const Writer& writer) {
  count(s, status, age, age >= 0, previous);
  if (m) {
    c.measurement_source = m->source;
    c.measurement_seq = m->seq;
    c.measurement_write_time_ns = m->write_time_ns;
  }
  c.step = static_cast<unsigned long long>(s.steps);
  c.status = static_cast<unsigned>(status);
  writer.write(&c);
}

std::unique_ptr<CsvLog> open_log(const std::string& path, std::vector<std::string> header) {
  return path.empty() ? nullptr : std::make_unique<CsvLog>(path, std::move(header));
}

void finish(CascadeNodeSummary& s, std::unique_ptr<CsvLog>& log, std::vector<double> compute, std::vector<double> age,
            std::vector<double> wake_error) {
  if (log) log->close();
  s.compute_ns = summarize(std::move(compute));
  s.age_ns = summarize(std::move(age));
  s.wake_error_ns = summarize(std::move(wake_error));
}

// Lockstep: waits for the set-point that answers motion-capture sample `seq` of `source`.
// The newest set-point of the pinned position-node writer.
int take_setpoint(const Reader& reader, PeerPin& pin, Command& sp) { return take_newest_pinned(reader, sp, pin); }

bool wait_for_setpoint(const Reader& reader, PeerPin& pin, WaitSet& ws, unsigned long long source,
                       unsigned long long seq, double wait_s, const std::atomic<bool>& stop, Command& sp) {
  const std::int64_t give_up = monotonic_ns() + static_cast<std::int64_t>(wait_s * 1e9);
  Command c;
  for (;;) {
    if (take_setpoint(reader, pin, c) > 0) sp = c;
    if (sp.measurement_source == source && sp.measurement_seq >= seq) return true;
    if (stop.load()) return false;
    if (monotonic_ns() > give_up)
      throw Error(fmt::format("lockstep: no set-point for motion-capture sample {} within {} s", seq, wait_s));
    ws.wait(std::chrono::milliseconds(100));
  }
}

// Runs a node's loop on `reader` (lockstep, or real time with the node's scheduling) and fills
// the summary's counters of the run: stop reason, backlog, the pinned plant writer's rivals.
void drive(ArrivalDriver& driver, const Reader& reader, WaitSet& ws, const CascadeNodeOptions& o,
           const std::atomic<bool>& stop, std::vector<double>& wake_error, CascadeNodeSummary& s) {
  s.realtime = apply_realtime(o.realtime);
  s.stop_reason = o.lockstep ? driver.run_lockstep(reader, ws, o.wait_s, stop)
                             : driver.run_realtime(reader, o.duration_s, stop, wake_error);
  s.skipped_backlog = driver.skipped();
  s.rejected_foreign += driver.pin().rejected_foreign();
  s.peer_switches += driver.pin().switches();
}

// A set-point the attitude loop can take: 3 entries or kSetpointChannels (with the velocity
// estimate), all finite; others are counted and dropped (the loop keeps the last one, then brakes).
bool usable_setpoint(const Command& sp, CascadeNodeSummary& s) {
  if (sp.n_inputs != 3 && sp.n_inputs != static_cast<unsigned>(kSetpointChannels)) return ++s.rejected_dimension, false;
  for (unsigned i = 0; i < sp.n_inputs; ++i)
    if (!std::isfinite(sp.u[i])) return ++s.rejected_nonfinite, false;
  return true;
}

std::int64_t peer_timeout_ns(const CascadeNodeOptions& o) {
  return static_cast<std::int64_t>(o.dds.peer_timeout_s * 1e9);
}

}  // namespace

nlohmann::json CascadeNodeSummary::to_json() const {
  nlohmann::json statuses;
  for (int i = 0; i < kCommandStatuses; ++i) statuses[to_string(static_cast<CommandStatus>(i))] = status_steps[i];
  return {{"node", node},
          {"steps", steps},
          {"fresh", fresh},
          {"compensated", compensated},
          {"without_sample", without_sample},
          {"rejected_nonfinite", rejected_nonfinite},
          {"rejected_stale", rejected_stale},
          {"rejected_dimension", rejected_dimension},
          {"skipped_backlog", skipped_backlog},
          {"rejected_foreign", rejected_foreign},
          {"peer_switches", peer_switches},
          {"recoveries", recoveries},
          {"status_steps", statuses},
          {"stop_reason", to_string(stop_reason)},
          {"rate_hz", rate_hz},
          {"realtime", runtime::to_json(realtime)},
          {"compute_ns", runtime::to_json(compute_ns)},
          {"age_ns", runtime::to_json(age_ns)},
          {"wake_error_ns", runtime::to_json(wake_error_ns)}};
}

CascadeNodeSummary run_attitude_node(const FlightFile& flight, const CascadeNodeOptions& o,
                                     const std::atomic<bool>& stop) {
  AttitudeLoop loop(flight, o.parameters);
  const double Ts = 1.0 / flight.inner_rate_hz;
  const auto ratio = static_cast<unsigned long long>(std::llround(flight.inner_rate_hz / flight.outer_rate_hz));
  CascadeNodeSummary s;
  s.node = "attitude";
  s.rate_hz = flight.inner_rate_hz;
  std::unique_ptr<CsvLog> log = open_log(o.log_path, attitude_log_header());
  std::vector<double> compute, ages, wake_error;
  SampleJudge judge{kImuChannels, Ts, flight.fallback.max_age_s, o.lockstep};
  Command cmd{}, sp{};
  cmd.n_inputs = qball::kInputs;
  CommandStatus previous = CommandStatus::kOk;
  const Writer* writer = nullptr;
  const Reader* sp_reader = nullptr;
  WaitSet* sp_waitset = nullptr;
  PeerPin sp_pin(peer_timeout_ns(o));
  const std::int64_t start = monotonic_ns();

  // The set-point in sp, if usable, from now_s on.
  const auto apply_setpoint = [&](double now_s) {
    if (usable_setpoint(sp, s))
      loop.set_setpoint(sp.u, static_cast<int>(sp.n_inputs), static_cast<CommandStatus>(sp.status), now_s);
  };
  const auto step = [&](const Measurement* m, std::int64_t wake, std::int64_t) {
    const double now_s = o.lockstep && m ? m->sample_time_s : static_cast<double>(wake - start) * 1e-9;
    if (o.lockstep && m && m->seq % ratio == 0) {
      if (!wait_for_setpoint(*sp_reader, sp_pin, *sp_waitset, m->source, m->seq / ratio, o.wait_s, stop, sp)) return;
      apply_setpoint(now_s);
    }
    double age_ns = std::nan("");
    const int age = m ? judge.judge(*m, s, age_ns) : -1;
    const std::int64_t t0 = monotonic_ns();
    const CommandStatus status = loop.step(age >= 0 ? m->y : nullptr, std::max(age, 0), now_s, cmd.u);
    compute.push_back(static_cast<double>(monotonic_ns() - t0));
    if (age >= 0) ages.push_back(age_ns);
    publish_step(s, previous, cmd, m, status, age, *writer);
    if (log) {
      CsvLog::Row row{};
      std::size_t c = 0;
      row[c++] = m && age >= 0 ? m->sample_time_s : now_s;
      row[c++] = static_cast<double>(s.steps);
      row[c++] = static_cast<double>(cmd.measurement_seq);
      for (int i = 0; i < kImuChannels; ++i) row[c++] = age >= 0 ? m->y[i] : std::nan("");
      row[c++] = loop.setpoint()(0);
      row[c++] = loop.setpoint()(1);
      for (int i = 0; i < qball::kInputs; ++i) row[c++] = cmd.u[i];
      row[c++] = static_cast<double>(cmd.status);
      row[c++] = compute.back();
      row[c++] = age >= 0 ? age_ns : std::nan("");
      log->push(row);
    }
    // In real time the set-point is taken after the command is out, for the next step: its read
    // is off the sensor-to-command path, and a set-point that arrives at 100 Hz waits at most one
    // inner period more (2 ms at 500 Hz, against the loop's 211 ms motion-capture delay margin).
    if (!o.lockstep && take_setpoint(*sp_reader, sp_pin, sp) > 0) apply_setpoint(now_s);
  };

  ArrivalDriver driver(Ts, peer_timeout_ns(o), step);
  // Cyclone's receive thread, where the nodes' steps run, keeps the default policy: at SCHED_FIFO
  // (which needs Cyclone's single-receive-thread mode) a loaded machine delayed it less (the
  // attitude node's imu-lost time in a fault-free flight beside builds fell from 0.45 to 0.03 s),
  // but on an idle one the inner loop's sensor-to-command median rose by 80 us, from 0.84-0.92x to
  // 1.7-2.2x the ddsperf round trip (bench runtime, 500 and 1000 Hz): the latency target decides.
  Participant participant(o.dds.domain, o.dds.cyclone_config);
  Topic imu_topic(participant, &sdtk_msgs_Measurement_desc, kImuTopic);
  Topic sp_topic(participant, &sdtk_msgs_Command_desc, kSetpointTopic);
  Topic cmd_topic(participant, &sdtk_msgs_Command_desc, kCommandTopic);
  Writer cmd_writer(participant, cmd_topic, o.dds.qos);
  writer = &cmd_writer;
  const QosSettings pinned_qos = pinned_reader_qos(o.dds.qos);
  Reader setpoints(participant, sp_topic, pinned_qos);
  sp_reader = &setpoints;
  WaitSet sp_ws(participant);
  sp_ws.attach(setpoints);
  sp_waitset = &sp_ws;
  Reader imu(participant, imu_topic, pinned_qos,
             o.lockstep ? std::function<void()>{} : std::function<void()>([&] { driver.on_data(); }));
  WaitSet imu_ws(participant);
  imu_ws.attach(imu);
  if (o.lockstep &&
      !wait_for_match(cmd_writer, imu, std::chrono::nanoseconds(static_cast<std::int64_t>(o.wait_s * 1e9)), stop) &&
      !stop.load())
    throw Error(fmt::format("lockstep: no plant node matched within {} s", o.wait_s));
  drive(driver, imu, imu_ws, o, stop, wake_error, s);
  s.rejected_foreign += sp_pin.rejected_foreign();
  s.peer_switches += sp_pin.switches();
  finish(s, log, std::move(compute), std::move(ages), std::move(wake_error));
  return s;
}

CascadeNodeSummary run_position_node(const FlightFile& flight, const CascadeNodeOptions& o,
                                     const std::atomic<bool>& stop) {
  PositionLoop loop(flight, o.parameters, o.schedule);
  const double Ts = 1.0 / flight.outer_rate_hz;
  CascadeNodeSummary s;
  s.node = "position";
  s.rate_hz = flight.outer_rate_hz;
  std::unique_ptr<CsvLog> log = open_log(o.log_path, position_log_header());
  std::vector<double> compute, ages, wake_error;
  SampleJudge judge{kMocapChannels, Ts, flight.fallback.max_age_s, o.lockstep};
  Command sp{};
  sp.n_inputs = kSetpointChannels;
  CommandStatus previous = CommandStatus::kOk;
  const Writer* writer = nullptr;
  double last_t = 0;
  std::int64_t last_t_wake = 0;
  const std::int64_t start = monotonic_ns();

  const auto step = [&](const Measurement* m, std::int64_t wake, std::int64_t) {
    const double now_s = o.lockstep && m ? m->sample_time_s : static_cast<double>(wake - start) * 1e-9;
    double age_ns = std::nan("");
    const int age = m ? judge.judge(*m, s, age_ns) : -1;
    // The plant time of this step: the sample's, or the last one's plus the time since; before a
    // (re)started node's first sample it is unknown (NaN in the log; the loop levels, at time 0).
    const bool timed = age >= 0 || last_t_wake != 0;
    const double t = age >= 0 ? m->sample_time_s + age * Ts
                     : timed  ? last_t + static_cast<double>(wake - last_t_wake) * 1e-9
                              : std::nan("");
    if (age >= 0) {
      last_t = t;
      last_t_wake = wake;
    }
    const std::int64_t t0 = monotonic_ns();
    const CommandStatus status = loop.step(timed ? t : 0.0, age >= 0 ? m->y : nullptr, std::max(age, 0), now_s, sp.u);
    compute.push_back(static_cast<double>(monotonic_ns() - t0));
    if (age >= 0) ages.push_back(age_ns);
    publish_step(s, previous, sp, m, status, age, *writer);
    if (log) {
      CsvLog::Row row{};
      std::size_t c = 0;
      row[c++] = t;
      row[c++] = static_cast<double>(s.steps);
      row[c++] = static_cast<double>(sp.measurement_seq);
      for (int i = 0; i < kMocapChannels; ++i) row[c++] = age >= 0 ? m->y[i] : std::nan("");
      for (int i = 0; i < 3; ++i) row[c++] = loop.reference()(i);
      for (int i = 0; i < 3; ++i) row[c++] = sp.u[i];
      row[c++] = static_cast<double>(sp.status);
      row[c++] = compute.back();
      row[c++] = age >= 0 ? age_ns : std::nan("");
      log->push(row);
    }
  };

  ArrivalDriver driver(Ts, peer_timeout_ns(o), step);
  Participant participant(o.dds.domain, o.dds.cyclone_config);  // default policy: see the attitude node
  Topic mocap_topic(participant, &sdtk_msgs_Measurement_desc, kMocapTopic);
  Topic sp_topic(participant, &sdtk_msgs_Command_desc, kSetpointTopic);
  Writer sp_writer(participant, sp_topic, o.dds.qos);
  writer = &sp_writer;
  Reader mocap(participant, mocap_topic, pinned_reader_qos(o.dds.qos),
               o.lockstep ? std::function<void()>{} : std::function<void()>([&] { driver.on_data(); }));
  WaitSet ws(participant);
  ws.attach(mocap);
  if (o.lockstep &&
      !wait_for_match(sp_writer, mocap, std::chrono::nanoseconds(static_cast<std::int64_t>(o.wait_s * 1e9)), stop) &&
      !stop.load())
    throw Error(fmt::format("lockstep: the plant and the attitude node did not match within {} s", o.wait_s));
  drive(driver, mocap, ws, o, stop, wake_error, s);
  finish(s, log, std::move(compute), std::move(ages), std::move(wake_error));
  return s;
}

}  // namespace sdtk::runtime
