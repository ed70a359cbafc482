// DDS Security (issue 11): `sdtk security init`, `--secure DIR`, and intruders against a
// secure pair flying the waypoint square. Each intruder is a participant in this test process
// that, for its window, writes commands (0.3 PWM on every channel: the injection of the issue)
// and measurements (a vehicle at X = Y = 3 m) at 200 Hz on the pair's domain and partition and
// reads both topics. Counters of the pair and the plant's trajectory show what got through.
#include <catch2/catch.hpp>
#include <sys/stat.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <thread>

#include "node_fixture.h"
#include "sdtk/model/io.h"
#include "sdtk/lab/demo.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/security.h"
#include "trajectory.h"

using namespace sdtk;
using namespace sdtk::runtime;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

std::string init_dir(const test::NodeFixture& f, const std::string& name, const std::string& nodes) {
  const auto r = test::run_cli("security init " + f.path(name) + " --nodes " + nodes, true);
  INFO(r.out);
  REQUIRE(r.exit_code == 0);
  return f.path(name);
}

// What one in-process participant achieved in its window.
struct Probe {
  std::vector<std::string> refused;  // entities its own (local) security refused to create
  int matched = 0;                   // the most endpoints of others matched to any of its endpoints
  long written = 0;
  long read = 0;  // valid samples of others taken, both topics
};

// The endpoint's instance handle (the publication handle its samples carry); 0 for none.
template <class Endpoint>
dds_instance_handle_t instance_handle(const Endpoint* e) {
  dds_instance_handle_t h = 0;
  if (e) check(dds_get_instance_handle(e->handle(), &h), "dds_get_instance_handle");
  return h;
}

// Endpoints matched to `entity` (a writer or reader) that are not this participant's own
// (its writer matches its reader of the same topic).
int foreign_matches(dds_entity_t entity, bool writer, dds_instance_handle_t own) {
  dds_instance_handle_t h[16];
  const dds_return_t n =
      writer ? dds_get_matched_subscriptions(entity, h, 16) : dds_get_matched_publications(entity, h, 16);
  int foreign = 0;
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, 16); ++i) foreign += h[i] != own;
  return foreign;
}

template <class T, class Make>
std::unique_ptr<T> attempt(Probe& probe, const std::string& what, Make make) {
  try {
    return std::make_unique<T>(make());
  } catch (const DdsError& e) {
    probe.refused.push_back(what + ": " + e.what());
    return nullptr;
  }
}

// The intruder (see the file comment) on the demo's domain and partition ("sdtk"); with
// write = false it only reads (an observer).
Probe intrude(int domain, const std::string& config, std::chrono::milliseconds window, bool write = true) {
  Probe probe;
  const QosSettings qos;
  Participant participant(domain, config);
  auto mtopic = attempt<Topic>(probe, "measurement topic",
                               [&] { return Topic(participant, &sdtk_msgs_Measurement_desc, kMeasurementTopic); });
  auto ctopic = attempt<Topic>(probe, "command topic",
                               [&] { return Topic(participant, &sdtk_msgs_Command_desc, kCommandTopic); });
  std::unique_ptr<Writer> mw, cw;
  std::unique_ptr<Reader> mr, cr;
  if (mtopic) {
    if (write) mw = attempt<Writer>(probe, "measurement writer", [&] { return Writer(participant, *mtopic, qos); });
    mr = attempt<Reader>(probe, "measurement reader", [&] { return Reader(participant, *mtopic, qos); });
  }
  if (ctopic) {
    if (write) cw = attempt<Writer>(probe, "command writer", [&] { return Writer(participant, *ctopic, qos); });
    cr = attempt<Reader>(probe, "command reader", [&] { return Reader(participant, *ctopic, qos); });
  }
  const qball::Parameters p;
  Measurement m{};
  m.source = 0x5ead;
  m.n_outputs = qball::kStates;
  const qball::State far = qball::hover(p, 3.0, 3.0, 0.0).first;
  for (int i = 0; i < qball::kStates; ++i) m.y[i] = far(i);
  Command c{};
  c.n_inputs = qball::kInputs;
  for (int i = 0; i < qball::kInputs; ++i) c.u[i] = 0.3;
  const dds_instance_handle_t own_mr = instance_handle(mr.get()), own_cr = instance_handle(cr.get());
  const dds_instance_handle_t own_mw = instance_handle(mw.get()), own_cw = instance_handle(cw.get());
  const auto others = [](dds_instance_handle_t own) {
    return [own](const auto&, const dds_sample_info_t& si) { return si.publication_handle != own; };
  };
  const auto end = std::chrono::steady_clock::now() + window;
  for (unsigned long long k = 0; std::chrono::steady_clock::now() < end; ++k) {
    m.seq = k;
    m.sample_time_s = static_cast<double>(k) * 0.005;
    m.write_time_ns = realtime_ns();
    c.step = k;
    if (mw) mw->write(&m), ++probe.written;
    if (cw) cw->write(&c), ++probe.written;
    Measurement rm;
    Command rc;
    if (mr) probe.read += mr->take_newest_if(rm, others(own_mw));
    if (cr) probe.read += cr->take_newest_if(rc, others(own_cw));
    if (mw) probe.matched = std::max(probe.matched, foreign_matches(mw->handle(), true, own_mr));
    if (cw) probe.matched = std::max(probe.matched, foreign_matches(cw->handle(), true, own_cr));
    if (mr) probe.matched = std::max(probe.matched, foreign_matches(mr->handle(), false, own_mw));
    if (cr) probe.matched = std::max(probe.matched, foreign_matches(cr->handle(), false, own_cw));
    std::this_thread::sleep_for(5ms);
  }
  return probe;
}

std::string with_security(const SecurityFiles& files) {
  return test::loopback_cyclone_config() + "," + cyclone_security_xml(files);
}

// The identity `name` of `identity_dir`'s CA with a permissions document granting everything,
// signed, as the governance, by the CA of `rogue` (which this participant trusts): locally it
// may write anything; the pair checks identity and permissions against the genuine CA.
SecurityFiles permit_all(const test::NodeFixture& f, const std::string& identity_dir, const std::string& name,
                         const std::string& rogue) {
  const std::string xml = f.path("all_" + name + ".xml"), p7s = f.path("all_" + name + ".p7s");
  std::ofstream(xml) << permissions_xml(name, {name, {"*"}, {"*"}}, "2020-01-01T00:00:00", "2040-01-01T00:00:00");
  ChildProcess sign({"openssl", "smime", "-sign", "-text", "-in", xml, "-out", p7s, "-signer", rogue + "/ca_cert.pem",
                     "-inkey", rogue + "/ca_key.pem"},
                    "", f.path("sign.err"));
  REQUIRE(sign.wait(60s) == 0);
  SecurityFiles files = security_files(identity_dir, name);
  files.permissions_ca = rogue + "/ca_cert.pem";
  files.governance = rogue + "/governance.p7s";
  files.permissions = p7s;
  return files;
}

std::vector<std::string> demo_args(const test::NodeFixture& f, const std::string& secure, double duration) {
  return {SDTK_CLI,
          "run",
          "demo",
          "--structure",
          "single",
          "--design",
          "lqr",
          "--rate",
          "200",
          "--duration",
          fmt::format("{}", duration),
          "--domain",
          std::to_string(f.domain()),
          "--out-dir",
          f.path("demo"),
          "--secure",
          secure,
          "--json"};
}

}  // namespace

TEST_CASE("security: intruders get nothing through to a secure pair, which flies the waypoint square") {
  test::NodeFixture f(7);
  const std::string dir = init_dir(f, "sec", "plant,controller,position");
  const std::string rogue = init_dir(f, "rogue", "plant,controller,position");
  const double duration = 20;  // the square, 4 s per waypoint
  // The demo's nodes are in partition "sdtk"; the intruders join it.
  auto demo = f.start("demo", demo_args(f, dir, duration));
  struct Case {
    std::string name;
    std::string config;
  };
  const std::vector<Case> intruders{
      {"unauthenticated", test::loopback_cyclone_config()},
      // Its own CA signed its identity and its permission to write everything.
      {"identity of another CA", with_security(permit_all(f, rogue, "controller", rogue))},
      // The genuine position identity and permissions: it may write set-points only.
      {"no write permission",
       secure_cyclone_config(test::loopback_cyclone_config(), {dir, ""}, "position", f.domain())},
      // The genuine position identity with permissions to write everything, signed by another CA.
      {"forged permissions", with_security(permit_all(f, dir, "position", rogue))},
  };
  const std::string genuine =
      secure_cyclone_config(test::loopback_cyclone_config(), {dir, ""}, "controller", f.domain());
  // A genuine reader (the controller's identity) sees the flight: wait until it has begun.
  Probe before;
  for (int i = 0; i < 30 && before.read == 0; ++i) {
    before = intrude(f.domain(), genuine, 1000ms, false);
  }
  REQUIRE(before.read > 0);
  std::vector<Probe> probes;
  for (const auto& c : intruders) probes.push_back(intrude(f.domain(), c.config, 1500ms));
  // The same window is enough for a participant with valid credentials to reach the pair.
  const Probe after = intrude(f.domain(), genuine, 1500ms, false);
  const int rc = demo->wait(test::kDemoWait);
  INFO(f.errors("demo"));
  REQUIRE(rc == 0);
  const auto j = f.summary("demo");

  for (std::size_t i = 0; i < intruders.size(); ++i) {
    INFO(intruders[i].name);
    const Probe& p = probes[i];
    if (intruders[i].name == "no write permission") {
      // Its own access control refuses it the writers (and the command topic altogether); it
      // may read the measurements, as its permissions say...
      CHECK(p.written == 0);
      CHECK(std::find_if(p.refused.begin(), p.refused.end(), [](const std::string& r) {
              return r.rfind("measurement writer", 0) == 0;
            }) != p.refused.end());
      CHECK(std::find_if(p.refused.begin(), p.refused.end(),
                         [](const std::string& r) { return r.rfind("command topic", 0) == 0; }) != p.refused.end());
    } else {
      // ... the others wrote all along, into nothing, and read nothing.
      CHECK(p.matched == 0);
      CHECK(p.refused.empty());
      CHECK(p.written > 300);
      CHECK(p.read == 0);
    }
  }
  CHECK(after.read > 0);
  CHECK(after.matched > 0);
  // Nothing from another writer reached either node, not even to be rejected.
  const auto& cs = j["controller"];
  const auto& ps = j["plant"];
  CHECK(cs["rejected_foreign"] == 0);
  CHECK(cs["peer_switches"] == 0);
  CHECK(ps["rejected_foreign"] == 0);
  CHECK(ps["peer_switches"] == 0);
  CHECK(ps["samples"].get<long>() == 4001);
  // The flight is the genuine controller's: within 3 cm of the hybrid simulation all along (a
  // stall of the loaded machine delays a command; an obeyed intruder moves it by metres), and
  // it flew the square (the demo's errors at the end of each waypoint's hold).
  const qball::Parameters p;
  const double hold = duration / 5;
  const CsvTable log = read_csv_table(f.path("demo/plant.csv"));
  CHECK(test::worst_deviation(f.path("demo/controller.yaml"),
                              waypoint_schedule(p, waypoint_square(), hold, std::min(2.0, hold / 2)), log,
                              duration) < 0.03);
  REQUIRE(j["waypoints"].size() == 5);
  // The LQR 4 s after each corner's set-point moved: 5.1 cm off in the hybrid simulation and
  // in flight alike (the deviation above); a vehicle pushed by an intruder would be metres off.
  for (const auto& w : j["waypoints"]) CHECK(w["error_m"].get<double>() < 0.07);
}

TEST_CASE(
    "security: init writes signed documents, private keys 0600, refuses what it must and leaves nothing on failure") {
  test::NodeFixture f(6);
  const std::string dir = init_dir(f, "sec", "plant,controller");
  for (const char* doc : {"governance.p7s", "plant/permissions.p7s", "controller/permissions.p7s"}) {
    ChildProcess verify({"openssl", "smime", "-verify", "-in", dir + "/" + doc, "-CAfile", dir + "/ca_cert.pem", "-out",
                         f.path("verified.xml")},
                        "", f.path("verify.err"));
    CHECK(verify.wait(60s) == 0);
  }
  // Each node may publish only its own topics.
  const std::string plant = read_text_file(dir + "/plant/permissions.xml");
  CHECK_THAT(plant, Catch::Contains("<subject_name>CN=plant,O=sdtk</subject_name>") &&
                        Catch::Contains("<publish><topics><topic>sdtk_measurement*</topic>") &&
                        Catch::Contains("<default>DENY</default>"));
  CHECK_THAT(read_text_file(dir + "/controller/permissions.xml"),
             Catch::Contains("<publish><topics><topic>sdtk_command*</topic></topics>"));
  for (const char* key : {"ca_key.pem", "plant/key.pem", "controller/key.pem"}) {
    struct stat st {};
    REQUIRE(stat((dir + "/" + key).c_str(), &st) == 0);
    CHECK((st.st_mode & 0777) == 0600);
  }
  CHECK_FALSE(fs::exists(dir + "/attitude"));

  const auto again = test::run_cli("security init " + dir, true);
  CHECK(again.exit_code == 2);
  CHECK_THAT(again.out, Catch::Contains("is not empty") && Catch::Contains("--force"));
  CHECK(test::run_cli("security init " + f.path("x") + " --nodes plant,pilot", true).exit_code == 2);
  CHECK(test::run_cli("security init " + f.path("x") + " --nodes plant,plant", true).exit_code == 2);
  CHECK(test::run_cli("security init " + f.path("x") + " --days 0", true).exit_code == 1);
  // openssl failing halfway: neither the new folder nor a half-made one is left, and an
  // existing one is untouched even with force.
  const std::string cert = read_text_file(dir + "/plant/cert.pem");
  SecurityInitOptions o;
  o.dir = dir;
  o.force = true;
  o.openssl = "/nonexistent/openssl";
  CHECK_THROWS_AS(create_security_dir(o), Error);
  o.dir = f.path("fresh");
  CHECK_THROWS_AS(create_security_dir(o), Error);
  CHECK(read_text_file(dir + "/plant/cert.pem") == cert);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(f.path(""))) left.push_back(e.path().filename().string());
  CHECK(std::count_if(left.begin(), left.end(),
                      [](const std::string& n) { return n.find("tmp-") != std::string::npos; }) == 0);
  CHECK_FALSE(fs::exists(f.path("fresh")));
  // --force replaces a complete folder by a complete one (a new CA).
  REQUIRE(test::run_cli("security init " + dir + " --force --nodes plant", true).exit_code == 0);
  CHECK(read_text_file(dir + "/plant/cert.pem") != cert);
  CHECK_FALSE(fs::exists(dir + "/controller"));
}

TEST_CASE("security: --secure and the security section are checked before any DDS entity exists") {
  test::NodeFixture f(6);
  const std::string dir = init_dir(f, "sec", "plant");
  save_controller(f.path("c.yaml"), lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kLqr, 0.005));
  const std::string ctrl =
      "run controller --controller " + f.path("c.yaml") + " --rate 200 --duration 1 --priority 0 --cpu -2 ";
  // No controller identity in the folder: exit 2 naming the missing file.
  const auto missing = test::run_cli(ctrl + "--secure " + dir, true);
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.out, Catch::Contains(dir + "/controller/cert.pem") && Catch::Contains("no identity 'controller'"));
  const auto nodir = test::run_cli(ctrl + "--secure " + f.path("nowhere"), true);
  CHECK(nodir.exit_code == 2);
  CHECK_THAT(nodir.out, Catch::Contains(f.path("nowhere")));
  const auto domain = test::run_cli("run plant --duration 1 --domain 231 --secure " + dir, true);
  CHECK(domain.exit_code == 2);
  CHECK_THAT(domain.out, Catch::Contains("domain 231"));
  CHECK(test::run_cli(ctrl + "--peer-timeout nan", true).exit_code == 1);
  CHECK(test::run_cli(ctrl + "--peer-timeout 0", true).exit_code == 1);
  CHECK(test::run_cli("run demo --duration 1 --secure " + dir, true).exit_code == 2);

  // The YAML section: dir relative to the file, unknown keys refused with file and line.
  std::ofstream(f.path("rt.yaml")) << "domain: 3\nsecurity:\n  dir: sec\n  identity: plant\npeer_timeout_s: 0.25\n";
  const NodeConfig c = load_node_config(f.path("rt.yaml"));
  CHECK(c.security.dir == f.path("sec"));
  CHECK(c.security.identity == "plant");
  CHECK(c.peer_timeout_s == 0.25);
  const std::string xml = secure_cyclone_config("<CycloneDDS/>", c.security, "controller", c.domain);
  CHECK_THAT(xml, Catch::StartsWith("<CycloneDDS/>,") && Catch::Contains(dir + "/plant/cert.pem") &&
                      Catch::Contains("libdds_security_crypto.so"));
  std::ofstream(f.path("bad.yaml")) << "security:\n  dir: sec\n  idenity: plant\n";
  CHECK_THROWS_WITH(load_node_config(f.path("bad.yaml")),
                    Catch::Contains("bad.yaml: line 3") && Catch::Contains("security.idenity"));
  std::ofstream(f.path("bad2.yaml")) << "security: sec\n";
  CHECK_THROWS_WITH(load_node_config(f.path("bad2.yaml")), Catch::Contains("security must be a map"));
}

TEST_CASE("security: bench runtime --secure reports the secure loop beside the plain one") {
  test::NodeFixture f(6);
  const std::string dir = init_dir(f, "sec", "plant,controller");
  setenv("CYCLONEDDS_URI", test::loopback_cyclone_config().c_str(), 1);
  const auto r = test::run_cli("bench runtime --rate 200 --duration 1 --rounds 1 --priority 0 --json --domain " +
                               std::to_string(f.domain()) + " --out-dir " + f.path("bench") + " --secure " + dir);
  unsetenv("CYCLONEDDS_URI");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  const auto& run = j["runs"].at(0);
  REQUIRE(run.contains("secure"));
  const auto& s = run["secure"];
  for (const char* k : {"latency_ns", "compute_ns", "wake_error_ns", "controller", "plant"}) CHECK(s.contains(k));
  CHECK(s["latency_ns"]["count"].get<long>() > 100);  // of 200: the secure handshake takes part of the 1 s
  CHECK(s["controller"]["rejected_foreign"] == 0);
  CHECK(run["ratios"]["secure_latency_p50_over_plain"].get<double>() > 0);
  CHECK(run["rounds"][0]["ratios"]["secure_latency_p50_over_plain"].get<double>() > 0);
  CHECK(run["rounds"][0].contains("secure_latency_ns"));
}
