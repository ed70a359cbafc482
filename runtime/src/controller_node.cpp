#include <fmt/format.h>

#include <cmath>
#include <exception>
#include <memory>
#include <mutex>

#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/degradation.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/peer_pin.h"

namespace sdtk::runtime {

namespace {

constexpr const char* kStateNames[] = {"X",   "dX",   "theta", "dtheta", "v_theta", "Y",  "dY",  "phi",
                                       "dphi", "v_phi", "Z",    "dZ",     "v_z",     "psi", "dpsi"};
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
  return {{"fifo", r.fifo}, {"priority", r.priority}, {"cpu", r.cpu}, {"memory_locked", r.memory_locked},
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
          {"stop_reason", stop_reason},
          {"rate_hz", rate_hz},
          {"realtime", runtime::to_json(realtime)},
          {"compute_ns", runtime::to_json(compute_ns)},
          {"wake_error_ns", runtime::to_json(wake_error_ns)},
          {"age_ns", runtime::to_json(age_ns)},
          {"wake", wake},
          {"arrival_wait_ns", runtime::to_json(arrival_wait_ns)}};
}

std::string to_string(ControllerWake wake) {
  switch (wake) {
    case ControllerWake::kArrival: return "arrival";
    case ControllerWake::kPhaseLock: return "phase-lock";
    case ControllerWake::kClock: return "clock";
  }
  return "?";
}

ControllerWake parse_controller_wake(const std::string& text) {
  for (auto w : {ControllerWake::kArrival, ControllerWake::kPhaseLock, ControllerWake::kClock})
    if (text == to_string(w)) return w;
  throw InputError(fmt::format("wake '{}': arrival, phase-lock or clock", text));
}

ControllerSummary run_controller_node(ControllerStep& step, const ControllerNodeOptions& o,
                                      const std::atomic<bool>& stop) {
  const int ny = step.outputs(), nu = step.inputs();
  const double Ts = step.period_s();
  const auto period_ns = static_cast<std::int64_t>(std::llround(Ts * 1e9));
  InputVector safe = o.safe_output.size() == 0 ? step.trim() : InputVector(o.safe_output);
  if (safe.size() != nu || !safe.allFinite())
    throw InputError(fmt::format("safe output: {} finite values needed, one per command", nu));
  if (o.hold_periods < 0 || o.max_consecutive_overruns < 1)
    throw InputError("hold periods must be >= 0 and the overrun limit >= 1");
  const double default_age_s = o.compensation_model ? FallbackSettings{}.max_age_s : 3 * Ts;
  const auto max_age_ns = static_cast<std::int64_t>((o.max_age_s > 0 ? o.max_age_s : default_age_s) * 1e9);
  std::optional<DelayCompensator> compensator;
  if (o.compensation_model)
    compensator.emplace(*o.compensation_model, Eigen::MatrixXd(), static_cast<int>(max_age_ns / period_ns));
  if (compensator && (compensator->outputs() != ny || compensator->inputs() != nu))
    throw InputError("compensation model: its inputs and outputs must be the controller's commands and measurements");
  if (o.actuator_model && nu != qball::kInputs)
    throw InputError("actuator model: the QBall-X4's motors take 4 commands");
  OutputVector y_used(ny);
  InputVector deviation(nu);
  double last_sample_t = 0;

  ControllerSummary s;
  s.rate_hz = 1.0 / Ts;
  s.wake = o.lockstep ? "lockstep" : to_string(o.wake);
  const bool on_arrival = !o.lockstep && o.wake == ControllerWake::kArrival;
  const bool phase_lock = !o.lockstep && o.wake == ControllerWake::kPhaseLock;
  const long expected = o.duration_s > 0 ? static_cast<long>(o.duration_s / Ts) + 2 : 1 << 20;
  std::vector<double> compute, wake_error, age, arrival_wait;
  compute.reserve(expected);
  wake_error.reserve(expected);
  age.reserve(expected);
  if (phase_lock) arrival_wait.reserve(expected);
  // Phase lock: wake this long before the measurement is due (a margin for its arrival jitter),
  // and wait for it almost until the next deadline: a late measurement is used the moment it
  // comes (a held step would leave a dynamic controller's state a sample behind).
  const std::int64_t lead_ns = period_ns / 5;
  const std::int64_t window_ns = period_ns - period_ns / 10;

  std::unique_ptr<CsvLog> log;
  if (!o.log_path.empty()) log = std::make_unique<CsvLog>(o.log_path, controller_log_header());
  if (log && (ny > kMaxOutputs || 7 + ny + nu > static_cast<int>(CsvLog::kMaxColumns)))
    throw InputError("controller too large for the step log");

  // The loop's state. With wake = arrival the step runs in Cyclone's receive thread and the
  // watchdog on this one, so all of it is guarded by `mutex` (uncontended in the other modes).
  std::mutex mutex;
  Measurement m{};
  Command cmd{};
  cmd.n_inputs = static_cast<unsigned>(nu);
  for (int i = 0; i < nu; ++i) cmd.u[i] = step.trim()[i];  // nothing computed yet: hover
  bool have_source = false;
  unsigned long long last_source = 0, last_seq = 0;
  long stale_periods = o.hold_periods + 1;  // no command computed yet: the safe output
  long consecutive_overruns = 0;
  CsvLog::Row row{};
  std::int64_t start = 0;
  const Writer* command_writer = nullptr;
  // Measurements from one plant writer at a time (a rival's are counted and dropped).
  PeerPin pin(static_cast<std::int64_t>(o.dds.peer_timeout_s * 1e9));
  const auto from_pinned_plant = [&](const Measurement&, const dds_sample_info_t& si) {
    return PeerPin::accepted(pin.admit(si.publication_handle, monotonic_ns()));
  };

  // One step: judge the measurement just taken (taken > 0) and publish the command: computed
  // from a fresh measurement, else the last one held, else the safe output. Returns "fresh".
  const auto run_step = [&](int taken, std::int64_t wake, std::int64_t wake_error_ns) {
    const std::int64_t now_rt = realtime_ns();
    bool fresh = false;
    if (taken > 0) {
      const bool newer = !have_source || m.source != last_source || m.seq > last_seq;
      const std::int64_t a = now_rt - m.write_time_ns;
      const bool finite = m.n_outputs <= static_cast<unsigned>(kMaxOutputs) &&
                          Eigen::Map<const Eigen::VectorXd>(m.y, m.n_outputs).allFinite() &&
                          std::isfinite(m.sample_time_s);
      if (m.n_outputs == 0) {
        // lockstep: a lost sample (nothing measured), answered as a missing one
      } else if (m.n_outputs != static_cast<unsigned>(ny)) {
        ++s.rejected_dimension;
      } else if (!finite) {
        ++s.rejected_nonfinite;
      } else if (!newer || (!o.lockstep && a > max_age_ns)) {
        ++s.rejected_stale;
      } else {
        const int age_steps = o.lockstep ? 0 : static_cast<int>(std::llround(static_cast<double>(a) / period_ns));
        fresh = !compensator || compensator->compensate(m.y, age_steps, y_used.data());
        if (!compensator) y_used = Eigen::Map<const Eigen::VectorXd>(m.y, ny);
        if (compensator && age_steps > 0) ++s.compensated;
        if (fresh) age.push_back(static_cast<double>(a));
        if (fresh) last_sample_t = m.sample_time_s + age_steps * Ts;
      }
      // A rejected sample is answered (lockstep waits for it) and consumed too.
      cmd.measurement_source = m.source;
      cmd.measurement_seq = m.seq;
      cmd.measurement_write_time_ns = m.write_time_ns;
      have_source = true;
      last_source = m.source;
      last_seq = m.seq;
    }

    std::int64_t compute_ns = 0;
    CommandStatus status;
    if (fresh) {
      if (stale_periods > 0 && s.steps > 0) ++s.recoveries;
      stale_periods = 0;
      const std::int64_t t0 = monotonic_ns();
      step.update(last_sample_t, y_used.data(), cmd.u);
      compute_ns = monotonic_ns() - t0;
      compute.push_back(static_cast<double>(compute_ns));
      status = last_sample_t > m.sample_time_s ? CommandStatus::kCompensated : CommandStatus::kOk;
      ++s.fresh;
    } else if (compensator && ++stale_periods > o.hold_periods && compensator->predict(y_used.data())) {
      // The stabilizing fallback after the hold periods: the controller on the model's prediction,
      // still on its set-point schedule. The set-point stays continuous both ways: a set-point
      // moved to the predicted position is a step of the position gain times the tracking error
      // (0.1 m: three times what the motors give about hover), and the saturated kick is what
      // the linear prediction then cannot follow. (A short gap holds the last command: a late
      // sample then still finds the controller at its own period.)
      last_sample_t += Ts;
      step.update(last_sample_t, y_used.data(), cmd.u);
      status = CommandStatus::kSafe;
      ++s.safe;
    } else if ((compensator ? stale_periods : ++stale_periods) <= o.hold_periods) {
      status = CommandStatus::kHold;  // cmd.u keeps the last command
      ++s.held;
    } else {
      status = CommandStatus::kSafe;
      for (int i = 0; i < nu; ++i) cmd.u[i] = safe[i];
      ++s.safe;
    }
    cmd.step = static_cast<unsigned long long>(s.steps);
    cmd.status = static_cast<unsigned>(status);
    command_writer->write(&cmd);
    if (compensator) {
      for (int i = 0; i < nu; ++i) deviation(i) = cmd.u[i];
      if (o.actuator_model) deviation = qball::saturate(*o.actuator_model, qball::Input(deviation));
      deviation -= step.trim();
      compensator->advance(deviation.data());
    }
    if (log) {
      std::size_t c = 0;
      row[c++] = fresh ? m.sample_time_s : static_cast<double>(wake - start) * 1e-9;
      row[c++] = static_cast<double>(s.steps);
      row[c++] = static_cast<double>(cmd.measurement_seq);
      for (int i = 0; i < ny; ++i) row[c++] = fresh ? y_used(i) : std::nan("");
      for (int i = 0; i < nu; ++i) row[c++] = cmd.u[i];
      row[c++] = static_cast<double>(cmd.status);
      row[c++] = static_cast<double>(compute_ns);
      row[c++] = static_cast<double>(wake_error_ns);
      row[c++] = fresh ? age.back() : std::nan("");
      log->push(row);
    }
    ++s.steps;
    return fresh;
  };

  // wake = arrival: the receive thread's step. It may not throw; a failure ends the loop.
  std::atomic<const Reader*> measurement_reader{nullptr};
  bool finished = false;
  std::exception_ptr failure;
  std::int64_t last_step_ns = 0;
  const auto on_measurement = [&] {
    const Reader* reader = measurement_reader.load();
    if (!reader) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (finished) return;
    const std::int64_t wake = monotonic_ns();
    if (wake - last_step_ns < period_ns / 4) {  // a backlog after a stall: leave it for the newest
      ++s.skipped_backlog;
      return;
    }
    try {
      const int taken = reader->take_newest_if(m, from_pinned_plant);
      if (taken == 0) return;
      run_step(taken, wake, 0);
    } catch (...) {
      failure = std::current_exception();
      finished = true;
      return;
    }
    last_step_ns = wake;
    if (monotonic_ns() - wake > period_ns) {
      ++s.overruns;
      s.max_consecutive_overruns = std::max(s.max_consecutive_overruns, ++consecutive_overruns);
    } else {
      consecutive_overruns = 0;
    }
  };

  Participant participant(o.dds.domain, o.dds.cyclone_config, on_arrival ? o.receive_fifo_priority : 0);
  Topic mtopic(participant, &sdtk_msgs_Measurement_desc, kMeasurementTopic);
  Topic ctopic(participant, &sdtk_msgs_Command_desc, kCommandTopic);
  Writer writer(participant, ctopic, o.dds.qos);
  command_writer = &writer;
  QosSettings pinned_qos = o.dds.qos;  // every writer's sample is judged (peer_pin.h)
  pinned_qos.history_depth = std::max(pinned_qos.history_depth, kPinnedReaderDepth);
  Reader reader(participant, mtopic, pinned_qos,
                on_arrival ? std::function<void()>(on_measurement) : std::function<void()>{});
  WaitSet waitset(participant);
  if (!on_arrival) waitset.attach(reader);
  const auto wait = std::chrono::nanoseconds(static_cast<std::int64_t>(o.wait_s * 1e9));
  if (o.lockstep && !wait_for_match(writer, reader, wait, stop) && !stop.load())
    throw Error(fmt::format("lockstep: no plant node matched within {} s (domain, partition and network "
                            "settings must agree)", o.wait_s));

  s.realtime = apply_realtime(o.realtime);
  if (!participant.warning().empty()) s.realtime.warnings.push_back(participant.warning());
  start = monotonic_ns();
  const std::int64_t end = o.duration_s > 0 ? start + static_cast<std::int64_t>(o.duration_s * 1e9) : INT64_MAX;

  if (on_arrival) {
    // The watchdog: a measurement is missing when none came within 1.5 periods of the last
    // step; then one held (or safe) step per period until one comes.
    const std::int64_t grace_ns = period_ns + period_ns / 2;
    std::int64_t deadline = start + grace_ns;
    long steps_seen = 0;
    {
      std::lock_guard<std::mutex> lock(mutex);
      last_step_ns = start;
    }
    measurement_reader.store(&reader);
    for (;;) {
      sleep_until(deadline, &stop);
      const std::int64_t wake = monotonic_ns();
      std::lock_guard<std::mutex> lock(mutex);
      if (failure) break;
      if (stop.load()) {  // a signal may end the sleep early: no wake-up error to record
        s.stop_reason = "signal";
        break;
      }
      wake_error.push_back(static_cast<double>(wake - deadline));
      if (consecutive_overruns > o.max_consecutive_overruns) {
        s.stop_reason = "overruns";
        break;
      }
      if (wake >= end) {
        s.stop_reason = "duration";
        break;
      }
      if (s.steps != steps_seen) {
        deadline = last_step_ns + grace_ns;
      } else {
        run_step(reader.take_newest(m), wake, wake - deadline);  // a sample left by the backlog rule, if any
        last_step_ns = wake;
        deadline += period_ns;
      }
      steps_seen = s.steps;
    }
    std::lock_guard<std::mutex> lock(mutex);
    finished = true;
    if (failure) std::rethrow_exception(failure);
  } else {
    std::int64_t deadline = start + period_ns;
    for (;;) {
      if (o.lockstep) {
        // The plant waits for each answer, so arrival drives the step; wait in slices to see `stop`.
        const std::int64_t give_up = monotonic_ns() + wait.count();
        while (!stop.load() && !waitset.wait(std::chrono::milliseconds(100))) {
          if (monotonic_ns() > give_up)
            throw Error(fmt::format("lockstep: no measurement within {} s after sample {}", o.wait_s, last_seq));
        }
      } else {
        sleep_until(deadline, &stop);
      }
      const std::int64_t wake = monotonic_ns();
      // Phase lock: -1 when the measurement was already there at the wake-up (we woke late).
      std::int64_t arrival = -1;
      if (phase_lock && !stop.load() && !waitset.wait(std::chrono::nanoseconds(0))) {
        const std::int64_t window_end = deadline + window_ns;
        if (waitset.wait(std::chrono::nanoseconds(std::max<std::int64_t>(window_end - wake, 0)))) {
          arrival = monotonic_ns();
          arrival_wait.push_back(static_cast<double>(arrival - wake));
        } else {
          arrival = window_end;  // nothing came: keep the schedule
        }
      }
      if (stop.load()) {
        s.stop_reason = "signal";
        break;
      }
      const int taken = reader.take_newest_if(m, from_pinned_plant);
      const std::int64_t wake_error_ns = o.lockstep ? 0 : wake - deadline;
      if (!o.lockstep) wake_error.push_back(static_cast<double>(wake_error_ns));
      const bool fresh = run_step(taken, wake, wake_error_ns);

      if (o.lockstep) {
        if (taken > 0 && m.last) {
          s.stop_reason = "plant finished";
          break;
        }
        continue;
      }
      // Next deadline; a step that ended after it is an overrun, and the periods it covered are
      // skipped. Phase lock: re-anchor on an arrival we waited for; after one that was already
      // there, wake a quarter period earlier to find the arrival again.
      if (phase_lock && taken > 0 && fresh)
        deadline = arrival >= 0 ? arrival + period_ns - lead_ns : deadline + period_ns - period_ns / 4;
      else
        deadline += period_ns;
      const std::int64_t done = monotonic_ns();
      if (done > deadline) {
        ++s.overruns;
        const std::int64_t missed = (done - deadline) / period_ns + 1;
        s.missed_periods += missed;
        deadline += missed * period_ns;
        s.max_consecutive_overruns = std::max(s.max_consecutive_overruns, ++consecutive_overruns);
        if (consecutive_overruns > o.max_consecutive_overruns) {
          s.stop_reason = "overruns";
          break;
        }
      } else {
        consecutive_overruns = 0;
      }
      if (deadline > end) {
        s.stop_reason = "duration";
        break;
      }
    }
  }
  if (log) {
    log->close();
    s.log_dropped = static_cast<long>(log->dropped());
  }
  {
    std::lock_guard<std::mutex> lock(mutex);  // the receive thread may still be judging a sample
    s.rejected_foreign = pin.rejected_foreign();
    s.peer_switches = pin.switches();
  }
  s.compute_ns = summarize(std::move(compute));
  s.wake_error_ns = summarize(std::move(wake_error));
  s.age_ns = summarize(std::move(age));
  s.arrival_wait_ns = summarize(std::move(arrival_wait));
  return s;
}

}  // namespace sdtk::runtime
