#include "sdtk/runtime/flight_figures.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <limits>

#include "sdtk/model/error.h"
#include "sdtk/model/gnuplot.h"
#include "sdtk/model/io.h"
#include "sdtk/model/waypoints.h"
#include "sdtk/runtime/cascade.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/process.h"

namespace sdtk::runtime {

namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::array<FlightLogKind, 4> kKinds{FlightLogKind::kPlant, FlightLogKind::kController,
                                              FlightLogKind::kAttitude, FlightLogKind::kPosition};

// One colour per series in every flight figure: the vehicle (and the plant node) blue, each
// node its own, set-points black, limits red; the status bands one colour per status.
constexpr const char* kVehicle = "#1f77b4";
constexpr const char* kSetpoint = "#000000";
constexpr const char* kLimit = "#d62728";
constexpr std::array<const char*, 4> kMotorColours{"#1b9e77", "#d95f02", "#7570b3", "#e7298a"};

const char* node_colour(FlightLogKind k) {
  switch (k) {
    case FlightLogKind::kPlant: return kVehicle;
    case FlightLogKind::kController: return "#2ca02c";
    case FlightLogKind::kAttitude: return "#9467bd";
    case FlightLogKind::kPosition: return "#ff7f0e";
  }
  return "#7f7f7f";
}

static_assert(kCommandStatuses == static_cast<int>(BandStatus::kDown), "BandStatus follows CommandStatus");

// Legend order and colours: fresh first, then the milder degradations, the failsafe last.
const std::vector<std::pair<BandStatus, unsigned>>& status_palette() {
  static const std::vector<std::pair<BandStatus, unsigned>> p{
      {BandStatus::kFresh, 0x98df8a},        {BandStatus::kCompensated, 0x17becf},  {BandStatus::kHold, 0xffdd57},
      {BandStatus::kSafe, 0xff9f40},         {BandStatus::kHoldSetpoint, 0xbcbd22}, {BandStatus::kLevel, 0xc5b0d5},
      {BandStatus::kDescend, 0x8c564b},      {BandStatus::kNoSetpoint, 0xf7b6d2},   {BandStatus::kImuLost, 0x7f7f7f},
      {BandStatus::kVehicleLevel, 0x1f3a93}, {BandStatus::kDown, 0x000000},         {BandStatus::kFailsafe, 0xd62728}};
  return p;
}

unsigned status_colour(BandStatus s) {
  for (const auto& [status, c] : status_palette())
    if (status == s) return c;
  return 0xffffff;
}

BandStatus band_status(double code) {
  if (!std::isfinite(code) || code < 0 || code >= kCommandStatuses) return BandStatus::kUnknown;
  return static_cast<BandStatus>(static_cast<int>(code));
}

std::string num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : ""; }

std::ofstream open(const fs::path& path, std::vector<std::string>& files) {
  std::ofstream f(path);
  if (!f) throw InputError(fmt::format("{}: cannot write file", path.string()));
  files.push_back(path.filename().string());
  return f;
}

// The first measured column: finite in the rows of a fresh (or compensated) measurement.
const char* measured_column(FlightLogKind k) {
  return k == FlightLogKind::kAttitude ? "theta" : k == FlightLogKind::kPlant ? "t" : "X";
}

// Plant times of one file's rows (see NodeLog) and the node's period.
std::pair<std::vector<double>, double> plant_times(const CsvTable& t, FlightLogKind kind) {
  const int ct = t.column("t");
  std::vector<double> out(t.rows.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = t.rows[i][ct];
  if (kind == FlightLogKind::kPlant) return {out, out.size() > 1 ? out[1] - out[0] : 0.0};
  const int cm = t.column(measured_column(kind)), cs = t.column("step");
  std::vector<std::size_t> fresh;
  for (std::size_t i = 0; i < t.rows.size(); ++i)
    if (std::isfinite(t.rows[i][cm])) fresh.push_back(i);
  std::vector<double> periods;
  for (std::size_t j = 1; j < fresh.size(); ++j) {
    const auto &a = t.rows[fresh[j - 1]], &b = t.rows[fresh[j]];
    if (b[cs] > a[cs] && b[ct] > a[ct]) periods.push_back((b[ct] - a[ct]) / (b[cs] - a[cs]));
  }
  if (periods.empty()) return {out, 0.0};
  std::nth_element(periods.begin(), periods.begin() + periods.size() / 2, periods.end());
  const double Ts = periods[periods.size() / 2];
  std::size_t anchor = fresh.front();
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (std::isfinite(t.rows[i][cm])) anchor = i;
    else out[i] = t.rows[anchor][ct] + (t.rows[i][cs] - t.rows[anchor][cs]) * Ts;
  }
  return {out, Ts};
}

// The value of `column` at each of `times` (sample and hold) from the first node log that has
// it, in the order plant, controller, attitude, position; empty when none has it.
std::vector<double> series(const FlightLogs& logs, const std::string& column, const std::vector<double>& times) {
  for (FlightLogKind k : kKinds) {
    const NodeLog* n = logs.find(k);
    if (!n) continue;
    const auto& h = n->table.header;
    const auto it = std::find(h.begin(), h.end(), column);
    if (it == h.end()) continue;
    const auto c = static_cast<std::size_t>(it - h.begin());
    std::vector<double> out(times.size(), kNaN);
    for (std::size_t i = 0; i < times.size(); ++i) {
      const auto j = std::upper_bound(n->t_s.begin(), n->t_s.end(), times[i] + 1e-9) - n->t_s.begin();
      if (j > 0) out[i] = n->table.rows[static_cast<std::size_t>(j - 1)][c];
    }
    return out;
  }
  return {};
}

}  // namespace

const char* to_string(BandStatus s) {
  for (const auto& e : kBandOnlyStatusNames)
    if (e.value == s) return e.name;
  return to_string(static_cast<CommandStatus>(static_cast<int>(s)));
}

FlightLogKind flight_log_kind(const CsvTable& table, const std::string& file) {
  if (table.header == plant_log_header()) return FlightLogKind::kPlant;
  if (table.header == controller_log_header()) return FlightLogKind::kController;
  if (table.header == attitude_log_header()) return FlightLogKind::kAttitude;
  if (table.header == position_log_header()) return FlightLogKind::kPosition;
  throw InputError(
      fmt::format("{}: not a node's step log (sdtk run plant|controller|attitude|position --log); columns: {}", file,
                  fmt::join(table.header, ",")));
}

const NodeLog* FlightLogs::find(FlightLogKind kind) const {
  for (const auto& n : nodes)
    if (n.kind == kind) return &n;
  return nullptr;
}

namespace {

void add_log(FlightLogs& logs, const std::string& path) {
  if (!fs::is_regular_file(path)) throw InputError(fmt::format("{}: no such file", path));
  CsvTable table = read_csv_table(path);
  const FlightLogKind kind = flight_log_kind(table, path);
  if (table.rows.empty()) throw InputError(fmt::format("{}: the log has no rows", path));
  for (std::size_t i = 0; i < table.rows.size(); ++i)
    if (table.rows[i].size() != table.header.size())
      throw InputError(fmt::format("{}: line {} has {} cells, the header {}", path, i + 2, table.rows[i].size(),
                                   table.header.size()));
  auto [times, period] = plant_times(table, kind);
  NodeLog* n = const_cast<NodeLog*>(logs.find(kind));
  if (!n) {
    logs.nodes.push_back({kind, {}, CsvTable{table.header, {}}, {}, period});
    n = &logs.nodes.back();
  }
  n->files.push_back(path);
  if (n->period_s <= 0) n->period_s = period;
  // Merge in plant time (a restarted node's log follows its predecessor's).
  std::vector<std::pair<double, std::vector<double>>> rows;
  for (std::size_t i = 0; i < n->t_s.size(); ++i) rows.emplace_back(n->t_s[i], std::move(n->table.rows[i]));
  for (std::size_t i = 0; i < times.size(); ++i) rows.emplace_back(times[i], std::move(table.rows[i]));
  std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  n->t_s.clear();
  n->table.rows.clear();
  for (auto& [t, r] : rows) {
    n->t_s.push_back(t);
    n->table.rows.push_back(std::move(r));
  }
}

}  // namespace

FlightLogs read_flight_logs(const std::vector<std::string>& paths) {
  FlightLogs logs;
  std::vector<std::string> seen;
  for (const auto& path : paths) {
    const std::string canonical = fs::weakly_canonical(path).string();
    if (std::find(seen.begin(), seen.end(), canonical) != seen.end())
      throw InputError(fmt::format("{}: given twice", path));
    seen.push_back(canonical);
    if (fs::path(path).extension() == ".json") {
      if (!fs::is_regular_file(path)) throw InputError(fmt::format("{}: no such file", path));
      if (!logs.plant_summary.is_null()) throw InputError(fmt::format("{}: a second plant summary", path));
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(read_text_file(path));
      } catch (const nlohmann::json::exception& e) {
        throw InputError(fmt::format("{}: not JSON: {}", path, e.what()));
      }
      if (!j.is_object() || !j.contains("stop_reason") || !j.contains("watchdog_at_s"))
        throw InputError(
            fmt::format("{}: not a plant summary (sdtk run plant --json: stop_reason, watchdog_at_s)", path));
      logs.plant_summary = j;
      continue;
    }
    add_log(logs, path);
  }
  if (logs.nodes.empty()) throw InputError("plot-flight: no step log given (only summaries)");
  std::stable_sort(logs.nodes.begin(), logs.nodes.end(),
                   [](const NodeLog& a, const NodeLog& b) { return a.kind < b.kind; });
  return logs;
}

void FlightPictureOptions::validate() const {
  const auto check = [](bool ok, const char* field, double v) {
    if (!ok) throw InputError(fmt::format("flight pictures: {} = {} is out of range", field, v));
  };
  check(std::isfinite(hold_s) && hold_s >= 0, "hold_s", hold_s);
  check(std::isfinite(ramp_s) && ramp_s >= 0, "ramp_s", ramp_s);
  check(std::isfinite(tilt_limit_rad) && tilt_limit_rad > 0 && tilt_limit_rad <= M_PI / 2, "tilt_limit_rad",
        tilt_limit_rad);
  check(std::isfinite(max_age_s) && max_age_s > 0, "max_age_s", max_age_s);
  for (const auto& [x, y] : waypoints)
    if (!std::isfinite(x) || !std::isfinite(y)) throw InputError("flight pictures: a waypoint is not finite");
  parameters.validate();
}

std::vector<WaypointError> waypoint_errors(const CsvTable& plant, const std::vector<std::pair<double, double>>& xy,
                                           double hold_s) {
  const int ct = plant.column("t"), cx = plant.column("X"), cy = plant.column("Y");
  std::vector<WaypointError> out;
  for (std::size_t i = 0; i < xy.size(); ++i) {
    const double end = static_cast<double>(i + 1) * hold_s;
    const std::vector<double>* last = nullptr;
    for (const auto& r : plant.rows)
      if (r[ct] <= end + 1e-9) last = &r;
    if (!last || (*last)[ct] < end - hold_s / 2) continue;  // the flight ended before this waypoint's hold
    out.push_back(
        {xy[i].first, xy[i].second, (*last)[ct], std::hypot((*last)[cx] - xy[i].first, (*last)[cy] - xy[i].second)});
  }
  return out;
}

namespace {

// The time the plant received its last command: the last change of the latency it logs.
double last_command_s(const NodeLog& plant) {
  const int cl = plant.table.column("latency_ns");
  double t = plant.t_s.front();
  for (std::size_t i = 1; i < plant.t_s.size(); ++i) {
    const double a = plant.table.rows[i - 1][cl], b = plant.table.rows[i][cl];
    if (std::isfinite(b) && !(a == b)) t = plant.t_s[i];
  }
  return t;
}

void node_runs(const NodeLog& n, double end_s, std::vector<StatusRun>& runs) {
  const int cs = n.table.column("status");
  const double gap = 5 * std::max(n.period_s, 1e-6);
  for (std::size_t i = 0; i < n.t_s.size(); ++i) {
    const BandStatus s = band_status(n.table.rows[i][cs]);
    const double t = n.t_s[i];
    const double next = i + 1 < n.t_s.size() ? n.t_s[i + 1] : std::max(end_s, t + n.period_s);
    const double to = next - t > gap ? t + n.period_s : next;
    if (!runs.empty() && runs.back().node == n.kind && runs.back().status == s && std::abs(runs.back().to_s - t) < 1e-9)
      runs.back().to_s = to;
    else runs.push_back({n.kind, t, to, s});
    if (next - t > gap) runs.push_back({n.kind, to, next, BandStatus::kDown});
  }
}

}  // namespace

std::vector<StatusRun> status_runs(const FlightLogs& logs) {
  const NodeLog* plant = logs.find(FlightLogKind::kPlant);
  double end_s = 0;  // the plant's last sample, else the last row of any log
  for (const auto& n : logs.nodes) end_s = std::max(end_s, n.t_s.back());
  if (plant) end_s = plant->t_s.back();
  std::vector<StatusRun> runs;
  for (const auto& n : logs.nodes) node_runs(n, end_s, runs);
  const auto& ps = logs.plant_summary;
  if (plant && ps.is_object() && ps.value("stop_reason", "") == enum_name(kStopReasonNames, StopReason::kWatchdog)) {
    const double at = ps.value("watchdog_at_s", plant->t_s.back());
    runs.push_back({FlightLogKind::kPlant, std::min(last_command_s(*plant), at), std::max(at, plant->t_s.back()),
                    BandStatus::kFailsafe});
  }
  return runs;
}

namespace {

// What the figures need, gathered once: the time base (the plant's samples, else the richest
// node log's) and each drawn series at those times (empty: no log has it).
struct FlightData {
  std::vector<double> t;
  std::map<std::string, std::vector<double>> v;
  std::vector<StatusRun> runs;
  std::vector<FlightLogKind> band_rows;  // the nodes in the band panel, bottom up
  std::vector<WaypointError> errors;
  std::vector<std::pair<double, double>> xy;
  double t_end = 0, hold_s = 0, max_age_ms = 0;
  std::string setpoint_source;
};

const std::vector<double>& get(const FlightData& d, const std::string& name) { return d.v.at(name); }
bool has(const FlightData& d, const std::string& name) { return !d.v.at(name).empty(); }

// X, Y, Z, psi set-points of the waypoint schedule (the demo's) at the times of `d`.
void schedule_setpoints(const FlightPictureOptions& o, FlightData& d) {
  const auto schedule = waypoint_schedule(o.parameters, d.xy, d.hold_s, std::min(o.ramp_s, d.hold_s / 2));
  for (const auto& [name, index] : {std::pair{"X_ref", 0}, {"Y_ref", 5}, {"Z_ref", 10}, {"psi_ref", 13}}) {
    if (name != std::string("psi_ref") && has(d, name)) continue;
    auto& out = d.v[name];
    out.assign(d.t.size(), kNaN);
    for (std::size_t i = 0; i < d.t.size(); ++i)
      if (const Setpoint* s = setpoint_at(schedule, d.t[i])) out[i] = s->setpoint(index);
  }
}

FlightData gather(const FlightLogs& logs, const FlightPictureOptions& o, std::vector<std::string>& missing) {
  FlightData d;
  const NodeLog* base = logs.find(FlightLogKind::kPlant);
  for (FlightLogKind k : {FlightLogKind::kPosition, FlightLogKind::kController, FlightLogKind::kAttitude})
    if (!base) base = logs.find(k);
  for (double t : base->t_s)
    if (t >= 0) d.t.push_back(t);
  if (d.t.empty()) throw InputError(fmt::format("{}: no row at a plant time >= 0", base->files.front()));
  d.t_end = d.t.back();
  d.xy = o.waypoints.empty() ? waypoint_square() : o.waypoints;
  d.hold_s = o.hold_s > 0 ? o.hold_s : d.t_end / static_cast<double>(d.xy.size());
  for (const char* c : {"X", "Y", "Z", "psi", "theta", "phi", "X_ref", "Y_ref", "Z_ref", "theta_ref", "phi_ref",
                        "u_theta", "u_phi", "u_z", "u_psi"})
    d.v[c] = series(logs, c, d.t);
  d.setpoint_source = has(d, "X_ref") ? "the position node's log" : "the waypoint schedule (no position log: assumed)";
  if (d.hold_s > 0) schedule_setpoints(o, d);
  if (const NodeLog* plant = logs.find(FlightLogKind::kPlant)) d.errors = waypoint_errors(plant->table, d.xy, d.hold_s);
  else missing.push_back("waypoint errors and the applied commands: no plant log (the vehicle's own record)");
  if (!has(d, "X")) missing.push_back("X, Y, Z: no plant, controller or position log");
  if (!has(d, "theta")) missing.push_back("pitch and roll: no plant, controller or attitude log");
  if (!has(d, "u_theta")) missing.push_back("motor commands: no plant, controller or attitude log");
  if (!has(d, "theta_ref") && !logs.find(FlightLogKind::kController))  // a full-state controller has none
    missing.push_back("pitch and roll set-points: no attitude or position log");
  if (!logs.find(FlightLogKind::kPlant)) missing.push_back("status of the applied command: no plant log");
  else if (logs.plant_summary.is_null())
    missing.push_back("the plant's stop reason and watchdog failsafe: no plant summary (.json) given");
  d.runs = status_runs(logs);
  for (FlightLogKind k :
       {FlightLogKind::kPosition, FlightLogKind::kController, FlightLogKind::kAttitude, FlightLogKind::kPlant})
    if (logs.find(k)) d.band_rows.push_back(k);
  d.max_age_ms = 1e3 * o.max_age_s;
  return d;
}

// The bottom two panels of every time figure: measurement age and status bands. Returns the
// gnuplot commands; the data are flight_age.csv and flight_status.csv.
std::string age_and_status_panels(const FlightData& d, const FlightLogs& logs) {
  std::vector<std::string> ages;
  for (FlightLogKind k : {FlightLogKind::kController, FlightLogKind::kAttitude, FlightLogKind::kPosition})
    if (logs.find(k))
      ages.push_back(
          fmt::format("'flight_age.csv' using 2:(strcol(1) eq '{0}' ? ($3 < 0.01 ? 0.01 : $3) : NaN) with "
                      "points pt 7 ps 0.4 lc rgb '{1}' title '{0} node'",
                      to_string(k), node_colour(k)));
  ages.push_back(
      fmt::format("{:g} with lines dt 2 lw 2 lc rgb '{}' title 'stale beyond (max age)'", d.max_age_ms, kLimit));
  std::string s = fmt::format(
      "set ylabel 'measurement age [ms]'\nset logscale y\nset yrange [0.005:{:g}]\nset format y '%g'\n"
      "set title 'measurement age at each node (0 drawn at 0.01 ms)' offset 0,-0.6\nplot {}\nunset logscale y\n",
      2.5 * d.max_age_ms, fmt::join(ages, ", \\\n  "));
  std::vector<std::string> tics;
  for (std::size_t i = 0; i < d.band_rows.size(); ++i)
    tics.push_back(fmt::format("'{}' {}", to_string(d.band_rows[i]), i));
  std::vector<std::string> legend;
  for (const auto& entry : status_palette()) {  // not a binding: clang 14 cannot capture one
    const auto status = entry.first;
    if (std::any_of(d.runs.begin(), d.runs.end(), [&](const StatusRun& r) { return r.status == status; }))
      legend.push_back(
          fmt::format("NaN with boxes fs solid 1.0 lc rgb '#{:06x}' title '{}'", entry.second, to_string(status)));
  }
  s += fmt::format(
      "set ylabel 'status'\nset yrange [-0.6:{}]\nset ytics ({})\nset format x '%g'\nset xlabel 'plant time [s]'\n"
      "set title 'status of each node''s output (bands)' offset 0,-0.6\n"
      "plot 'flight_status.csv' using (($3+$4)/2):2:(($4-$3)/2):(0.4):6 with boxxyerror fs solid 1.0 noborder lc rgb "
      "variable notitle, \\\n  {}\n",
      d.band_rows.size() - 0.4, fmt::join(tics, ", "), fmt::join(legend, ", \\\n  "));
  return s + "set ytics autofreq\nset yrange [*:*]\nunset xlabel\n";
}

// The start of a time figure of `panels` trace panels above the age and status panels.
std::string time_figure_head(const FlightData& d, const std::string& png, int panels, const std::string& title) {
  const double height = 260.0 * panels + 2 * 230 + 140;
  return fmt::format(
      "set terminal pngcairo size 1200,{} font 'Sans,11'\nset output '{}'\nset xrange [0:{:g}]\n"
      "set multiplot layout {},1 margins 0.08,0.78,{:.4f},{:.4f} spacing 0,{:.4f} title {} noenhanced\n"
      "set format x ''\n",
      height, png, d.t_end, panels + 2, 60 / height, 1 - 70 / height, 40 / height, gnuplot_text(title));
}

// A y range of at least `span` about the data: numerical noise (1e-8 rad of yaw) is not drawn as a signal.
std::string min_span_range(const FlightData& d, const std::vector<std::string>& names, double span) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& n : names)
    if (has(d, n))
      for (double v : get(d, n))
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  if (!(hi - lo < span)) return "set yrange [*:*]\n";
  const double mid = std::isfinite(lo) ? (lo + hi) / 2 : 0.0;
  return fmt::format("set yrange [{:.9g}:{:.9g}]\n", mid - span / 2, mid + span / 2);
}

std::string trace_panel(const std::string& file, int column, int ref_column, const std::string& label,
                        const std::string& what, const std::string& extra = "") {
  std::string plot =
      fmt::format("'{}' using 1:{} with lines lw 2 lc rgb '{}' title '{}'", file, column, kVehicle, what);
  if (ref_column > 0)
    plot += fmt::format(", '' using 1:{} with lines dt 2 lw 2 lc rgb '{}' title 'set-point'", ref_column, kSetpoint);
  return fmt::format("set ylabel '{}'\nset title ''\nplot {}{}\n", label, plot, extra);
}

void write_age_status_csv(const FlightData& d, const FlightLogs& logs, const fs::path& dir,
                          std::vector<std::string>& files) {
  auto age = open(dir / "flight_age.csv", files);
  age << "node,t_s,age_ms\n";
  for (const auto& n : logs.nodes) {
    if (n.kind == FlightLogKind::kPlant) continue;
    const int ca = n.table.column("age_ns");
    for (std::size_t i = 0; i < n.t_s.size(); ++i)
      if (std::isfinite(n.table.rows[i][ca]))
        age << fmt::format("{},{:.9g},{:.6g}\n", to_string(n.kind), n.t_s[i], 1e-6 * n.table.rows[i][ca]);
  }
  auto status = open(dir / "flight_status.csv", files);
  status << "node,row,from_s,to_s,status,colour\n";
  for (const auto& r : d.runs) {
    const auto row = std::find(d.band_rows.begin(), d.band_rows.end(), r.node) - d.band_rows.begin();
    status << fmt::format("{},{},{:.9g},{:.9g},{},{}\n", to_string(r.node), row, r.from_s, r.to_s, to_string(r.status),
                          status_colour(r.status));
  }
}

// Writes `columns` (names in d.v, or "t") as one CSV with the header `header`.
void write_columns(const FlightData& d, const fs::path& path, const std::vector<std::string>& columns,
                   const std::string& header, std::vector<std::string>& files) {
  auto out = open(path, files);
  out << header << "\n";
  for (std::size_t i = 0; i < d.t.size(); ++i) {
    std::vector<std::string> cells;
    for (const auto& c : columns) cells.push_back(c == "t" ? num(d.t[i]) : has(d, c) ? num(get(d, c)[i]) : "");
    out << fmt::format("{}\n", fmt::join(cells, ","));
  }
}

std::string path_figure(const FlightData& d, const fs::path& dir, const std::string& title,
                        std::vector<std::string>& files) {
  write_columns(d, dir / "flight_path.csv", {"t", "X", "Y", "X_ref", "Y_ref"}, "t_s,X_m,Y_m,X_ref_m,Y_ref_m", files);
  auto wp = open(dir / "flight_waypoints.csv", files);
  wp << "waypoint,X_m,Y_m,t_s,error_m\n";
  for (std::size_t i = 0; i < d.xy.size(); ++i) {
    const auto e = std::find_if(d.errors.begin(), d.errors.end(), [&](const WaypointError& w) {
      return w.X_m == d.xy[i].first && w.Y_m == d.xy[i].second;
    });
    wp << fmt::format("{},{:.9g},{:.9g},{},{}\n", i + 1, d.xy[i].first, d.xy[i].second,
                      e != d.errors.end() ? num(e->t_s) : "", e != d.errors.end() ? num(e->error_m) : "");
  }
  return fmt::format(
      "set terminal pngcairo size 1000,900 font 'Sans,11'\nset output 'flight_path.png'\nset size ratio -1\n"
      "set title {} noenhanced\n"
      "set xlabel 'X [m]'\nset ylabel 'Y [m]'\nset key outside below horizontal\nset offsets 0.08,0.08,0.08,0.08\n"
      "plot 'flight_path.csv' using 2:3 with lines lw 2 lc rgb '{}' title 'flown (X, Y)', \\\n"
      "  '' using 4:5 with lines dt 2 lw 2 lc rgb '{}' title 'set-point', \\\n"
      "  'flight_waypoints.csv' using 2:3 with points pt 7 ps 1.5 lc rgb '{}' title 'waypoint', \\\n"
      "  '' using 2:3:5 with circles lw 2 lc rgb '{}' title 'error circle', \\\n"
      "  '' using 2:3:(sprintf('%d: %.1f cm', $1, 100*$5)) with labels offset 2.5,1.2 notitle\n"
      "set size noratio\nset offsets 0,0,0,0\nset key outside right top vertical\nunset xlabel\n",
      gnuplot_text(title + "\nXY path (circles: each waypoint's error at the end of its hold)"), kVehicle, kSetpoint,
      kSetpoint, kLimit);
}

std::string position_figure(const FlightData& d, const FlightLogs& logs, const fs::path& dir, const std::string& title,
                            std::vector<std::string>& files) {
  write_columns(d, dir / "flight_position.csv", {"t", "X", "Y", "Z", "psi", "X_ref", "Y_ref", "Z_ref", "psi_ref"},
                "t_s,X_m,Y_m,Z_m,psi_rad,X_ref_m,Y_ref_m,Z_ref_m,psi_ref_rad", files);
  std::string s = time_figure_head(d, "flight_position.png", 4,
                                   title + "\nposition and yaw against their set-points (" + d.setpoint_source + ")");
  const std::string f = "flight_position.csv";
  s += trace_panel(f, 2, 6, "X [m]", "X");
  s += trace_panel(f, 3, 7, "Y [m]", "Y");
  s += min_span_range(d, {"Z", "Z_ref"}, 0.05) + trace_panel(f, 4, 8, "Z [m]", "Z");
  s += min_span_range(d, {"psi", "psi_ref"}, 0.1) + trace_panel(f, 5, 9, "yaw psi [rad]", "yaw") + "set yrange [*:*]\n";
  return s + age_and_status_panels(d, logs) + "unset multiplot\n";
}

std::string attitude_figure(const FlightData& d, const FlightLogs& logs, const FlightPictureOptions& o,
                            const fs::path& dir, const std::string& title, std::vector<std::string>& files) {
  write_columns(d, dir / "flight_attitude.csv", {"t", "theta", "phi", "theta_ref", "phi_ref"},
                "t_s,theta_rad,phi_rad,theta_ref_rad,phi_ref_rad", files);
  std::string s = time_figure_head(
      d, "flight_attitude.png", 2,
      fmt::format("{}\npitch and roll against their set-points; tilt limit +-{:.3g} rad (the plant's envelope: +-pi/2)",
                  title, o.tilt_limit_rad));
  const std::string limits = fmt::format(
      ", {0:g} with lines dt 4 lw 2 lc rgb '{1}' title 'tilt limit', -{0:g} with "
      "lines dt 4 lw 2 lc rgb '{1}' notitle",
      o.tilt_limit_rad, kLimit);
  s += trace_panel("flight_attitude.csv", 2, 4, "pitch theta [rad]", "pitch", limits);
  s += trace_panel("flight_attitude.csv", 3, 5, "roll phi [rad]", "roll", limits);
  return s + age_and_status_panels(d, logs) + "unset multiplot\n";
}

std::string motors_figure(const FlightData& d, const FlightLogs& logs, const FlightPictureOptions& o,
                          const fs::path& dir, const std::string& title, std::vector<std::string>& files) {
  double lo = INFINITY, hi = -INFINITY;
  {
    auto out = open(dir / "flight_motors.csv", files);
    out << "t_s,motor1_pwm,motor2_pwm,motor3_pwm,motor4_pwm\n";
    for (std::size_t i = 0; i < d.t.size(); ++i) {
      qball::Input u;
      u << get(d, "u_theta")[i], get(d, "u_phi")[i], get(d, "u_z")[i], get(d, "u_psi")[i];
      const Eigen::Vector4d m = qball::motor_commands(u);
      if (m.allFinite()) lo = std::min(lo, m.minCoeff()), hi = std::max(hi, m.maxCoeff());
      out << fmt::format("{:.9g},{},{},{},{}\n", d.t[i], num(m(0)), num(m(1)), num(m(2)), num(m(3)));
    }
  }
  // The axis shows the motors' range with a margin: commands far beyond it (the vehicle applies
  // them saturated) would flatten what the motors do; their extremes are in the title.
  const double range = o.parameters.pwm_max() - o.parameters.pwm_min();
  const double y0 = o.parameters.pwm_min() - 0.5 * range, y1 = o.parameters.pwm_max() + 0.5 * range;
  const bool beyond = lo < y0 || hi > y1;
  const char* source = logs.find(FlightLogKind::kPlant) ? "as the plant received them" : "as the node commanded them";
  std::string s = time_figure_head(
      d, "flight_motors.png", 1,
      fmt::format("{}\nmotor PWM commands ({}); actuator limits [{:.4g}, {:.4g}], hover {:.4g}{}", title, source,
                  o.parameters.pwm_min(), o.parameters.pwm_max(), o.parameters.hover_command(),
                  beyond ? fmt::format("\ncommands from {:.4g} to {:.4g} (beyond the axis: saturated)", lo, hi) : ""));
  if (beyond) s += fmt::format("set yrange [{:.6g}:{:.6g}]\n", y0, y1);
  std::vector<std::string> plots;
  for (int m = 0; m < 4; ++m)
    plots.push_back(fmt::format("'flight_motors.csv' using 1:{} with lines lw 1 lc rgb '{}' title 'motor {}'", m + 2,
                                kMotorColours[m], m + 1));
  plots.push_back(
      fmt::format("{:g} with lines dt 4 lw 2 lc rgb '{}' title 'actuator limits'", o.parameters.pwm_max(), kLimit));
  plots.push_back(fmt::format("{:g} with lines dt 4 lw 2 lc rgb '{}' notitle", o.parameters.pwm_min(), kLimit));
  s += fmt::format("set ylabel 'PWM command [PWM units]'\nset title ''\nplot {}\nset yrange [*:*]\n",
                   fmt::join(plots, ", \\\n  "));
  return s + age_and_status_panels(d, logs) + "unset multiplot\n";
}

double max_tilt(const FlightData& d) {
  double m = 0;
  for (const char* c : {"theta", "phi"})
    if (has(d, c))
      for (double v : get(d, c))
        if (std::isfinite(v)) m = std::max(m, std::abs(v));
  return m;
}

void write_flight_report(const FlightData& d, const FlightLogs& logs, const FlightPictures& p,
                         const FlightPictureOptions& o, const fs::path& dir, std::vector<std::string>& files) {
  auto out = open(dir / "report.md", files);
  out << fmt::format("# {}\n\nLogs:", o.title.empty() ? "Flight" : o.title);
  for (const auto& n : logs.nodes) out << fmt::format(" {} ({})", to_string(n.kind), fmt::join(n.files, ", "));
  out << fmt::format(". Flight {:.3f} s of plant time; set-points from {}.\n\n", d.t_end, d.setpoint_source);
  if (!p.missing.empty()) out << fmt::format("Not drawn (missing logs):\n\n- {}\n\n", fmt::join(p.missing, "\n- "));
  const auto& ps = logs.plant_summary;
  if (ps.is_object())
    out << fmt::format("The plant stopped by **{}**{}.\n\n", ps["stop_reason"].get<std::string>(),
                       ps["watchdog_at_s"].get<double>() >= 0
                           ? fmt::format(" (its command watchdog at t = {:.3f} s)", ps["watchdog_at_s"].get<double>())
                           : "");
  out << fmt::format("Largest tilt: {:.4f} rad (tilt limit drawn: {:.3g} rad).\n\n", p.max_tilt_rad, o.tilt_limit_rad);
  if (!p.waypoints.empty()) {
    out << fmt::format("| waypoint | X [m] | Y [m] | t [s] | error [m] |\n|---|---|---|---|---|\n");
    for (std::size_t i = 0; i < p.waypoints.size(); ++i)
      out << fmt::format("| {} | {:+.3f} | {:+.3f} | {:.3f} | {:.4f} |\n", i + 1, p.waypoints[i].X_m,
                         p.waypoints[i].Y_m, p.waypoints[i].t_s, p.waypoints[i].error_m);
    out << fmt::format("\n(the error at the end of each waypoint's hold of {:.3f} s)\n\n", d.hold_s);
  }
  out << "Time in each status [s] (plant time; `down`: the node logged nothing, `failsafe`: the plant's watchdog):\n\n"
         "| node | status | time [s] |\n|---|---|---|\n";
  std::map<std::pair<FlightLogKind, BandStatus>, double> times;
  for (const auto& r : d.runs)
    times[{r.node, r.status}] += std::max(0.0, std::min(r.to_s, d.t_end) - std::max(r.from_s, 0.0));
  for (const auto& [key, s] : times)
    if (s >= 0.0005) out << fmt::format("| {} | {} | {:.3f} |\n", to_string(key.first), to_string(key.second), s);
  out << "\n";
  for (const auto& png : {"flight_path", "flight_position", "flight_attitude", "flight_motors"})
    if (std::find(files.begin(), files.end(), std::string(png) + ".csv") != files.end())
      out << fmt::format("![{0}]({0}.png)\n\nData: {0}.csv.\n\n", png);
  out << "Under every time figure: flight_age.csv (measurement age) and flight_status.csv (status bands).\n";
}

}  // namespace

FlightPictures write_flight_pictures(const FlightLogs& logs, const FlightPictureOptions& o, const std::string& folder) {
  o.validate();
  if (logs.nodes.empty()) throw InputError("flight pictures: no log");
  const fs::path dir(folder);
  FlightPictures p;
  const FlightData d = gather(logs, o, p.missing);
  p.waypoints = d.errors;
  p.max_tilt_rad = max_tilt(d);
  const std::string title = o.title.empty() ? "Flight" : o.title;
  write_age_status_csv(d, logs, dir, p.files);
  std::string script = "set grid\nset key outside right top\nset datafile separator ','\nset datafile columnheaders\n";
  if (has(d, "X")) script += path_figure(d, dir, title, p.files) + position_figure(d, logs, dir, title, p.files);
  if (has(d, "theta")) script += attitude_figure(d, logs, o, dir, title, p.files);
  if (has(d, "u_theta")) script += motors_figure(d, logs, o, dir, title, p.files);
  {
    auto out = open(dir / "flight_figures.gp", p.files);
    out << script;
  }
  run_gnuplot(folder, "flight_figures.gp", "flight_gnuplot.log");
  for (const char* png : {"flight_path", "flight_position", "flight_attitude", "flight_motors"})
    if (std::find(p.files.begin(), p.files.end(), std::string(png) + ".csv") != p.files.end())
      p.files.push_back(std::string(png) + ".png");
  write_flight_report(d, logs, p, o, dir, p.files);
  return p;
}

}  // namespace sdtk::runtime
