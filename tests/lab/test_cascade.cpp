#include <catch2/catch.hpp>

#include "sdtk/discretize/sampled_data.h"
#include "sdtk/lab/cascade.h"
#include "sdtk/model/error.h"

using namespace sdtk;
using namespace sdtk::lab;

namespace {
const CascadeDesign& default_design() {
  static const CascadeDesign d = design_cascade(qball::Parameters{});
  return d;
}
}  // namespace

TEST_CASE("cascade: every loop is discrete at its own rate and stable on its continuous loop plant", "[lab]") {
  const CascadeDesign& d = default_design();
  REQUIRE(d.loops.size() == 6);
  for (const LoopDesign& l : d.loops) {
    INFO(to_string(l.loop) << " " << to_string(l.method) << ": " << l.reason);
    const double rate = is_inner(l.loop) ? 500.0 : 100.0;
    CHECK(l.Ts_s == Approx(1.0 / rate));
    CHECK(l.discrete.Ts == Approx(1.0 / rate));
    CHECK(l.method != CompareMethod::kContinuous);
    CHECK(l.spectral_radius < 1.0);
    CHECK(l.spectral_radius == Approx(spectral_radius(sample_loop(l.plant, l.discrete, false))));
    CHECK(l.discrete.inputs() == static_cast<int>(l.measured_states.size()));
    CHECK(l.discrete.outputs() == 1);
  }
}

TEST_CASE("cascade: node controllers and signal conventions", "[lab]") {
  const CascadeDesign& d = default_design();
  const StateSpace a = d.attitude_controller(), p = d.position_controller();
  CHECK(a.inputs() == 8);
  CHECK(a.outputs() == 3);
  CHECK(a.Ts == Approx(0.002));
  CHECK(p.inputs() == 3);
  CHECK(p.outputs() == 3);
  CHECK(p.Ts == Approx(0.01));
  CHECK(d.loop(CascadeLoop::kX).measured_states == std::vector<int>{0});
  CHECK(d.loop(CascadeLoop::kRoll).measured_states == std::vector<int>{7, 8, 9});
  // X'' = g theta: a vehicle at X > 0 of its set-point is sent back by a negative theta_ref,
  // Y'' = -g phi: at Y > 0 by a positive phi_ref (DC gain of the continuous outer controllers).
  const auto dc = [](const StateSpace& k) {
    if (k.states() == 0) return k.D(0, 0);
    return (k.D - k.C * k.A.partialPivLu().solve(k.B))(0, 0);
  };
  CHECK(dc(d.loop(CascadeLoop::kX).controller) < 0);
  CHECK(dc(d.loop(CascadeLoop::kY).controller) > 0);
  CHECK(dc(d.loop(CascadeLoop::kAltitude).controller) < 0);
}

TEST_CASE("cascade: LQR inner loops and option checks", "[lab]") {
  CascadeOptions o;
  o.inner_design = InnerDesign::kLqr;
  const CascadeDesign d = design_cascade(qball::Parameters{}, o);
  CHECK(d.loop(CascadeLoop::kPitch).discrete.states() == 0);
  for (const LoopDesign& l : d.loops) CHECK(l.spectral_radius < 1.0);
  o.outer_rate_hz = 1000;
  CHECK_THROWS_AS(design_cascade(qball::Parameters{}, o), InputError);
  o = {};
  o.position_noise = -1;
  CHECK_THROWS_WITH(design_cascade(qball::Parameters{}, o), Catch::Contains("position_noise"));
  CHECK_THROWS_AS(parse_inner_design("pid"), InputError);
}
