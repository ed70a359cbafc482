#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <random>

#include "sdtk/model/simulate.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"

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
    throw Error(fmt::format("plant: the vehicle left its flight envelope at t = {:.3f} s (pitch {:.3g} rad, roll "
                            "{:.3g} rad): the closed loop is unstable",
                            t_s, x(2), x(7)));
}

bool in_window(double t, double from, double length) { return from >= 0 && t >= from && t < from + length; }
bool listed(const std::vector<long>& seqs, unsigned long long seq) {
  return std::find(seqs.begin(), seqs.end(), static_cast<long>(seq)) != seqs.end();
}

}  // namespace

nlohmann::json PlantSummary::to_json() const {
  std::vector<double> x(final_state.data(), final_state.data() + final_state.size());
  return {{"samples", samples},   {"published", published}, {"dropped", dropped},
          {"delayed", delayed},   {"corrupted", corrupted}, {"commands", commands},
          {"answered", answered}, {"stop_reason", stop_reason}, {"final_state", x},
          {"latency_ns", runtime::to_json(latency_ns)}};
}

PlantSummary run_plant_node(const PlantNodeOptions& o, const std::atomic<bool>& stop) {
  o.parameters.validate("plant parameters");
  if (!(o.rate_hz > 0) || !(o.duration_s > 0))
    throw InputError("plant: rate and duration must be positive");
  if (o.noise_std < 0 || o.faults.drop_probability < 0 || o.faults.drop_probability > 1 || o.faults.delay_s < 0)
    throw InputError("plant: noise must be >= 0, the drop probability in [0, 1], the delay >= 0");
  const double Ts = 1.0 / o.rate_hz;
  const auto period_ns = static_cast<std::int64_t>(std::llround(Ts * 1e9));
  const long samples = std::lround(o.duration_s * o.rate_hz);
  const auto wait = std::chrono::nanoseconds(static_cast<std::int64_t>(o.wait_s * 1e9));

  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0.0, o.noise_std > 0 ? o.noise_std : 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Wind wind(Ts, rng);

  PlantSummary s;
  std::vector<double> latency;
  latency.reserve(samples + 1);
  std::unique_ptr<CsvLog> log;
  if (!o.log_path.empty()) log = std::make_unique<CsvLog>(o.log_path, plant_log_header());

  Participant participant(o.dds.domain, o.dds.cyclone_config);
  Topic mtopic(participant, &sdtk_msgs_Measurement_desc, kMeasurementTopic);
  Topic ctopic(participant, &sdtk_msgs_Command_desc, kCommandTopic);
  Writer writer(participant, mtopic, o.dds.qos);
  Reader reader(participant, ctopic, o.dds.qos);
  WaitSet waitset(participant);
  waitset.attach(reader);
  if (!wait_for_match(writer, reader, wait, stop) && !stop.load())
    throw Error(fmt::format("no controller node matched within {} s (domain, partition and network settings "
                            "must agree)",
                            o.wait_s));
  s.stop_reason = "duration";
  const RealtimeState rt = apply_realtime(o.realtime);
  for (const auto& w : rt.warnings) fmt::print(stderr, "sdtk: warning: {}\n", w);

  const unsigned long long source = static_cast<unsigned long long>(realtime_ns());
  qball::State x = o.initial;
  qball::Input u = qball::hover(o.parameters).second;
  unsigned status = static_cast<unsigned>(CommandStatus::kSafe);
  double latency_last = std::nan("");
  qball::State disturbance = qball::State::Zero();
  unsigned long long answered_seq = ~0ull;
  Command cmd{};

  // Measurements held back by the delay fault: a fixed ring, released in order.
  struct Pending {
    std::int64_t release_ns;
    Measurement m;
  };
  std::vector<Pending> delayed(256);
  std::size_t delayed_head = 0, delayed_tail = 0;

  // Takes the newest command; returns true when it changes u.
  auto receive = [&]() -> bool {
    if (reader.take_newest(cmd) == 0) return false;
    const std::int64_t now = realtime_ns();
    ++s.commands;
    if (cmd.n_inputs != qball::kInputs) return false;
    qball::Input next;
    for (int i = 0; i < qball::kInputs; ++i) next(i) = cmd.u[i];
    if (!next.allFinite()) return false;
    if (cmd.measurement_source == source && cmd.status == static_cast<unsigned>(CommandStatus::kOk) &&
        cmd.measurement_seq != answered_seq) {
      answered_seq = cmd.measurement_seq;
      latency_last = static_cast<double>(now - cmd.measurement_write_time_ns);
      latency.push_back(latency_last);
      ++s.answered;
    }
    u = next;
    status = cmd.status;
    return true;
  };

  Measurement m{};
  m.source = source;
  m.n_outputs = qball::kStates;
  CsvLog::Row row{};
  const std::int64_t start = monotonic_ns();
  double integrated_s = 0;  // real time: x is the state at this plant time
  for (long k = 0; k <= samples; ++k) {
    if (stop.load()) {
      s.stop_reason = "signal";
      break;
    }
    const double t = static_cast<double>(k) * Ts;
    m.seq = static_cast<unsigned long long>(k);
    m.sample_time_s = t;
    m.last = o.lockstep && k == samples;
    for (int i = 0; i < qball::kStates; ++i) m.y[i] = x(i) + (o.noise_std > 0 ? noise(rng) : 0.0);
    if (listed(o.faults.nan_at, m.seq) || listed(o.faults.inf_at, m.seq)) {
      const double bad = listed(o.faults.nan_at, m.seq) ? std::nan("") : INFINITY;
      for (int i = 0; i < qball::kStates; ++i) m.y[i] = bad;
      ++s.corrupted;
    }
    m.write_time_ns = realtime_ns();
    ++s.samples;
    if (in_window(t, o.faults.outage_from_s, o.faults.outage_for_s) ||
        (o.faults.drop_probability > 0 && uniform(rng) < o.faults.drop_probability)) {
      ++s.dropped;
    } else if (in_window(t, o.faults.delay_from_s, o.faults.delay_for_s) && o.faults.delay_s > 0 &&
               delayed_head - delayed_tail < delayed.size()) {
      delayed[delayed_head++ % delayed.size()] = {monotonic_ns() + static_cast<std::int64_t>(o.faults.delay_s * 1e9), m};
      ++s.delayed;
    } else {
      writer.write(&m);
      ++s.published;
    }
    if (log) {
      std::size_t c = 0;
      row[c++] = t;
      row[c++] = static_cast<double>(k);
      for (int i = 0; i < qball::kStates; ++i) row[c++] = x(i);
      for (int i = 0; i < qball::kInputs; ++i) row[c++] = u(i);
      row[c++] = static_cast<double>(status);
      row[c++] = latency_last;
      log->push(row);
    }
    if (k == samples) break;
    if (o.wind) disturbance = wind.next();

    if (o.lockstep) {
      // Advance exactly one period with the command that answers this sample.
      const std::int64_t give_up = monotonic_ns() + wait.count();
      for (;;) {
        if (stop.load()) break;
        if (waitset.wait(std::chrono::milliseconds(100)) && receive() && cmd.measurement_source == source &&
            cmd.measurement_seq == m.seq)
          break;
        if (monotonic_ns() > give_up)
          throw Error(fmt::format("lockstep: no command answering sample {} within {} s", k, o.wait_s));
      }
      if (stop.load()) continue;
      x = qball::advance(o.parameters, x, u, Ts, disturbance);
      require_in_envelope(x, t + Ts);
      continue;
    }
    // Real time: until the next sample instant, apply each command from its arrival on
    // (integrating up to that instant first) and release delayed measurements when due.
    const std::int64_t next_ns = start + (k + 1) * period_ns;
    for (;;) {
      std::int64_t until = next_ns;
      if (delayed_tail != delayed_head) until = std::min(until, delayed[delayed_tail % delayed.size()].release_ns);
      const std::int64_t now = monotonic_ns();
      if (now >= next_ns) break;
      if (until > now && waitset.wait(std::chrono::nanoseconds(until - now))) {
        const double arrival_s = std::min(static_cast<double>(monotonic_ns() - start) * 1e-9, t + Ts);
        if (arrival_s > integrated_s + 1e-9) {
          x = qball::advance(o.parameters, x, u, arrival_s - integrated_s, disturbance);
          integrated_s = arrival_s;
        }
        receive();
      }
      while (delayed_tail != delayed_head && delayed[delayed_tail % delayed.size()].release_ns <= monotonic_ns()) {
        writer.write(&delayed[delayed_tail++ % delayed.size()].m);
        ++s.published;
      }
    }
    if (t + Ts > integrated_s + 1e-9) x = qball::advance(o.parameters, x, u, t + Ts - integrated_s, disturbance);
    integrated_s = t + Ts;
    require_in_envelope(x, integrated_s);
  }
  if (log) log->close();
  s.final_state = x;
  s.latency_ns = summarize(std::move(latency));
  return s;
}

std::vector<HybridSample> simulate_hybrid(const qball::Parameters& p, ControllerStep& step,
                                          const qball::State& x0, int samples) {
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
