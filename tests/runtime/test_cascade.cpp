// The cascade (attitude and position nodes) and its degradation: the DDS-free policy (delay
// compensation, fallback stages, bumpless take-over, dead reckoning), the flight file, and the
// lockstep nodes against the in-process multi-rate simulation.
#include <catch2/catch.hpp>

#include <filesystem>
#include <random>

#include "node_fixture.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/model/simulate.h"
#include "sdtk/runtime/cascade.h"
#include "sdtk/model/waypoints.h"
#include "sdtk/runtime/plant_policy.h"

using namespace sdtk;
using namespace sdtk::runtime;
using namespace std::chrono_literals;

namespace {

// The demo's flight file (sdtk::lab's cascade design), written once by the CLI for all tests here.
const std::string& flight_path() {
  static const std::string path = [] {
    const std::string dir =
        (std::filesystem::temp_directory_path() / ("sdtk-flight-" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(dir);
    runtime::ChildProcess p(
        {SDTK_CLI, "run", "demo", "--lockstep", "--duration", "0.2", "--domain", "231", "--partition",
         "sdtk-flight-" + std::to_string(getpid()), "--save-flight", dir + "/flight.yaml", "--out-dir", dir},
        dir + "/out.txt", dir + "/err.txt", {"CYCLONEDDS_URI=" + test::loopback_cyclone_config()});
    REQUIRE(p.wait(test::kDemoWait) == 0);
    return dir + "/flight.yaml";
  }();
  return path;
}

// A closed loop of the attitude node and the nonlinear plant, without DDS, with an IMU outage.
double max_tilt_with_imu_outage(const FlightFile& f, double from_s, double for_s) {
  const qball::Parameters p;
  AttitudeLoop loop(f, p);
  const double Ts = 1.0 / f.inner_rate_hz;
  qball::State x = qball::hover(p).first;
  x(2) = 0.05;  // tilted at the start: the loop must be working
  const double sp[3] = {0.0, 0.0, p.hover_command()};
  double tilt = 0;
  for (int k = 0; k < static_cast<int>(2.0 / Ts); ++k) {
    const double t = k * Ts;
    loop.set_setpoint(sp, 3, CommandStatus::kOk, t);
    double imu[kImuChannels];
    for (int i = 0; i < kImuChannels; ++i) imu[i] = x(kImuStates[i]);
    qball::Input u;
    const bool lost = t >= from_s && t < from_s + for_s;
    const CommandStatus s = loop.step(lost ? nullptr : imu, 0, t, u.data());
    if (lost && t > from_s + 0.01) REQUIRE(s == CommandStatus::kImuLost);
    x = qball::advance(p, x, u, Ts);
    if (t > 1.0) tilt = std::max({tilt, std::abs(x(2)), std::abs(x(7))});
  }
  return tilt;
}

}  // namespace

TEST_CASE("degradation: a late sample is propagated exactly through a fully measured linear model") {
  // The X chain sampled at 500 Hz, C = I: y sampled 7 steps ago plus the commands since gives now.
  const StateSpace model = c2d(qball::x_position(qball::Parameters{}), 0.002, C2dMethod::kZoh);
  DelayCompensator c(model, Eigen::MatrixXd(), 20);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
  x << 0.1, -0.2, 0.03, 0.1, 0.001;
  std::vector<Eigen::VectorXd> states{x};
  for (int k = 0; k < 30; ++k) {
    const double u = 0.002 * std::sin(0.3 * k);
    c.advance(&u);
    x = model.A * x + model.B * u;
    states.push_back(x);
  }
  Eigen::VectorXd out(5);
  REQUIRE(c.compensate(states[states.size() - 1 - 7].data(), 7, out.data()));
  CHECK((out - x).norm() < 1e-12 * (1 + x.norm()));
  CHECK_FALSE(c.compensate(x.data(), 21, out.data()));  // older than the history: stale
  // Dead reckoning from there on.
  const double u = 0.001;
  c.advance(&u);
  x = model.A * x + model.B * u;
  REQUIRE(c.predict(out.data()));
  CHECK((out - x).norm() < 1e-12 * (1 + x.norm()));
  CHECK_THROWS_AS(DelayCompensator(qball::x_position(qball::Parameters{}), Eigen::MatrixXd(), 5), InputError);
}

TEST_CASE("degradation: the stages of lost position data and the descent") {
  FallbackSettings f;
  f.hold_s = 0.1;
  f.level_s = 2.0;
  f.descent_rate_m_s = 0.2;
  CHECK(flight_stage(0, f) == CommandStatus::kOk);
  CHECK(flight_stage(0.05, f) == CommandStatus::kHoldSetpoint);
  CHECK(flight_stage(0.5, f) == CommandStatus::kLevel);
  CHECK(flight_stage(2.2, f) == CommandStatus::kDescend);
  CHECK(descent_offset_m(1.0, f) == 0.0);
  CHECK(descent_offset_m(3.1, f) == Approx(-0.2));
  f.watchdog_s = 0;
  CHECK_THROWS_WITH(f.validate(), Catch::Contains("watchdog_s"));
  f.watchdog_s = 0.3;
  f.leveller_s = 0.3;  // the leveller flies between its time and the watchdog's
  CHECK_THROWS_WITH(f.validate(), Catch::Contains("leveller_s") && Catch::Contains("below watchdog_s"));
  f.leveller_s = 0;
  CHECK_THROWS_WITH(f.validate(), Catch::Contains("leveller_s"));
  f.leveller_s = 0.02;
  for (double bad : {-0.1, 5.5, std::nan("")}) {
    f.brake_gain_1_s = bad;
    CHECK_THROWS_WITH(f.validate(), Catch::Contains("brake_gain_1_s"));
  }
  f.brake_gain_1_s = 0;  // levels without braking
  CHECK_NOTHROW(f.validate());
  f.rejoin_s = 0;
  CHECK_THROWS_WITH(f.validate(), Catch::Contains("rejoin_s"));
}

TEST_CASE("degradation: the velocity tracker follows a constant acceleration without lag and averages noise") {
  const double T = 0.01, tau = 0.05;  // the position node's at 100 Hz
  VelocityTracker tracker(T, tau);
  CHECK(tracker.velocity().isZero());
  const Eigen::Vector3d a(2.0, -1.0, 0.5), v0(0.5, 0.0, -0.3);
  for (int k = 0; k <= 300; ++k) {  // 3 s: 60 time constants
    const double t = k * T;
    tracker.update(v0 * t + 0.5 * a * t * t);
  }
  CHECK((tracker.velocity() - (v0 + a * 3.0)).norm() < 1e-6);
  // Coasting carries the velocity on at the tracked acceleration.
  tracker.coast();
  CHECK((tracker.velocity() - (v0 + a * 3.01)).norm() < 1e-6);
  // 1 mm of white position noise at rest: the velocity's spread stays well below what the
  // attitude node's brake would notice (0.05 m/s is 0.008 rad of tilt at 1.5/s).
  VelocityTracker still(T, tau);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-3);
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    still.update(Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    if (k > 100) worst = std::max(worst, still.velocity().cwiseAbs().maxCoeff());
  }
  CHECK(worst < 0.05);
  CHECK_THROWS_AS(VelocityTracker(0.0, 0.1), InputError);
  CHECK_THROWS_AS(VelocityTracker(0.01, std::nan("")), InputError);
}

TEST_CASE("flight file: the demo's loops load back, bad keys and sizes are refused") {
  const FlightFile f = load_flight(flight_path());
  CHECK(f.inner_rate_hz == 500);
  CHECK(f.outer_rate_hz == 100);
  CHECK(f.attitude_controller().inputs() == 8);
  CHECK(f.position_controller().outputs() == 3);
  REQUIRE(f.position_compensation);
  const std::string dir = std::filesystem::path(flight_path()).parent_path().string();
  const std::string text = runtime::read_text_file(flight_path());
  const auto write = [&](const std::string& name, const std::string& body) {
    const std::string p = dir + "/" + name;
    std::ofstream(p) << body;
    return p;
  };
  CHECK_THROWS_WITH(load_flight(write("unknown.yaml", text + "\nspeed: 3\n")), Catch::Contains("unknown key 'speed'"));
  CHECK_THROWS_WITH(load_flight(write("dup.yaml", text + "\ninner_rate_hz: 500\n")),
                    Catch::Contains("duplicate key 'inner_rate_hz'"));
  std::string wrong_rate = text;
  wrong_rate.replace(wrong_rate.find("inner_rate_hz: 500"), 18, "inner_rate_hz: 200");
  CHECK_THROWS_WITH(load_flight(write("rate.yaml", wrong_rate)), Catch::Contains("Ts = 0.002"));
  std::string swapped = text;
  swapped.replace(swapped.find("pitch: pitch.yaml"), 17, "pitch: x.yaml");
  CHECK_THROWS_AS(load_flight(write("swapped.yaml", swapped)), InputError);
  // A loop given as a list: InputError naming the key (it escaped as yaml-cpp's bad
  // conversion; fuzz/corpus/flight/loop_list.yaml replays it through the fuzz harness).
  std::string listed = text;
  listed.replace(listed.find("pitch: pitch.yaml"), 17, "pitch: [pitch.yaml]");
  CHECK_THROWS_WITH(load_flight(write("listed.yaml", listed)),
                    Catch::Contains("'pitch'") && Catch::Contains("not a list"));
}

TEST_CASE(
    "cascade: position data lost: hold, level, descend in order, level hover at the estimate, no jump on return") {
  const FlightFile f = load_flight(flight_path());
  const qball::Parameters p;
  PositionLoop loop(f, p, {{0.0, (Eigen::VectorXd(3) << 0.0, 0.0, 0.0).finished()}});
  double sp[kSetpointChannels], last[3] = {0, 0, 0};
  const double xyz[3] = {0.05, -0.02, 0.0};
  std::vector<CommandStatus> seen;
  for (int k = 0; k < 400; ++k) {  // 4 s at 100 Hz: data for 0.5 s, lost for 3 s, back for 0.5 s
    const double t = k * 0.01;
    const bool lost = t >= 0.5 && t < 3.5;
    const CommandStatus s = loop.step(t, lost ? nullptr : xyz, 0, t, sp);
    if (seen.empty() || seen.back() != s) seen.push_back(s);
    for (double v : sp) REQUIRE(std::isfinite(v));
    if (s == CommandStatus::kHoldSetpoint) CHECK(std::equal(sp, sp + 3, last));
    CHECK(std::abs(sp[0]) <= f.tilt_limit_rad);
    if (t > 3.5 && t < 3.52) CHECK(std::abs(sp[0] - last[0]) < 0.05);  // no jump when the data returns
    std::copy(sp, sp + 3, last);
  }
  CHECK(seen == std::vector<CommandStatus>{CommandStatus::kOk, CommandStatus::kHoldSetpoint, CommandStatus::kLevel,
                                           CommandStatus::kDescend, CommandStatus::kOk});
}

// A position node (re)started with the vehicle 0.4 m from its schedule: the largest change of
// the tilt set-point between two steps in its first second.
double largest_setpoint_step(FlightFile f, double rejoin_s) {
  const qball::Parameters p;
  f.fallback.rejoin_s = rejoin_s;
  PositionLoop loop(f, p, {{0.0, (Eigen::VectorXd(3) << 0.0, 0.0, 0.0).finished()}});
  const double xyz[3] = {-0.4, 0.0, 0.0};
  double sp[kSetpointChannels], last = 0, worst = 0;
  for (int k = 0; k < 100; ++k) {
    loop.step(4.0 + k * 0.01, xyz, 0, 4.0 + k * 0.01, sp);
    if (k == 0) CHECK(sp[0] == Approx(0).margin(1e-9));  // it takes over from level hover
    worst = std::max(worst, std::abs(sp[0] - last));
    last = sp[0];
  }
  return worst;
}

TEST_CASE("cascade: a restarted position node ramps its reference from where the vehicle is") {
  const FlightFile f = load_flight(flight_path());
  CHECK(f.fallback.rejoin_s == 1.0);
  const double ramped = largest_setpoint_step(f, f.fallback.rejoin_s);
  const double stepped = largest_setpoint_step(f, 1e-3);
  INFO("largest tilt set-point step: ramped " << ramped << " rad, without the ramp " << stepped << " rad");
  CHECK(stepped > 0.2);  // the whole error at once: the tilt limit at its second step
  CHECK(ramped < 0.25 * stepped);
}

// The cascade on the nonlinear model without DDS on `schedule`, the position node silent from
// `silent_from_s` (as killed): the attitude node alone for the rest of the 6 s. Returns what the
// vehicle did after the position node fell silent (horizontal and vertical apart).
struct SilentPositionNode {
  double drift_m = 0, final_speed_m_s = 0, peak_tilt_rad = 0, speed_at_silence_m_s = 0, estimate_error_m_s = 0;
  double vertical_drift_m = 0, final_vertical_speed_m_s = 0, vertical_speed_at_silence_m_s = 0;
};
SilentPositionNode fly_with_silent_position_node(FlightFile f, double brake_gain_1_s, double silent_from_s,
                                                 std::vector<Setpoint> schedule) {
  const qball::Parameters p;
  f.fallback.brake_gain_1_s = brake_gain_1_s;
  AttitudeLoop attitude(f, p);
  PositionLoop position(f, p, std::move(schedule));
  const double Ts = 1.0 / f.inner_rate_hz;
  const int ratio = static_cast<int>(std::lround(f.inner_rate_hz / f.outer_rate_hz));
  qball::State x = qball::hover(p).first;
  SilentPositionNode out;
  double X_at_silence = 0, Z_at_silence = 0;
  for (int k = 0; k * Ts < 6.0; ++k) {
    const double t = k * Ts;
    const bool silent = t >= silent_from_s;
    if (k % ratio == 0 && !silent) {
      double xyz[kMocapChannels], sp[kSetpointChannels];
      for (int i = 0; i < kMocapChannels; ++i) xyz[i] = x(kMocapStates[i]);
      attitude.set_setpoint(sp, kSetpointChannels, position.step(t, xyz, 0, t, sp), t);
      X_at_silence = x(0);
      Z_at_silence = x(10);
      out.speed_at_silence_m_s = std::hypot(x(1), x(6));
      out.vertical_speed_at_silence_m_s = std::abs(x(11));
    }
    double imu[kImuChannels];
    for (int i = 0; i < kImuChannels; ++i) imu[i] = x(kImuStates[i]);
    qball::Input u;
    const CommandStatus s = attitude.step(imu, 0, t, u.data());
    REQUIRE(u.allFinite());
    if (silent && t > silent_from_s + f.fallback.hold_s + 2 * Ts) REQUIRE(s == CommandStatus::kNoSetpoint);
    x = qball::advance(p, x, u, Ts);
    if (silent) out.peak_tilt_rad = std::max({out.peak_tilt_rad, std::abs(x(2)), std::abs(x(7))});
  }
  out.drift_m = std::hypot(x(0) - X_at_silence, x(5));
  out.final_speed_m_s = std::hypot(x(1), x(6));
  out.vertical_drift_m = std::abs(x(10) - Z_at_silence);
  out.final_vertical_speed_m_s = std::abs(x(11));
  REQUIRE(attitude.velocity());
  out.estimate_error_m_s = (*attitude.velocity() - Eigen::Vector3d(x(1), x(6), x(11))).norm();
  return out;
}

TEST_CASE(
    "cascade: the position node silent: the attitude node brakes its dead-reckoned velocity instead of coasting") {
  const FlightFile f = load_flight(flight_path());
  CHECK(f.fallback.brake_gain_1_s == 1.5);  // the demo's flight file carries the default
  // At the origin for 2 s, then moving to X = 1 m (the set-point ramped over 1 s), silent near the
  // end of the ramp, at the move's fastest.
  const qball::Parameters p;
  const auto move = position_schedule(p, {{0.0, 0.0}, {1.0, 0.0}}, 2.0, 1.0);
  const SilentPositionNode coast = fly_with_silent_position_node(f, 0.0, 2.8, move);
  const SilentPositionNode braked = fly_with_silent_position_node(f, f.fallback.brake_gain_1_s, 2.8, move);
  INFO("coast: drift " << coast.drift_m << " m, final speed " << coast.final_speed_m_s << " m/s; braked: drift "
                       << braked.drift_m << " m, final speed " << braked.final_speed_m_s << " m/s, peak tilt "
                       << braked.peak_tilt_rad << " rad, estimate error " << braked.estimate_error_m_s << " m/s");
  REQUIRE(coast.speed_at_silence_m_s > 0.3);  // the vehicle was moving when the node fell silent
  CHECK(coast.final_speed_m_s > 0.25);        // levelled alone, it keeps the velocity it had
  CHECK(coast.drift_m > 1.0);
  CHECK(braked.final_speed_m_s < 0.05);  // braked on board to a hover
  CHECK(braked.drift_m < 0.5 * coast.drift_m);
  CHECK(braked.peak_tilt_rad < f.tilt_limit_rad);
  CHECK(braked.estimate_error_m_s < 0.05);  // the dead reckoning on the measured attitude held
  CHECK(braked.vertical_drift_m < 0.05);    // the vertical brake leaves a level flight level
}

TEST_CASE("cascade: the position node silent during a descent: the attitude node brakes the vertical velocity") {
  const FlightFile f = load_flight(flight_path());
  const qball::Parameters p;
  // Hovering at the origin, the altitude set-point steps 1 m down at 1 s; silent at 1.5 s, while
  // the vehicle descends.
  std::vector<Setpoint> descent{{0.0, Eigen::Vector3d(0, 0, 0)}, {1.0, Eigen::Vector3d(0, 0, -1.0)}};
  const SilentPositionNode coast = fly_with_silent_position_node(f, 0.0, 1.5, descent);
  const SilentPositionNode braked = fly_with_silent_position_node(f, f.fallback.brake_gain_1_s, 1.5, descent);
  INFO("coast: vertical drift " << coast.vertical_drift_m << " m, final " << coast.final_vertical_speed_m_s
                                << " m/s; braked: " << braked.vertical_drift_m << " m, "
                                << braked.final_vertical_speed_m_s << " m/s, estimate error "
                                << braked.estimate_error_m_s << " m/s; at the silence "
                                << coast.vertical_speed_at_silence_m_s << " m/s");
  REQUIRE(coast.vertical_speed_at_silence_m_s > 0.2);  // descending when the node fell silent
  CHECK(coast.final_vertical_speed_m_s > 0.5 * coast.vertical_speed_at_silence_m_s);  // the hover command keeps it
  CHECK(braked.final_vertical_speed_m_s < 0.05);  // as the horizontal: what the velocity estimate supports
  CHECK(braked.vertical_drift_m < 0.5 * coast.vertical_drift_m);
  CHECK(braked.estimate_error_m_s < 0.05);
  CHECK(braked.drift_m < 0.05);  // and nothing horizontal from it
}

// The vehicle's own failsafe (plant_policy.h) on the nonlinear model, without DDS: the state a
// stalled attitude node leaves (tilted and turning), flown by the leveller at the inner rate.
TEST_CASE("vehicle leveller: the flight's attitude loop on board levels a vehicle a silent node left tilting") {
  const FlightFile f = load_flight(flight_path());
  const qball::Parameters p;
  const double Ts = 1.0 / f.inner_rate_hz;
  qball::State tilted = qball::hover(p).first;
  tilted(2) = 0.3;   // theta, rad
  tilted(3) = 1.5;   // theta', rad/s
  tilted(7) = -0.2;  // phi
  tilted(8) = -1.0;  // phi'
  tilted(13) = 0.1;  // psi
  const auto tilt = [](const qball::State& x) { return std::max(std::abs(x(2)), std::abs(x(7))); };
  SECTION("the hover trim (no differential thrust) leaves the attitude turning: not a failsafe") {
    qball::State x = tilted;
    for (int k = 0; k < static_cast<int>(0.3 / Ts); ++k) x = qball::advance(p, x, qball::hover(p).second, Ts);
    CHECK(tilt(x) > 0.6);
  }
  VehicleLeveller leveller(f, p);
  CommandIntake intake(qball::hover(p).second, 7, f.fallback.watchdog_s);
  CHECK_FALSE(leveller.command(tilted, 0.0, 0.5 * f.fallback.leveller_s, intake.status()));  // not silent long enough
  qball::State x = tilted;
  double late_tilt = 0, peak_tilt = 0;
  for (int k = 0; k < static_cast<int>(1.5 / Ts); ++k) {
    const auto u = leveller.command(x, k * Ts, f.fallback.leveller_s + (k + 1) * Ts, intake.status());
    REQUIRE(u);
    REQUIRE(u->allFinite());
    intake.take_over(*u);
    CHECK((*u)(2) == Approx(p.hover_command()));  // the hover collective: altitude is the ground's
    x = qball::advance(p, x, intake.input(), Ts);
    peak_tilt = std::max(peak_tilt, tilt(x));
    if (k * Ts > 1.0) late_tilt = std::max(late_tilt, tilt(x));
  }
  CHECK(intake.status() == static_cast<unsigned>(CommandStatus::kVehicleLevel));
  CHECK(leveller.takeovers() == 1);
  CHECK(leveller.steps() == static_cast<long>(1.5 / Ts));
  CHECK(peak_tilt < 0.5);
  CHECK(late_tilt < 0.01);
  CHECK(std::abs(x(3)) < 0.05);
  CHECK(std::abs(x(8)) < 0.05);
  CHECK(std::abs(x(13)) < 0.05);  // yaw held at its level reference too
  // The node's next command replaces the leveller's; the next silence is a new takeover.
  Command c{};
  c.n_inputs = qball::kInputs;
  c.status = static_cast<unsigned>(CommandStatus::kOk);
  for (int i = 0; i < qball::kInputs; ++i) c.u[i] = qball::hover(p).second(i);
  intake.apply(c, 1'000'000'000, std::nan(""), 0);
  CHECK(intake.status() == static_cast<unsigned>(CommandStatus::kOk));
  CHECK(intake.silent_s(1'010'000'000) == Approx(0.01));
  REQUIRE(leveller.command(x, 2.0, 2 * f.fallback.leveller_s, intake.status()));
  CHECK(leveller.takeovers() == 2);
}

// The attitude loop on the nonlinear model without DDS from a tumbling start that saturates the
// motors, on IMU samples `delay` periods old (compensated by their age) or fresh (delay 0).
struct TumbleFlight {
  std::vector<double> theta;
  int saturated_steps = 0;
};
TumbleFlight fly_tumble(const FlightFile& f, int delay) {
  const qball::Parameters p;
  AttitudeLoop loop(f, p);
  const double Ts = 1.0 / f.inner_rate_hz;
  qball::State x = qball::hover(p).first;
  x(3) = 4.0;  // theta', rad/s: the loop's answer saturates the motors for tens of milliseconds
  const double sp[3] = {0.0, 0.0, p.hover_command()};
  std::vector<qball::State> past;
  TumbleFlight out;
  for (int k = 0; k * Ts < 1.0; ++k) {
    past.push_back(x);
    loop.set_setpoint(sp, 3, CommandStatus::kOk, k * Ts);
    const qball::State& seen = past[std::max(0, k - delay)];
    double imu[kImuChannels];
    for (int i = 0; i < kImuChannels; ++i) imu[i] = seen(kImuStates[i]);
    qball::Input u;
    loop.step(imu, std::min(k, delay), k * Ts, u.data());
    bool clipped = false;
    qball::saturate(p, u, &clipped);
    out.saturated_steps += clipped;
    x = qball::advance(p, x, u, Ts);
    out.theta.push_back(x(2));
  }
  return out;
}

TEST_CASE("cascade: the attitude delay compensation propagates what the saturated motors applied") {
  const FlightFile f = load_flight(flight_path());
  REQUIRE(f.attitude_compensation);
  const int delay = 3;  // 6 ms at 500 Hz, within the flight's max_age_s
  REQUIRE(delay <= std::floor(f.fallback.max_age_s * f.inner_rate_hz));
  const TumbleFlight fresh = fly_tumble(f, 0), late = fly_tumble(f, delay);
  double gap = 0, peak = 0;
  for (std::size_t k = 0; k < fresh.theta.size(); ++k) {
    gap = std::max(gap, std::abs(fresh.theta[k] - late.theta[k]));
    peak = std::max(peak, std::abs(fresh.theta[k]));
  }
  INFO("saturated steps " << fresh.saturated_steps << ", peak theta " << peak << " rad, largest gap " << gap << " rad");
  REQUIRE(fresh.saturated_steps > 5);
  // With the applied (saturated) commands the prediction is the fresh measurement to rounding
  // (a pitch-only tumble is linear in the rotor states): the late loop flies the fresh loop's
  // flight (measured 3e-15 rad; propagating the commanded channels instead: see docs/runtime.md).
  CHECK(gap < 1e-9);
}

TEST_CASE("cascade: on-board measurements lost for 0.2 s: the attitude model's prediction keeps the vehicle level") {
  const FlightFile f = load_flight(flight_path());
  CHECK(max_tilt_with_imu_outage(f, 1.2, 0.2) < 0.02);
}

TEST_CASE("cascade: the lockstep nodes equal the in-process multi-rate simulation") {
  test::NodeFixture f(7);
  const FlightFile flight = load_flight(flight_path());
  const qball::Parameters p;
  const double hold = 1.5;
  auto position = f.start(
      "position",
      f.node_command("position", {"--flight", flight_path(), "--lockstep", "--waypoints", "square", "--waypoint-hold",
                                  fmt::format("{}", hold), "--log", f.path("pos.csv"), "--json"}));
  auto attitude = f.start("attitude", f.node_command("attitude", {"--flight", flight_path(), "--lockstep", "--log",
                                                                  f.path("att.csv"), "--json"}));
  auto plant =
      f.start("plant", f.node_command("plant", {"--structure", "cascade", "--lockstep", "--duration",
                                                fmt::format("{}", 5 * hold), "--log", f.path("plant.csv"), "--json"}));
  const int prc = plant->wait(120s), arc = attitude->wait(30s), qrc = position->wait(30s);
  INFO(f.errors("plant") << f.errors("attitude") << f.errors("position"));
  REQUIRE(prc == 0);
  REQUIRE(arc == 0);
  REQUIRE(qrc == 0);
  const CsvTable log = read_csv_table(f.path("plant.csv"));
  const int samples = static_cast<int>(std::lround(5 * hold * flight.inner_rate_hz));
  const auto sim = simulate_cascade(p, flight, position_schedule(p, waypoint_square(), hold, std::min(2.0, hold / 2)),
                                    qball::hover(p).first, samples);
  REQUIRE(log.rows.size() == sim.size());
  const int cx = log.column("X");
  double worst = 0;
  for (std::size_t k = 0; k < sim.size(); ++k)
    for (int i = 0; i < qball::kStates; ++i) worst = std::max(worst, std::abs(log.rows[k][cx + i] - sim[k].y(i)));
  CHECK(worst < 1e-9);
  const auto as = f.summary("attitude"), ps = f.summary("position");
  CHECK(as["steps"] == samples + 1);
  CHECK(ps["steps"] == samples / 5 + 1);
  CHECK(as["status_steps"]["ok"] == samples + 1);
}

// Issue 10's criterion: the real-time cascade reaches each waypoint within 1 cm of the lockstep
// run of the same flight (measured on an idle machine: within 24 um; on one loaded by builds:
// 0.6 mm). `sdtk run demo` at its defaults, the square over 10 s.
TEST_CASE("cascade: real time reaches every waypoint within 1 cm of the lockstep flight") {
  test::NodeFixture f(8);
  const auto fly = [&](bool lockstep) {
    std::vector<std::string> cmd =
        f.node_command("demo", {"--duration", "10", "--json", "--out", f.path(lockstep ? "lockstep" : "realtime")});
    if (lockstep) cmd.push_back("--lockstep");
    auto demo = f.start(lockstep ? "lockstep" : "realtime", cmd);
    INFO(f.errors(lockstep ? "lockstep" : "realtime"));
    REQUIRE(demo->wait(test::kDemoWait) == 0);
    return f.summary(lockstep ? "lockstep" : "realtime");
  };
  const nlohmann::json lockstep = fly(true), realtime = fly(false);
  REQUIRE(lockstep["waypoints"].size() == 5);
  REQUIRE(realtime["waypoints"].size() == 5);
  for (std::size_t i = 0; i < 5; ++i) {
    const auto& l = lockstep["waypoints"][i];
    const auto& r = realtime["waypoints"][i];
    INFO("waypoint " << i << ": lockstep " << l["error_m"] << " m, real time " << r["error_m"] << " m");
    CHECK(l["t_s"] == r["t_s"]);
    CHECK(std::abs(l["error_m"].get<double>() - r["error_m"].get<double>()) < 0.01);
    CHECK(l["error_m"].get<double>() < 0.12);  // the 2 s holds end 5-8 cm off (the ramp takes 1 s)
  }
  CHECK(realtime["plant"]["stop_reason"] == "duration");
}
