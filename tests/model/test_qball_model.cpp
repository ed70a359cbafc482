#include <catch2/catch.hpp>

#include "sdtk/model/error.h"
#include "sdtk/model/qball_model.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/simulate.h"
#include "cli_support.h"  // Scratch
#include "support.h"

using namespace sdtk;

using test::matrix_from_json;

TEST_CASE("X subsystem matches the reference (3.32)") {
  const auto ref = test::qball_reference();
  const auto x = qball::x_position(qball::Parameters{});
  CHECK((x.A - matrix_from_json(ref["A"])).cwiseAbs().maxCoeff() == 0.0);
  CHECK((x.B - matrix_from_json(ref["B"])).cwiseAbs().maxCoeff() == 0.0);
  CHECK(x.C.isIdentity());
}

TEST_CASE("linearizing the nonlinear model at hover gives the decoupled model") {
  const qball::Parameters p;
  const auto [x0, u0] = qball::hover(p, 0.3, -0.2, 1.0);
  CHECK(qball::nonlinear_rhs(p, x0, u0).cwiseAbs().maxCoeff() < 1e-14);
  const auto lin = qball::decoupled(p);
  const double h = 1e-6;
  Eigen::MatrixXd A(15, 15), B(15, 4);
  for (int j = 0; j < 15; ++j) {
    qball::State dx = qball::State::Zero();
    dx(j) = h;
    A.col(j) = (qball::nonlinear_rhs(p, x0 + dx, u0) - qball::nonlinear_rhs(p, x0 - dx, u0)) / (2 * h);
  }
  for (int j = 0; j < 4; ++j) {
    qball::Input du = qball::Input::Zero();
    du(j) = h;
    B.col(j) = (qball::nonlinear_rhs(p, x0, u0 + du) - qball::nonlinear_rhs(p, x0, u0 - du)) / (2 * h);
  }
  CHECK((A - lin.A).cwiseAbs().maxCoeff() < 1e-6);
  CHECK((B - lin.B).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("seed H2 plant has the dimensions of (5.82)") {
  const auto g = qball::h2_seed_plant(qball::Parameters{});
  g.validate();
  CHECK(g.states() == 6);
  CHECK(g.disturbances() == 6);
  CHECK(g.controls() == 1);
  CHECK(g.performance_outputs() == 2);
  CHECK(g.measurements() == 5);
  CHECK((g.D12.transpose() * g.C1).cwiseAbs().maxCoeff() == 0.0);
  CHECK((g.B1 * g.D21.transpose()).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("example model file loads as Table 3.1") {
  const auto p = load_qball_parameters(test::source_path("examples/qball_x4.yaml"));
  const qball::Parameters def;
  CHECK(p.Kf == def.Kf);
  CHECK(p.delta == def.delta);
  CHECK(p.Izz == def.Izz);
}

TEST_CASE("advance integrates the linear subsystem exactly where the model is linear") {
  // Pure altitude motion stays in the linear regime of (3.31): the actuator lag and double
  // integrator have a closed form under a held command.
  const qball::Parameters p;
  auto [x, u] = qball::hover(p);
  const double du = 0.01, T = 0.05;
  u(2) += du;
  const qball::State x1 = qball::advance(p, x, u, T);
  const double d = p.delta, k = 4 * p.Kf / p.m;
  const double v = du * (1 - std::exp(-d * T));  // v_z deviation
  const double zdot = k * du * (T - (1 - std::exp(-d * T)) / d);
  const double z = k * du * (T * T / 2 - T / d + (1 - std::exp(-d * T)) / (d * d));
  CHECK(x1(12) - p.hover_command() == Approx(v).epsilon(1e-8));
  CHECK(x1(11) == Approx(zdot).epsilon(1e-8));
  CHECK(x1(10) == Approx(z).epsilon(1e-8));
  CHECK_THROWS_AS(qball::advance(p, x, u, 0.0), InputError);
}

TEST_CASE("motor mixing: four motor commands and back, pitch on the pair 1-3, roll on 2-4") {
  const qball::Input u(0.01, -0.02, 0.03, 0.004);
  const Eigen::Vector4d m = qball::motor_commands(u);
  CHECK(m(0) - m(2) == Approx(2 * u(0)));                // tau_theta = (f1 - f3) l = 2 Kf l u_theta
  CHECK(m(1) - m(3) == Approx(2 * u(1)));                // tau_phi = (f2 - f4) l
  CHECK(m.sum() == Approx(4 * u(2)));                    // F_z = 4 Kf u_z
  CHECK(m(0) + m(2) - m(1) - m(3) == Approx(4 * u(3)));  // tau_psi = tau1 + tau3 - tau2 - tau4
  CHECK((qball::channel_commands(m) - u).cwiseAbs().maxCoeff() < 1e-15);
}

TEST_CASE("saturation limits each motor to its PWM range and leaves commands inside it alone") {
  const qball::Parameters p;
  const double hover = p.hover_command();
  CHECK(p.pwm_min() == 0.0);
  CHECK(p.pwm_max() == Approx(2 * hover));
  auto [x, u] = qball::hover(p);
  bool clipped = true;
  u(0) = 0.5 * hover;
  CHECK(qball::saturate(p, u, &clipped) == u);
  CHECK_FALSE(clipped);
  // The LQR's first command from X = 0.5 m (0.5 PWM) is far beyond the motors: motor 1 at
  // its maximum, motor 3 at 0, so u_theta = hover and the thrust stays at hover.
  u(0) = 0.5;
  const qball::Input s = qball::saturate(p, u, &clipped);
  CHECK(clipped);
  CHECK(s(0) == Approx(hover));
  CHECK(s(2) == Approx(hover));
  const Eigen::Vector4d m = qball::motor_commands(s);
  CHECK(m.maxCoeff() <= p.pwm_max() * (1 + 1e-15));
  CHECK(m.minCoeff() >= p.pwm_min() - 1e-15);
  // The model applies the saturated command: rhs and the integrator see the same thing.
  CHECK((qball::nonlinear_rhs(p, x, u) - qball::nonlinear_rhs(p, x, s)).cwiseAbs().maxCoeff() == 0.0);
  CHECK((qball::advance(p, x, u, 0.01) - qball::advance(p, x, s, 0.01)).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("the motor range is read from the model file and checked against hover") {
  test::Scratch scratch("sdtk_model_limits_");
  const auto p = load_qball_parameters(scratch.file("m.yaml",
                                                    "parameters: {Kf: 120}\n"
                                                    "actuator_limits: {motor_pwm_min: 0.01, motor_pwm_max: 0.05}\n"));
  CHECK(p.pwm_min() == 0.01);
  CHECK(p.pwm_max() == 0.05);
  const auto m = load_qball_model(scratch.file("m2.yaml",
                                               "parameters: {Kf: 120}\n"
                                               "actuator_limits: {motor_pwm_max: 0.05}\n"));
  CHECK(m.source.at("motor_pwm_max") == "file");
  CHECK(m.source.at("Kf") == "file");
  CHECK(m.source.at("delta") == "Table 3.1 default");
  // The hover command 0.0286 must lie strictly inside the range.
  CHECK_THROWS_AS(
      load_qball_parameters(scratch.file("m3.yaml", "parameters: {}\nactuator_limits: {motor_pwm_max: 0.02}\n")),
      InputError);
  CHECK_THROWS_AS(load_qball_parameters(scratch.file("m4.yaml", "parameters: {}\nactuator_limits: {pwm_max: 0.1}\n")),
                  InputError);
  CHECK_THROWS_AS(load_qball_parameters(scratch.file("m5.yaml", "parameters: {}\nlimits: {}\n")), InputError);
  // save -> load keeps the range.
  qball::Parameters q;
  q.motor_pwm_max = 0.06;
  save_qball_parameters(scratch.path("saved.yaml"), q);
  CHECK(load_qball_parameters(scratch.path("saved.yaml")).pwm_max() == 0.06);
}

TEST_CASE("identified parameters round-trip, and older files' provenance text is read the same way") {
  test::Scratch scratch("sdtk_model_identified_");
  qball::Parameters p;
  p.delta = 17.5;
  save_qball_parameters(scratch.path("id.yaml"), p, {{"logs", "a.csv"}},
                        {{"delta", 17.5, 2.5, "rad/s", false, "relative standard error 0.57", "a.csv (flight)"}});
  const QballModel m = load_qball_model(scratch.path("id.yaml"));
  REQUIRE(m.identified.size() == 1);
  CHECK(m.identified[0].name == "delta");
  CHECK_FALSE(m.identified[0].identifiable);
  CHECK(m.identified[0].logs == "a.csv (flight)");
  // The file identify wrote before the `identified` map existed.
  const QballModel legacy = load_qball_model(
      scratch.file("old.yaml",
                   "model: qball_x4\nparameters: {delta: 17.55}\nprovenance:\n  delta: \"fitted: 17.5518 rad/s, std "
                   "2.47, 95% [-2.03, 37.13]; NOT IDENTIFIABLE: relative standard error 0.569 exceeds 0.255\"\n"
                   "  logs: flight.csv (flight)\n"));
  REQUIRE(legacy.identified.size() == 1);
  CHECK(legacy.identified[0].unit == "rad/s");
  CHECK_FALSE(legacy.identified[0].identifiable);
  CHECK(legacy.identified[0].logs == "flight.csv (flight)");
  // A legacy Kf in specific force per command unit is refused at load.
  CHECK_THROWS_AS(
      load_qball_model(scratch.file("oldkf.yaml",
                                    "parameters: {Kf: 0.000164}\nprovenance:\n  Kf: \"fitted: 0.00016409 m/s^2 per "
                                    "cmd_thrust unit (std 3.26e-06)\"\n")),
      InputError);
}
