#include <catch2/catch.hpp>

#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/simulate.h"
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
