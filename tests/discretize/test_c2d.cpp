// c2d against the reference data, analytic pole maps and the frequency-response identity
// of each method. Tolerances: ZOH matrices 1e-12 absolute (reference JSON), every
// realization-independent invariant 1e-9 relative.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <numbers>

#include "sdtk/discretize/c2d.h"
#include "sdtk/model/qball_x4.h"
#include "support.h"

using namespace sdtk;
using cd = std::complex<double>;

TEST_CASE("ZOH of the X subsystem matches the reference at Ts = 5 ms") {
  const auto ref = test::qball_reference()["zoh_Ts_0.005"];
  const auto d = c2d(qball::x_position(qball::Parameters{}), 0.005, C2dMethod::kZoh);
  CHECK((d.A - test::matrix_from_json(ref["Ad"])).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((d.B - test::matrix_from_json(ref["Bd"])).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(d.Ts == 0.005);
}
