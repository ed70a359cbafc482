#include <fmt/format.h>
#include <sched.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <random>
#include <functional>
#include <thread>

#include "sdtk/model/simulate.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/cascade.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/peer_pin.h"
#include "sdtk/runtime/plant_policy.h"
#include "pinned_take.h"

namespace sdtk::runtime {

namespace {

// The wind filters (5.80) for X and Y, sampled exactly (an Ornstein-Uhlenbeck process
// driven by unit-intensity white noise) and held over each period as an additive
// disturbance W1 C_w1 x_w on the X (resp. Y) subsystem's derivative rows.
class Wind {
 public:
  Wind(double Ts, std::mt19937_64& rng) : rng_(rng) {
    const qball::H2Weights w;
    a_ = std::exp(w.wind_A * Ts);
    sd_ = w.wind_B * std::sqrt((1.0 - a_ * a_) / (-2.0 * w.wind_A));
    gain_ = w.W1 * w.wind_C;
  }
  qball::State next() {
    std::normal_distribution<double> n(0.0, 1.0);
    xw_[0] = a_ * xw_[0] + sd_ * n(rng_);
    xw_[1] = a_ * xw_[1] + sd_ * n(rng_);
    qball::State d = qball::State::Zero();
    d.segment<5>(0) = gain_ * xw_[0];
    d.segment<5>(5) = gain_ * xw_[1];
    return d;
  }

 private:
  std::mt19937_64& rng_;
  double a_, sd_;
  Eigen::Matrix<double, 5, 1> gain_;
  std::array<double, 2> xw_{0.0, 0.0};
};

// A closed loop that diverges would otherwise drive the adaptive integrator into ever smaller
// steps (the node then seems to hang); past 90 degrees of pitch or roll the vehicle has flipped.
void require_in_envelope(const qball::State& x, double t_s) {
  const double tilt = std::max(std::abs(x(2)), std::abs(x(7)));
  if (!x.allFinite() || tilt > M_PI / 2)
    throw Error(
        fmt::format("plant: the vehicle left its flight envelope at t = {:.3f} s (pitch {:.3g} rad, roll "
                    "{:.3g} rad): the closed loop is unstable",
                    t_s, x(2), x(7)));
}

bool in_window(double t, double from, double length) { return from >= 0 && t >= from && t < from + length; }

}  // namespace

nlohmann::json PlantSummary::to_json() const {
  std::vector<double> x(final_state.data(), final_state.data() + final_state.size());
  return {{"samples", samples},
          {"published", published},
          {"dropped", dropped},
          {"delayed", delayed},
          {"corrupted", corrupted},
          {"commands", commands},
          {"answered", answered},
          {"rejected_foreign", rejected_foreign},
          {"peer_switches", peer_switches},
          {"stop_reason", to_string(stop_reason)},
          {"final_state", x},
          {"watchdog_at_s", watchdog_at_s},
          {"max_tilt_rad", max_tilt_rad},
          {"leveller_steps", leveller_steps},
          {"leveller_takeovers", leveller_takeovers},
          {"imu_published", imu_published},
          {"mocap_published", mocap_published},
          {"latency_ns", runtime::to_json(latency_ns)},
          {"wake_error_ns", runtime::to_json(wake_error_ns)}};
}

namespace {

// Commands as they arrive, stamped in Cyclone's receive thread (a data-available listener, so
// that no second thread has to wake before the arrival time is taken); the simulation loop
// drains them in order and applies each from its arrival on. A fixed ring: nothing allocates.
class CommandMailbox {
 public:
  struct Arrival {
    std::int64_t at_ns;  ///< CLOCK_MONOTONIC
    double latency_ns;   ///< measurement written to this command received; NaN if it answers none of ours
    Command command;
  };

  CommandMailbox(unsigned long long source, std::size_t expected, std::int64_t peer_timeout_ns)
      : source_(source), pin_(peer_timeout_ns) {
    latency_.reserve(expected);
  }

  // Called from the listener with the reader that has data. Commands come from one writer at
  // a time (PeerPin on its publication handle); a rival's are counted and dropped.
  void receive(const Reader& reader) noexcept {
    Command c{};
    std::lock_guard<std::mutex> lock(mutex_);
    try {
      if (take_newest_pinned(reader, c, pin_) == 0) return;
    } catch (const DdsError&) {
      return;  // the reader is being deleted at the end of the run
    }
    const std::int64_t now = monotonic_ns(), now_rt = realtime_ns();
    ++commands_;
    double latency = std::nan("");
    if (c.measurement_source == source_ && c.status < static_cast<unsigned>(kCommandStatuses) &&
        computed_on_sample(static_cast<CommandStatus>(c.status)) && c.measurement_seq != answered_seq_) {
      answered_seq_ = c.measurement_seq;
      latency = static_cast<double>(now_rt - c.measurement_write_time_ns);
      if (latency_.size() < latency_.capacity()) latency_.push_back(latency);
    }
    if (head_ - tail_ == ring_.size()) ++tail_;  // full: the oldest goes (never at a sane rate)
    ring_[head_++ % ring_.size()] = {now, latency, c};
    arrived_.notify_one();
  }

  // Moves the arrivals so far into `out` (oldest first); returns how many.
  std::size_t drain(std::array<Arrival, 64>& out) {
    std::lock_guard<std::mutex> lock(mutex_);
    return drain_locked(out);
  }

  // Lockstep: waits until `timeout` for arrivals, then drains them (0: none came).
  std::size_t wait_and_drain(std::array<Arrival, 64>& out, std::chrono::nanoseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    arrived_.wait_for(lock, timeout, [&] { return head_ != tail_; });
    return drain_locked(out);
  }

  long commands() {
    std::lock_guard<std::mutex> lock(mutex_);
    return commands_;
  }
  PeerPin pin() {
    std::lock_guard<std::mutex> lock(mutex_);
    return pin_;
  }
  std::vector<double> take_latencies() {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::move(latency_);
  }

 private:
  std::size_t drain_locked(std::array<Arrival, 64>& out) {
    std::size_t n = 0;
    while (tail_ != head_ && n < out.size()) out[n++] = ring_[tail_++ % ring_.size()];
    return n;
  }

  const unsigned long long source_;
  PeerPin pin_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::array<Arrival, 64> ring_{};
  std::size_t head_ = 0, tail_ = 0;
  long commands_ = 0;
  unsigned long long answered_seq_ = ~0ull;
  std::vector<double> latency_;
};

}  // namespace

namespace {

bool wait_until(const std::function<bool()>& ok, std::chrono::nanoseconds timeout, const std::atomic<bool>& stop) {
  const std::int64_t end = monotonic_ns() + timeout.count();
  while (!ok()) {
    if (stop.load() || monotonic_ns() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// What the plant publishes at each sample, with the injected faults: the full state on one topic
// (single), or the on-board channels at every sample and the motion-capture positions every
// `ratio` samples (cascade; the faults then act on the motion-capture stream). Late samples wait
// in a fixed ring and are released in order (delay fault, motion-capture latency).
class SamplePublisher {
 public:
  SamplePublisher(const PlantNodeOptions& o, const Participant& participant, unsigned long long source)
      : o_(o),
        cascade_(o.structure == PlantStructure::kCascade),
        ratio_(cascade_ ? std::lround(o.rate_hz / o.outer_rate_hz) : 1),
        rng_(o.seed),
        noise_(0.0, o.noise_std > 0 ? o.noise_std : 1.0),
        faults_(o.faults, o.lockstep, cascade_ ? o.mocap_latency_s : 0.0),
        full_topic_(participant, &sdtk_msgs_Measurement_desc, cascade_ ? kMocapTopic : kMeasurementTopic),
        faulted_(participant, full_topic_, o.dds.qos),
        delayed_(256) {
    m_.source = source;
    if (cascade_) {
      imu_topic_ = std::make_unique<Topic>(participant, &sdtk_msgs_Measurement_desc, kImuTopic);
      imu_ = std::make_unique<Writer>(participant, *imu_topic_, o.dds.qos);
    }
  }

  std::mt19937_64& rng() { return rng_; }
  bool matched() const { return faulted_.matched_readers() > 0 && (!imu_ || imu_->matched_readers() > 0); }
  const Writer& any_writer() const { return faulted_; }

  // Publishes sample k (plant time t) of state x.
  void publish(long k, double t, const qball::State& x, bool last, PlantSummary& s) {
    ++s.samples;
    if (cascade_) {
      fill(static_cast<unsigned long long>(k), t, x, kImuStates.data(), kImuChannels, last);
      if (!in_window(t, o_.imu_outage_from_s, o_.imu_outage_for_s)) {
        imu_->write(&m_);
        ++s.imu_published;
        // The attitude node's receive thread (default policy, cascade_nodes.cpp) runs now, not
        // after the simulator's bookkeeping and motion-capture write: a vehicle's IMU does not
        // compete with its controller for a CPU. Measured on one shared CPU: the inner loop's
        // p50 from 1.14x to 1.05x the round trip; not done for the single loop, whose SCHED_FIFO
        // receive thread preempts the simulator anyway, and where it measured 1.05x to 1.11x
        // (docs/runtime.md, session 12).
        if (!o_.lockstep) sched_yield();
      }
      if (k % ratio_ != 0 && !last) return;
      fill(static_cast<unsigned long long>(k / ratio_), t, x, kMocapStates.data(), kMocapChannels, last);
    } else {
      fill(static_cast<unsigned long long>(k), t, x, nullptr, qball::kStates, last);
    }
    publish_faulted(t, s);
  }

  // Releases the held samples that are due; returns the next release time (INT64_MAX: none).
  std::int64_t release(PlantSummary& s) {
    while (tail_ != head_ && delayed_[tail_ % delayed_.size()].release_ns <= monotonic_ns()) {
      faulted_.write(&delayed_[tail_++ % delayed_.size()].m);
      ++s.published;
      if (cascade_) ++s.mocap_published;
    }
    return tail_ != head_ ? delayed_[tail_ % delayed_.size()].release_ns : INT64_MAX;
  }

 private:
  struct Pending {
    std::int64_t release_ns;
    Measurement m;
  };

  void fill(unsigned long long seq, double t, const qball::State& x, const int* states, int n, bool last) {
    m_.seq = seq;
    m_.sample_time_s = t;
    m_.last = o_.lockstep && last;
    m_.n_outputs = static_cast<unsigned>(n);
    for (int i = 0; i < n; ++i) m_.y[i] = x(states ? states[i] : i) + (o_.noise_std > 0 ? noise_(rng_) : 0.0);
    m_.write_time_ns = realtime_ns();
  }

  void publish_faulted(double t, PlantSummary& s) {
    const SampleFate fate = faults_.fate(m_.seq, t, rng_);
    if (fate.corrupted()) {
      for (unsigned i = 0; i < m_.n_outputs; ++i) m_.y[i] = fate.corrupt_with;
      ++s.corrupted;
    }
    if (fate.dropped) {
      ++s.dropped;
      // Lockstep waits for an answer to every sample: a lost one is sent empty (n_outputs 0, "nothing
      // measured"), which the nodes treat as no sample, so drops and outages stay deterministic.
      if (!o_.lockstep) return;
      m_.n_outputs = 0;
    }
    if (fate.delayed) ++s.delayed;
    if (fate.delay_s > 0 && head_ - tail_ < delayed_.size()) {
      delayed_[head_++ % delayed_.size()] = {monotonic_ns() + static_cast<std::int64_t>(fate.delay_s * 1e9), m_};
      return;
    }
    faulted_.write(&m_);
    ++s.published;
    if (cascade_) ++s.mocap_published;
  }

  const PlantNodeOptions& o_;
  const bool cascade_;
  const long ratio_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
  FaultSchedule faults_;
  Topic full_topic_;
  Writer faulted_;
  std::unique_ptr<Topic> imu_topic_;
  std::unique_ptr<Writer> imu_;
  std::vector<Pending> delayed_;
  std::size_t head_ = 0, tail_ = 0;
  Measurement m_{};
};

void validate_plant_options(const PlantNodeOptions& o) {
  o.parameters.validate("plant parameters");
  if (!(o.rate_hz > 0) || !(o.duration_s > 0)) throw InputError("plant: rate and duration must be positive");
  if (o.noise_std < 0 || o.faults.drop_probability < 0 || o.faults.drop_probability > 1 || o.faults.delay_s < 0)
    throw InputError("plant: noise must be >= 0, the drop probability in [0, 1], the delay >= 0");
  if (!(o.watchdog_s >= 0) || !(o.mocap_latency_s >= 0)) throw InputError("plant: watchdog and latency must be >= 0");
  if (o.leveller_flight) {
    if (o.structure != PlantStructure::kCascade) throw InputError("plant: the vehicle's leveller needs the cascade");
    o.leveller_flight->validate("plant: the leveller's flight");
    if (std::abs(o.leveller_flight->inner_rate_hz - o.rate_hz) > 1e-9 * o.rate_hz)
      throw InputError(fmt::format("plant: the flight's inner rate {} Hz is not the plant's {} Hz",
                                   o.leveller_flight->inner_rate_hz, o.rate_hz));
    if (std::abs(o.leveller_flight->outer_rate_hz - o.outer_rate_hz) > 1e-9 * o.outer_rate_hz)
      throw InputError(fmt::format("plant: the flight's outer rate {} Hz is not the plant's motion-capture rate {} Hz",
                                   o.leveller_flight->outer_rate_hz, o.outer_rate_hz));
  }
  if (o.structure == PlantStructure::kCascade) {
    const double ratio = o.rate_hz / o.outer_rate_hz;
    if (!(o.outer_rate_hz > 0) || ratio < 1 || std::abs(ratio - std::round(ratio)) > 1e-9)
      throw InputError(fmt::format("plant: the rate {} Hz must be a whole multiple of the motion-capture rate {} Hz",
                                   o.rate_hz, o.outer_rate_hz));
  }
}

// Real time: sleeps to the next sample instant, releasing delayed measurements when due.
void sleep_releasing(SamplePublisher& publisher, std::int64_t next_ns, const std::atomic<bool>& stop, PlantSummary& s) {
  for (;;) {
    const std::int64_t until = std::min(next_ns, publisher.release(s));
    sleep_until(until, &stop);
    publisher.release(s);
    if (until == next_ns || stop.load()) return;
  }
}

// Real time: integrates the period [t, t + Ts) applying each command from its arrival on;
// returns the plant time integrated to (t + Ts).
double integrate_period(const PlantNodeOptions& o, qball::State& x, CommandIntake& intake,
                        const std::array<CommandMailbox::Arrival, 64>& arrivals, std::size_t n, std::int64_t start,
                        double t, double Ts, double integrated_s, const qball::State& disturbance,
                        unsigned long long k) {
  for (std::size_t i = 0; i < n; ++i) {
    const double arrival_s = std::min(static_cast<double>(arrivals[i].at_ns - start) * 1e-9, t + Ts);
    if (arrival_s > integrated_s + 1e-9) {
      x = qball::advance(o.parameters, x, intake.input(), arrival_s - integrated_s, disturbance);
      integrated_s = arrival_s;
    }
    intake.apply(arrivals[i].command, arrivals[i].at_ns, arrivals[i].latency_ns, k);
  }
  if (t + Ts > integrated_s + 1e-9)
    x = qball::advance(o.parameters, x, intake.input(), t + Ts - integrated_s, disturbance);
  return t + Ts;
}

// Lockstep: waits for the command that answers sample k (false: stopped first).
bool wait_for_answer(const PlantNodeOptions& o, CommandMailbox& mailbox, CommandIntake& intake,
                     std::array<CommandMailbox::Arrival, 64>& arrivals, long k, const std::atomic<bool>& stop) {
  const std::int64_t give_up = monotonic_ns() + static_cast<std::int64_t>(o.wait_s * 1e9);
  bool answered = false;
  while (!answered && !stop.load()) {
    const std::size_t n = mailbox.wait_and_drain(arrivals, std::chrono::milliseconds(100));
    for (std::size_t i = 0; i < n; ++i)
      answered = intake.apply(arrivals[i].command, arrivals[i].at_ns, arrivals[i].latency_ns,
                              static_cast<unsigned long long>(k)) ||
                 answered;
    if (!answered && monotonic_ns() > give_up)
      throw Error(fmt::format("lockstep: no command answering sample {} within {} s", k, o.wait_s));
  }
  return answered;
}

}  // namespace

PlantSummary run_plant_node(const PlantNodeOptions& o, const std::atomic<bool>& stop) {
  validate_plant_options(o);
  const double Ts = 1.0 / o.rate_hz;
  const auto period_ns = static_cast<std::int64_t>(std::llround(Ts * 1e9));
  const long samples = std::lround(o.duration_s * o.rate_hz);
  const auto wait = std::chrono::nanoseconds(static_cast<std::int64_t>(o.wait_s * 1e9));
  PlantSummary s;
  std::vector<double> wake_error;
  wake_error.reserve(samples + 1);
  std::unique_ptr<CsvLog> log;
  if (!o.log_path.empty()) log = std::make_unique<CsvLog>(o.log_path, plant_log_header());

  const unsigned long long source = static_cast<unsigned long long>(realtime_ns());
  CommandMailbox mailbox(source, static_cast<std::size_t>(samples) + 1,
                         static_cast<std::int64_t>(o.dds.peer_timeout_s * 1e9));
  std::atomic<const Reader*> command_reader{nullptr};
  // The command listener runs in Cyclone's receive thread: with the loop's priority, so that a
  // simulator given SCHED_FIFO (it stands for physics, which nothing delays) is not left with
  // commands stuck behind the machine's other work, which its watchdog would count as silence.
  Participant participant(o.dds.domain, o.dds.cyclone_config, o.realtime.fifo_priority);
  SamplePublisher publisher(o, participant, source);
  Wind wind(Ts, publisher.rng());
  Topic ctopic(participant, &sdtk_msgs_Command_desc, kCommandTopic);
  QosSettings pinned_qos = o.dds.qos;  // every writer's sample is judged (peer_pin.h)
  pinned_qos.history_depth = std::max(pinned_qos.history_depth, kPinnedReaderDepth);
  Reader reader(participant, ctopic, pinned_qos, [&] {
    if (const Reader* r = command_reader.load()) mailbox.receive(*r);
  });
  command_reader.store(&reader);
  const bool matched = wait_for_match(publisher.any_writer(), reader, wait, stop) &&
                       wait_until([&] { return publisher.matched(); }, wait, stop);
  if (!matched && !stop.load())
    throw Error(
        fmt::format("no controller node matched within {} s (domain, partition and network settings "
                    "must agree)",
                    o.wait_s));
  s.stop_reason = StopReason::kDuration;
  const RealtimeState rt = apply_realtime(o.realtime);
  for (const auto& w : rt.warnings) fmt::print(stderr, "sdtk: warning: {}\n", w);
  if (!participant.warning().empty()) fmt::print(stderr, "sdtk: warning: {}\n", participant.warning());

  qball::State x = o.initial;
  CommandIntake intake(qball::hover(o.parameters).second, source, o.watchdog_s);
  const qball::Input& u = intake.input();
  qball::State disturbance = qball::State::Zero();
  std::array<CommandMailbox::Arrival, 64> arrivals;
  std::optional<VehicleLeveller> leveller;
  if (o.leveller_flight && !o.lockstep) leveller.emplace(*o.leveller_flight, o.parameters);

  CsvLog::Row row{};
  const std::int64_t start = monotonic_ns();
  double integrated_s = 0;  // real time: x is the state at this plant time
  for (long k = 0; k <= samples; ++k) {
    if (stop.load()) {
      s.stop_reason = StopReason::kSignal;
      break;
    }
    const double t = static_cast<double>(k) * Ts;
    s.max_tilt_rad = std::max({s.max_tilt_rad, std::abs(x(2)), std::abs(x(7))});
    publisher.publish(k, t, x, k == samples, s);
    if (log) {
      std::size_t c = 0;
      row[c++] = t;
      row[c++] = static_cast<double>(k);
      for (int i = 0; i < qball::kStates; ++i) row[c++] = x(i);
      for (int i = 0; i < qball::kInputs; ++i) row[c++] = u(i);
      row[c++] = static_cast<double>(intake.status());
      row[c++] = intake.last_latency_ns();
      log->push(row);
    }
    if (k == samples) break;
    if (o.wind) disturbance = wind.next();

    if (o.lockstep) {
      // Advance exactly one period with the command that answers this sample.
      if (!wait_for_answer(o, mailbox, intake, arrivals, k, stop) || stop.load()) continue;
      x = qball::advance(o.parameters, x, u, Ts, disturbance);
      require_in_envelope(x, t + Ts);
      continue;
    }
    // The attitude node silent: the vehicle's own leveller commands from this sample on.
    if (leveller)
      if (const auto level = leveller->command(x, t, intake.silent_s(monotonic_ns()), intake.status()))
        intake.take_over(*level);
    // Real time: sleep to the next sample instant, then apply the commands of this period,
    // each from its arrival on.
    const std::int64_t next_ns = start + (k + 1) * period_ns;
    sleep_releasing(publisher, next_ns, stop, s);
    if (stop.load()) continue;  // the signal ended the sleep early; the loop's top stops
    wake_error.push_back(static_cast<double>(monotonic_ns() - next_ns));
    integrated_s = integrate_period(o, x, intake, arrivals, mailbox.drain(arrivals), start, t, Ts, integrated_s,
                                    disturbance, static_cast<unsigned long long>(k));
    require_in_envelope(x, integrated_s);
    // The vehicle's failsafe: a command that stopped coming is not applied for ever.
    if (intake.watchdog_expired(monotonic_ns())) {
      s.stop_reason = StopReason::kWatchdog;
      s.watchdog_at_s = integrated_s;
      break;
    }
  }
  if (log) log->close();
  s.final_state = x;
  if (leveller) {
    s.leveller_steps = leveller->steps();
    s.leveller_takeovers = leveller->takeovers();
  }
  s.commands = mailbox.commands();
  const PeerPin pin = mailbox.pin();
  s.rejected_foreign = pin.rejected_foreign();
  s.peer_switches = pin.switches();
  std::vector<double> latency = mailbox.take_latencies();
  s.answered = static_cast<long>(latency.size());
  s.latency_ns = summarize(std::move(latency));
  s.wake_error_ns = summarize(std::move(wake_error));
  return s;
}

std::vector<HybridSample> simulate_hybrid(const qball::Parameters& p, ControllerStep& step, const qball::State& x0,
                                          int samples) {
  if (step.outputs() != qball::kStates || step.inputs() != qball::kInputs)
    throw InputError(fmt::format("simulate_hybrid: the controller must read {} outputs and write {} commands",
                                 qball::kStates, qball::kInputs));
  std::vector<HybridSample> out;
  out.reserve(samples + 1);
  qball::State x = x0;
  for (int k = 0; k <= samples; ++k) {
    HybridSample h{static_cast<double>(k) * step.period_s(), x, qball::Input::Zero()};
    step.update(h.t_s, h.y.data(), h.u.data());
    out.push_back(h);
    if (k < samples) x = qball::advance(p, x, h.u, step.period_s());
  }
  return out;
}

}  // namespace sdtk::runtime
