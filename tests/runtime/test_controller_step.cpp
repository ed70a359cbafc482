// ControllerStep, the demo controller and the in-process hybrid simulation (no DDS).
#include <atomic>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <random>

#include "sdtk/discretize/sampled_data.h"
#include "sdtk/lab/demo.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/stats.h"
#include "node_fixture.h"
#include "support.h"

namespace {

// Counts malloc calls while armed: the control step must not allocate.
std::atomic<bool> g_count_mallocs{false};
std::atomic<long> g_mallocs{0};

void count_malloc() {
  if (g_count_mallocs.load(std::memory_order_relaxed)) g_mallocs.fetch_add(1);
}

}  // namespace

#ifdef SDTK_TEST_SANITIZED  // node_fixture.h
// Under ASan and TSan the sanitizer's allocator serves malloc and operator new: a malloc
// defined here would replace its interceptor (TSan crashed at start-up in it, before its own
// initialization), so the allocations are counted through the sanitizer's hook.
#include <sanitizer/allocator_interface.h>
namespace {
[[maybe_unused]] const bool g_hooked = [] {
  __sanitizer_install_malloc_and_free_hooks([](const volatile void*, std::size_t) { count_malloc(); },
                                            [](const volatile void*) {});
  return true;
}();
}  // namespace
#else
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  count_malloc();
  return __libc_malloc(size);
}
#endif

using namespace sdtk;
using namespace sdtk::runtime;

namespace {

StateSpace random_discrete(int n, int ny, int nu, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  auto rnd = [&](int r, int c) { return Eigen::MatrixXd(Eigen::MatrixXd::NullaryExpr(r, c, [&] { return d(rng); })); };
  return StateSpace{rnd(n, n) * 0.3, rnd(n, ny), rnd(nu, n), rnd(nu, ny), 0.002};
}

}  // namespace

TEST_CASE("controller step: u = trim + Ck xk + Dk (y - r), xk <- Ak xk + Bk (y - r)") {
  const StateSpace k = random_discrete(6, 5, 2, 7);
  const Eigen::Vector2d trim(0.1, -0.2);
  Eigen::VectorXd r1 = Eigen::VectorXd::Constant(5, 0.5), r2 = Eigen::VectorXd::Constant(5, -0.25);
  ControllerStep step(k, trim, {{0.0, r1}, {0.01, r2}});
  Eigen::VectorXd xk = Eigen::VectorXd::Zero(6);
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  for (int i = 0; i < 20; ++i) {
    const double t = 0.002 * i;
    const Eigen::VectorXd y = Eigen::VectorXd::NullaryExpr(5, [&] { return n(rng); });
    const Eigen::VectorXd e = y - (t < 0.01 ? r1 : r2);
    const Eigen::VectorXd expected = trim + k.C * xk + k.D * e;
    xk = k.A * xk + k.B * e;
    Eigen::Vector2d u;
    step.update(t, y.data(), u.data());
    CHECK((u - expected).cwiseAbs().maxCoeff() < 1e-13);
  }
  CHECK(step.flops() == 2 * 8 * 11 + 5 + 2);
}

TEST_CASE("controller step: update does not allocate") {
  const StateSpace k = random_discrete(kMaxControllerStates, kMaxOutputs, kMaxInputs, 11);
  ControllerStep step(k, Eigen::VectorXd::Zero(kMaxInputs), {{0.0, Eigen::VectorXd::Zero(kMaxOutputs)}});
  std::vector<double> y(kMaxOutputs, 0.1), u(kMaxInputs);
  g_mallocs = 0;
  g_count_mallocs = true;
  for (int i = 0; i < 100; ++i) step.update(0.002 * i, y.data(), u.data());
  g_count_mallocs = false;
  CHECK(g_mallocs.load() == 0);
  // The counter works: an allocation while armed is seen. The block escapes through a volatile
  // pointer: clang -O1 (the sanitizer builds) removed an unused malloc/free pair, and the check
  // failed with 0 allocations seen.
  static void* volatile block = nullptr;
  g_count_mallocs = true;
  block = std::malloc(64);
  g_count_mallocs = false;
  std::free(block);
  CHECK(g_mallocs.load() == 1);
}

TEST_CASE("controller step: continuous, oversized or mismatched controllers are refused") {
  StateSpace k = random_discrete(2, 3, 1, 1);
  k.Ts = 0;
  CHECK_THROWS_AS(ControllerStep(k, Eigen::VectorXd::Zero(1)), InputError);
  CHECK_THROWS_WITH(lab::require_qball_controller(k, "k.yaml"),
                    Catch::Contains("continuous") && Catch::Contains("c2d"));
  k.Ts = 0.002;
  CHECK_THROWS_WITH(lab::require_qball_controller(k, "k.yaml"), Catch::Contains("reads 3 measurements"));
  CHECK_THROWS_AS(ControllerStep(k, Eigen::VectorXd::Zero(2)), InputError);
  CHECK_THROWS_AS(ControllerStep(k, Eigen::VectorXd::Zero(1), {{0.0, Eigen::VectorXd::Zero(2)}}), InputError);
  CHECK_THROWS_AS(ControllerStep(random_discrete(kMaxControllerStates + 1, 2, 1, 2), Eigen::VectorXd::Zero(1)),
                  InputError);
}

TEST_CASE("demo controller: both designs stabilize the sampled linearized QBall-X4 at 500 Hz") {
  const qball::Parameters p;
  const StateSpace lin = qball::decoupled(p);
  GeneralizedPlant g;
  g.A = lin.A;
  g.B2 = lin.B;
  g.C2 = lin.C;
  g.B1 = Eigen::MatrixXd::Zero(15, 1);
  g.C1 = Eigen::MatrixXd::Zero(1, 15);
  g.D11 = Eigen::MatrixXd::Zero(1, 1);
  g.D12 = Eigen::MatrixXd::Zero(1, 4);
  g.D21 = Eigen::MatrixXd::Zero(15, 1);
  g.D22 = Eigen::MatrixXd::Zero(15, 4);
  for (auto design : {lab::DemoDesign::kH2, lab::DemoDesign::kLqr}) {
    const ControllerFile f = lab::demo_controller(p, design, 0.002);
    lab::require_qball_controller(f.controller, "demo");
    CHECK(f.controller.states() == (design == lab::DemoDesign::kH2 ? 12 : 0));
    CHECK(spectral_radius(sample_loop(g, f.controller)) < 1.0);
  }
}

namespace {

/// The H2 demo controller at 200 Hz flown through the waypoint square on the nonlinear model
/// with the given motor range; the state at the end of each waypoint's hold.
std::vector<sdtk::runtime::HybridSample> h2_square_ends(const qball::Parameters& p,
                                                        std::vector<double>* tilt = nullptr) {
  const double Ts = 0.005, hold = 6.0;
  const auto wps = waypoint_square();
  ControllerStep step(lab::demo_controller(p, lab::DemoDesign::kH2, Ts).controller, qball::hover(p).second,
                      waypoint_schedule(p, wps, hold, 2.0));
  const int samples = static_cast<int>(hold * wps.size() / Ts);
  const auto run = simulate_hybrid(p, step, qball::hover(p).first, samples);
  REQUIRE(run.size() == static_cast<std::size_t>(samples + 1));
  std::vector<sdtk::runtime::HybridSample> ends;
  for (std::size_t i = 0; i < wps.size(); ++i) ends.push_back(run[static_cast<std::size_t>((i + 1) * hold / Ts)]);
  if (tilt)
    for (const auto& s : run) tilt->push_back(std::max(std::abs(s.y(2)), std::abs(s.y(7))));
  return ends;
}

}  // namespace

// The chapter-5 H2 design asks far more of the motors than they give (compare's finding,
// docs/compare.md): with motors that never saturate it flies the square; inside the assumed
// 0..2x hover PWM range it leaves the flight envelope, which is why the runtime defaults to LQR.
TEST_CASE("hybrid simulation: the H2 demo controller flies the waypoint square only with unlimited motors") {
  qball::Parameters unlimited;
  unlimited.motor_pwm_min = -1e3;
  unlimited.motor_pwm_max = 1e3;
  const auto wps = waypoint_square();
  const auto ends = h2_square_ends(unlimited);
  for (std::size_t i = 0; i < wps.size(); ++i) {
    INFO("waypoint " << i << " at t = " << ends[i].t_s);
    CHECK(std::hypot(ends[i].y(0) - wps[i].first, ends[i].y(5) - wps[i].second) < 0.05);
    CHECK(std::abs(ends[i].y(10)) < 0.01);  // altitude held
  }
  std::vector<double> tilt;
  h2_square_ends(qball::Parameters{}, &tilt);
  CHECK(*std::max_element(tilt.begin(), tilt.end()) > 1.0);  // flipped: beyond any flight envelope
}

TEST_CASE("stats: nearest-rank percentiles and a histogram that counts every sample") {
  std::vector<double> s;
  for (int i = 1; i <= 1000; ++i) s.push_back(i);
  const Distribution d = summarize(s);
  CHECK(d.p50_ns == 500);
  CHECK(d.p90_ns == 900);
  CHECK(d.p99_ns == 990);
  CHECK(d.p999_ns == 999);
  CHECK(d.max_ns == 1000);
  std::size_t total = 0;
  for (const auto& b : d.histogram) total += b.count;
  CHECK(total == 1000);
  CHECK(summarize({}).count == 0);
}

TEST_CASE("runtime configuration file: keys read, unknown keys and bad values named") {
  const std::string good = std::string("/tmp/sdtk-rt-config-") + std::to_string(getpid()) + ".yaml";
  std::ofstream(good) << "domain: 7\npartition: lab\nreliability: best-effort\nhistory_depth: 2\n"
                         "cyclonedds: <CycloneDDS/>\n";
  const NodeConfig c = load_node_config(good);
  CHECK(c.domain == 7);
  CHECK(c.qos.partition == "lab");
  CHECK_FALSE(c.qos.reliable);
  CHECK(c.qos.history_depth == 2);
  CHECK(c.cyclone_config == "<CycloneDDS/>");
  std::ofstream(good) << "domian: 7\n";
  CHECK_THROWS_WITH(load_node_config(good), Catch::Contains("unknown key 'domian'") && Catch::Contains(good));
  std::ofstream(good) << "reliability: sometimes\n";
  CHECK_THROWS_WITH(load_node_config(good),
                    Catch::Contains("line 1: reliability 'sometimes' is not one of reliable, best-effort"));
  std::remove(good.c_str());
}
