#include "sdtk/runtime/soak.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "sdtk/model/csv.h"
#include "sdtk/model/error.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/process.h"

namespace sdtk::runtime {

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

// VmRSS (kB) and Threads of /proc/PID/status, the entries of /proc/PID/fd; zeros once the
// process is gone (the sample is then not taken).
ResourceSample sample_process(pid_t pid, double t_s, const std::string& log) {
  ResourceSample s;
  s.t_s = t_s;
  std::ifstream status(fmt::format("/proc/{}/status", pid));
  for (std::string line; std::getline(status, line);) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "VmRSS:") in >> s.rss_kib;
    else if (key == "Threads:") in >> s.threads;
  }
  std::error_code ec;
  for (auto it = fs::directory_iterator(fmt::format("/proc/{}/fd", pid), ec); !ec && it != fs::directory_iterator();
       it.increment(ec))
    ++s.fds;
  const auto size = fs::file_size(log, ec);
  s.log_bytes = ec ? 0 : static_cast<long>(size);
  return s;
}

double load_average_1min() {
  std::ifstream in("/proc/loadavg");
  double load = 0;
  in >> load;
  return load;
}

// The columns a step log is read for: its counter and the windowed quantities.
struct LogColumns {
  int counter = -1;
  std::vector<std::pair<int, Distribution SoakWindow::*>> windowed;
  /// The controller logs 0 for what a step did not measure: the wake-up error of a step the
  /// measurement's arrival started (phase-lock wake), the update time of a step without a
  /// fresh measurement. Those zeros are left out of its windows.
  bool zero_is_missing = false;
};

LogColumns columns_of(const std::string& path, const std::vector<std::string>& header) {
  const auto index = [&](const char* name) {
    return static_cast<int>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  LogColumns c;
  if (header == plant_log_header()) {
    c.counter = index("seq");
    c.windowed = {{index("latency_ns"), &SoakWindow::latency_ns}};
  } else if (header == controller_log_header()) {
    c.counter = index("step");
    c.windowed = {{index("wake_error_ns"), &SoakWindow::wake_error_ns}, {index("compute_ns"), &SoakWindow::compute_ns}};
    c.zero_is_missing = true;
  } else {
    throw InputError(fmt::format("{}: not a plant or controller step log (columns: {})", path, fmt::join(header, ",")));
  }
  return c;
}

// The finite cells of one window, summarized into it when the rows move on to the next.
class WindowAccumulator {
 public:
  WindowAccumulator(std::vector<SoakWindow>& windows, const LogColumns& c)
      : windows_(windows), columns_(c), values_(c.windowed.size()) {}
  void add(long window, const std::vector<double>& row) {
    if (window < 0 || window >= static_cast<long>(windows_.size())) return;  // after the plant's flight
    if (window != current_) flush();
    current_ = window;
    for (std::size_t i = 0; i < columns_.windowed.size(); ++i) {
      const double v = row[static_cast<std::size_t>(columns_.windowed[i].first)];
      if (std::isfinite(v) && !(columns_.zero_is_missing && v == 0)) values_[i].push_back(v);
    }
  }
  void flush() {
    if (current_ < 0) return;
    for (std::size_t i = 0; i < columns_.windowed.size(); ++i)
      windows_[static_cast<std::size_t>(current_)].*(columns_.windowed[i].second) = summarize(std::move(values_[i]), 0);
    for (auto& v : values_) v.clear();
    current_ = -1;
  }

 private:
  std::vector<SoakWindow>& windows_;
  const LogColumns& columns_;
  std::vector<std::vector<double>> values_;
  long current_ = -1;
};

long summary_count(const nlohmann::json& summary, const char* key) {
  return summary.contains(key) && summary[key].is_number() ? summary[key].get<long>() : 0;
}

nlohmann::json series(const std::vector<ResourceSample>& samples, long ResourceSample::*field, double warmup_s) {
  if (samples.empty()) return nlohmann::json::object();
  long max = 0;
  for (const auto& s : samples) max = std::max(max, s.*field);
  const auto after =
      std::find_if(samples.begin(), samples.end(), [&](const ResourceSample& s) { return s.t_s >= warmup_s; });
  const long base = after == samples.end() ? samples.back().*field : (*after).*field;
  return {{"first", samples.front().*field},
          {"after_warmup", base},
          {"last", samples.back().*field},
          {"max", max},
          {"growth_after_warmup", samples.back().*field - base}};
}

nlohmann::json to_json_brief(const Distribution& d) {
  nlohmann::json j = to_json(d);
  j.erase("histogram");
  return j;
}

// Least-squares slope of the windows' p50 latency over their mid times, ns per hour.
double slope_per_hour(const std::vector<const SoakWindow*>& w) {
  double n = 0, st = 0, sy = 0, stt = 0, sty = 0;
  for (const SoakWindow* x : w) {
    const double t = 0.5 * (x->from_s + x->to_s) / 3600.0, y = x->latency_ns.p50_ns;
    n += 1, st += t, sy += y, stt += t * t, sty += t * y;
  }
  const double den = n * stt - st * st;
  return n >= 2 && den > 0 ? (n * sty - st * sy) / den : 0.0;
}

void write_series(const SoakResult& r, const std::string& dir) {
  std::ofstream res(file_in(dir, "soak_resources.csv"));
  res << "t_s,node,rss_kib,fds,threads,log_bytes,load_1min\n";
  for (const auto& n : r.nodes)
    for (std::size_t i = 0; i < n.samples.size(); ++i) {
      const auto& s = n.samples[i];
      res << fmt::format("{},{},{},{},{},{},{}\n", s.t_s, n.node, s.rss_kib, s.fds, s.threads, s.log_bytes,
                         i + 1 < r.load_average.size() ? r.load_average[i + 1] : 0.0);
    }
  std::ofstream win(file_in(dir, "soak_windows.csv"));
  win << "from_s,to_s,latency_count,latency_p50_ns,latency_p99_ns,latency_max_ns,wake_error_p50_ns,"
         "wake_error_p99_ns,wake_error_max_ns,compute_p50_ns,compute_p99_ns\n";
  for (const auto& w : r.windows)
    win << fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", w.from_s, w.to_s, w.latency_ns.count, w.latency_ns.p50_ns,
                       w.latency_ns.p99_ns, w.latency_ns.max_ns, w.wake_error_ns.p50_ns, w.wake_error_ns.p99_ns,
                       w.wake_error_ns.max_ns, w.compute_ns.p50_ns, w.compute_ns.p99_ns);
}

}  // namespace

void SoakOptions::validate() const {
  const auto positive = [](double v, const char* name) {
    if (!std::isfinite(v) || v <= 0)
      throw InputError(fmt::format("soak: {} must be a positive number, not {}", name, v));
  };
  positive(rate_hz, "the rate (--rate)");
  positive(duration_s, "the duration (--duration)");
  positive(sample_every_s, "the sampling interval (--sample-every)");
  positive(window_s, "the window (--window)");
  if (sample_every_s > duration_s)
    throw InputError(
        fmt::format("soak: --sample-every {} s is longer than --duration {} s", sample_every_s, duration_s));
  if (2 * window_s > duration_s)
    throw InputError(
        fmt::format("soak: --window {} s leaves fewer than two windows in --duration {} s (the first is "
                    "the warm-up)",
                    window_s, duration_s));
  if (window_s * rate_hz < 1)
    throw InputError(fmt::format("soak: --window {} s holds no step at {} Hz", window_s, rate_hz));
  if (work_dir.empty() || sdtk.empty() || controller.empty())
    throw InputError("soak: the work folder, the sdtk program and the controller file must be given");
}

void check_step_log(const std::string& path, double rate_hz, double window_s, LogCheck& check,
                    std::vector<SoakWindow>& windows) {
  check.path = path;
  CsvReader records(path);
  std::vector<std::string_view> cells;
  if (!records.next(cells)) throw InputError(fmt::format("{}: empty log", path));
  const std::vector<std::string> header(cells.begin(), cells.end());
  const LogColumns columns = columns_of(path, header);
  WindowAccumulator acc(windows, columns);
  const double per_window = window_s * rate_hz;
  std::vector<double> row(header.size());
  long previous = -1;
  while (records.next(cells)) {
    bool ok = cells.size() == header.size();
    for (std::size_t c = 0; ok && c < cells.size(); ++c) ok = parse_csv_number(cells[c], row[c]);
    if (!ok) {
      ++check.incomplete;
      continue;
    }
    ++check.rows;
    const long counter = std::lround(row[static_cast<std::size_t>(columns.counter)]);
    if (previous >= 0 && counter > previous + 1) check.gaps += counter - previous - 1;
    previous = counter;
    acc.add(static_cast<long>(std::floor(static_cast<double>(counter) / per_window)), row);
  }
  acc.flush();
}

SoakResult run_soak(const SoakOptions& o) {
  o.validate();
  fs::create_directories(o.work_dir);
  SoakResult r;
  r.rate_hz = o.rate_hz;
  r.duration_s = o.duration_s;
  r.window_s = o.window_s;
  const std::string rate = fmt::format("{}", o.rate_hz);
  const std::string plant_log = file_in(o.work_dir, "plant.csv"),
                    controller_log = file_in(o.work_dir, "controller.csv");
  // The controller gets a duration a minute past the plant's, so that its statistics buffers
  // are sized for the flight before it starts (without one it reserves 2^20 steps and grows
  // past them in the loop, docs/testing.md); the plant's end still stops it (SIGINT below).
  std::vector<std::string> ctrl_cmd =
      node_command(o.sdtk, "controller",
                   {"--controller", o.controller, "--rate", rate, "--duration", fmt::format("{}", o.duration_s + 60)},
                   o.domain, controller_log, NodeScheduling{o.fifo_priority, o.cpu});
  std::vector<std::string> plant_cmd = node_command(
      o.sdtk, "plant", {"--rate", rate, "--duration", fmt::format("{}", o.duration_s)}, o.domain, plant_log);
  if (!o.partition.empty())
    for (auto* c : {&ctrl_cmd, &plant_cmd}) c->insert(c->end(), {"--partition", o.partition});
  r.nodes = {{"plant", {}}, {"controller", {}}};
  r.load_average.push_back(load_average_1min());
  ChildProcess ctrl(ctrl_cmd, file_in(o.work_dir, "controller.json"), file_in(o.work_dir, "controller.err"));
  ChildProcess plant(plant_cmd, file_in(o.work_dir, "plant.json"), file_in(o.work_dir, "plant.err"));
  const auto start = std::chrono::steady_clock::now();
  const auto deadline = start + std::chrono::milliseconds(static_cast<long>((o.duration_s * 1.5 + 60) * 1000));
  for (long i = 1; plant.running() && std::chrono::steady_clock::now() < deadline;) {
    const auto next = start + std::chrono::milliseconds(static_cast<long>(i * o.sample_every_s * 1000));
    if (std::chrono::steady_clock::now() < next) {
      std::this_thread::sleep_for(
          std::min<std::chrono::steady_clock::duration>(100ms, next - std::chrono::steady_clock::now()));
      continue;
    }
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const ResourceSample p = sample_process(plant.pid(), t, plant_log),
                         c = sample_process(ctrl.pid(), t, controller_log);
    if (p.rss_kib == 0 || c.rss_kib == 0) break;  // a node is exiting
    r.nodes[0].samples.push_back(p);
    r.nodes[1].samples.push_back(c);
    r.load_average.push_back(load_average_1min());
    if (o.on_sample) o.on_sample(t, p, c, r.load_average.back());
    ++i;
  }
  const int prc = plant.wait(std::chrono::milliseconds(static_cast<long>((o.duration_s * 0.5 + 60) * 1000)));
  ctrl.signal(SIGINT);
  const int crc = ctrl.wait(30s);
  if (prc != 0 || crc != 0)
    throw Error(fmt::format("soak: plant exited with {}, controller with {}: {}{}", prc, crc,
                            read_text_file(file_in(o.work_dir, "plant.err")),
                            read_text_file(file_in(o.work_dir, "controller.err"))));
  r.plant = nlohmann::json::parse(read_text_file(file_in(o.work_dir, "plant.json")));
  r.controller = nlohmann::json::parse(read_text_file(file_in(o.work_dir, "controller.json")));

  const auto count = static_cast<std::size_t>(std::ceil(o.duration_s / o.window_s - 1e-9));
  r.windows.resize(count);
  for (std::size_t w = 0; w < count; ++w) {
    r.windows[w].from_s = static_cast<double>(w) * o.window_s;
    r.windows[w].to_s = std::min(o.duration_s, static_cast<double>(w + 1) * o.window_s);
  }
  check_step_log(plant_log, o.rate_hz, o.window_s, r.plant_log, r.windows);
  check_step_log(controller_log, o.rate_hz, o.window_s, r.controller_log, r.windows);
  r.plant_log.expected = summary_count(r.plant, "samples");
  r.controller_log.expected = summary_count(r.controller, "steps");
  r.controller_log.queue_dropped = summary_count(r.controller, "log_dropped");
  write_series(r, o.work_dir);
  return r;
}

nlohmann::json to_json(const SoakResult& r) {
  nlohmann::json nodes = nlohmann::json::object();
  for (const auto& n : r.nodes) {
    nlohmann::json samples = nlohmann::json::array();
    for (const auto& s : n.samples)
      samples.push_back(
          {{"t_s", s.t_s}, {"rss_kib", s.rss_kib}, {"fds", s.fds}, {"threads", s.threads}, {"log_bytes", s.log_bytes}});
    nodes[n.node] = {{"rss_kib", series(n.samples, &ResourceSample::rss_kib, r.window_s)},
                     {"fds", series(n.samples, &ResourceSample::fds, r.window_s)},
                     {"threads", series(n.samples, &ResourceSample::threads, r.window_s)},
                     {"samples", samples}};
  }
  const auto log = [](const LogCheck& c) {
    return nlohmann::json{{"path", c.path},
                          {"rows", c.rows},
                          {"expected", c.expected},
                          {"lost", c.lost()},
                          {"gaps", c.gaps},
                          {"incomplete", c.incomplete},
                          {"queue_dropped", c.queue_dropped}};
  };
  nlohmann::json windows = nlohmann::json::array();
  std::vector<const SoakWindow*> steady;  // after the warm-up window, with latency samples
  for (std::size_t i = 0; i < r.windows.size(); ++i) {
    const auto& w = r.windows[i];
    windows.push_back({{"from_s", w.from_s},
                       {"to_s", w.to_s},
                       {"latency_ns", to_json_brief(w.latency_ns)},
                       {"wake_error_ns", to_json_brief(w.wake_error_ns)},
                       {"compute_ns", to_json_brief(w.compute_ns)}});
    if (i > 0 && w.latency_ns.count > 0) steady.push_back(&w);
  }
  nlohmann::json drift = {{"latency_p50_ns", 0.0},
                          {"latency_p99_ns", 0.0},
                          {"wake_error_p99_ns", 0.0},
                          {"compute_p50_ns", 0.0},
                          {"latency_p50_ns_per_h", slope_per_hour(steady)}};
  if (steady.size() >= 2) {
    const SoakWindow &a = *steady.front(), &b = *steady.back();
    drift["latency_p50_ns"] = b.latency_ns.p50_ns - a.latency_ns.p50_ns;
    drift["latency_p99_ns"] = b.latency_ns.p99_ns - a.latency_ns.p99_ns;
    drift["wake_error_p99_ns"] = b.wake_error_ns.p99_ns - a.wake_error_ns.p99_ns;
    drift["compute_p50_ns"] = b.compute_ns.p50_ns - a.compute_ns.p50_ns;
  }
  return {{"rate_hz", r.rate_hz},   {"duration_s", r.duration_s},
          {"window_s", r.window_s}, {"load_average", r.load_average},
          {"nodes", nodes},         {"logs", {{"plant", log(r.plant_log)}, {"controller", log(r.controller_log)}}},
          {"windows", windows},     {"drift", drift},
          {"plant", r.plant},       {"controller", r.controller}};
}

}  // namespace sdtk::runtime
