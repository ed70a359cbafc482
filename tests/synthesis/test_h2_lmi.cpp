// The LMI route (thesis 5.4, CSDP) against the Riccati route, and its failure paths.
#include <catch2/catch.hpp>

#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/h2_lmi.h"

using namespace sdtk;

TEST_CASE("LMI gamma equals the Riccati gamma on the seed plant (1e-4 relative)") {
  const GeneralizedPlant p = qball::h2_seed_plant(qball::Parameters{});
  const H2Design ric = h2_synthesis(p);
  const H2LmiDesign lmi = h2_lmi(p);
  INFO("Riccati gamma " << ric.gamma << ", LMI gamma " << lmi.gamma << ", LMI bound " << lmi.bound << ", CSDP status "
                        << lmi.csdp_status);
  CHECK(std::abs(lmi.gamma - ric.gamma) / ric.gamma < 1e-4);
  // The Riccati optimum bounds every stabilizing controller from below. The recovered
  // realization is ill-conditioned (I - P_L Q_L is nearly singular at the optimum), so its
  // Gramian gamma is only good to ~1e-7; sqrt(trace W_L) is the LMI's bound from above, up to
  // CSDP's feasibility tolerance.
  CHECK(lmi.gamma >= ric.gamma * (1 - 1e-6));
  CHECK(std::abs(lmi.bound - lmi.gamma) / lmi.gamma < 1e-3);
  CHECK(lmi.closed_loop_eigenvalues.real().maxCoeff() < 0.0);
  CHECK(lmi.controller.D.isZero(0.0));
}

TEST_CASE("LMI route refuses what it cannot solve") {
  GeneralizedPlant p = qball::h2_seed_plant(qball::Parameters{});
  SECTION("discrete plant") {
    p.Ts = 0.01;
    CHECK_THROWS_AS(h2_lmi(p), InputError);
  }
  SECTION("D11 != 0 is assumption 1") {
    p.D11(0, 0) = 0.5;
    try {
      h2_lmi(p);
      FAIL("accepted D11 != 0");
    } catch (const H2AssumptionError& e) {
      CHECK(e.failure() == H2Failure::kD11NonZero);
    }
  }
  SECTION("an unstabilizable plant makes the LMIs infeasible") {
    p.A(5, 5) = 0.2;  // unstable wind filter that u cannot reach
    try {
      h2_lmi(p);
      FAIL("accepted an unstabilizable plant");
    } catch (const LmiError& e) {
      CHECK(e.status() != 0);
      CHECK_THAT(e.what(), Catch::Contains("CSDP"));
    }
  }
}
