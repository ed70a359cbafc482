// The two nodes in two network namespaces joined by a veth pair, discovering each other by
// unicast (no multicast, ParticipantIndex set). Needs root for `ip netns`; skipped otherwise.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdlib>

#include "node_fixture.h"
#include "sdtk/model/io.h"
#include "sdtk/lab/demo.h"

using namespace sdtk;
using namespace std::chrono_literals;

namespace {

bool sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }

// Two namespaces with a /30 on a veth pair; deleted in the destructor, also when a check fails.
class VethPair {
 public:
  VethPair() : tag_(std::to_string(getpid() % 100000)) {
    const int net = 4 * static_cast<int>(getpid() % 60);
    a_ = "sdtk-a-" + tag_;
    b_ = "sdtk-b-" + tag_;
    address_a_ = fmt::format("10.231.7.{}", net + 1);
    address_b_ = fmt::format("10.231.7.{}", net + 2);
    ok_ = sh("ip netns add " + a_) && sh("ip netns add " + b_) &&
          sh(fmt::format("ip link add va{} type veth peer name vb{}", tag_, tag_)) &&
          sh(fmt::format("ip link set va{} netns {}", tag_, a_)) &&
          sh(fmt::format("ip link set vb{} netns {}", tag_, b_)) &&
          sh(fmt::format("ip -n {} addr add {}/30 dev va{}", a_, address_a_, tag_)) &&
          sh(fmt::format("ip -n {} addr add {}/30 dev vb{}", b_, address_b_, tag_)) &&
          sh(fmt::format("ip -n {} link set va{} up", a_, tag_)) &&
          sh(fmt::format("ip -n {} link set vb{} up", b_, tag_)) && sh("ip -n " + a_ + " link set lo up") &&
          sh("ip -n " + b_ + " link set lo up");
  }
  ~VethPair() {
    sh("ip netns del " + a_);
    sh("ip netns del " + b_);
    sh("ip link del va" + tag_);
  }
  bool ok() const { return ok_; }
  const std::string& a() const { return a_; }
  const std::string& b() const { return b_; }
  const std::string& address_a() const { return address_a_; }
  const std::string& address_b() const { return address_b_; }

 private:
  std::string tag_, a_, b_, address_a_, address_b_;
  bool ok_ = false;
};

// Unicast discovery for Cyclone 0.10: no multicast, the peer's address, a fixed participant index.
std::string unicast_config(const std::string& own, const std::string& peer, int index) {
  return fmt::format(
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"{}\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>{}</ParticipantIndex>"
      "<Peers><Peer address=\"{}\"/></Peers></Discovery></Domain></CycloneDDS>",
      own, index, peer);
}

}  // namespace

TEST_CASE("network namespaces: the loop runs across a veth pair with unicast discovery") {
  if (geteuid() != 0) {
    WARN("skipped: creating network namespaces (ip netns) needs root");
    return;
  }
  VethPair net;
  if (!net.ok()) {
    WARN("skipped: ip netns / veth are not available here");
    return;
  }
  test::NodeFixture f(7);
  const std::string controller = f.path("controller.yaml");
  save_controller(controller, lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kLqr, 0.005));
  auto in_ns = [&](const std::string& ns, std::vector<std::string> cmd) {
    cmd.insert(cmd.begin(), {"ip", "netns", "exec", ns});
    return cmd;
  };
  runtime::ChildProcess plant(
      in_ns(net.a(), f.node_command("plant", {"--rate", "200", "--duration", "2", "--lockstep", "--json"})),
      f.path("plant.json"), f.path("plant.err"),
      {"CYCLONEDDS_URI=" + unicast_config(net.address_a(), net.address_b(), 0)});
  runtime::ChildProcess ctrl(
      in_ns(net.b(), f.node_command("controller", {"--controller", controller, "--rate", "200", "--lockstep",
                                                   "--waypoints", "0.1,0", "--json"})),
      f.path("controller.json"), f.path("controller.err"),
      {"CYCLONEDDS_URI=" + unicast_config(net.address_b(), net.address_a(), 1)});
  const int plant_rc = plant.wait(60s), ctrl_rc = ctrl.wait(20s);
  INFO(f.errors("plant") << f.errors("controller"));
  REQUIRE(plant_rc == 0);
  REQUIRE(ctrl_rc == 0);
  const auto cs = f.summary("controller");
  CHECK(cs["stop_reason"] == "plant finished");
  CHECK(cs["fresh"] == 401);
  CHECK(f.summary("plant")["answered"] == 400);  // the last sample is answered after the plant stops
}
