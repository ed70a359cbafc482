// The readers' input rules (README "Limits and input rules"), one test per problem measured in
// issue 11 and per refused file key of issue 13: file problems named with the path, strict keys
// (unknown, duplicate, not a scalar), the limits (file size, matrix dimension, alias
// expansion), and writers that refuse non-finite results and leave nothing behind.
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sys/stat.h>
#include <unistd.h>

#include "cli_support.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_model.h"

using namespace sdtk;
using Catch::Contains;

namespace {

const test::Scratch& scratch() {
  static const test::Scratch s("sdtk_input_rules_");
  return s;
}

/// Restores the limits in effect when it goes out of scope.
struct LimitsGuard {
  InputLimits saved = input_limits();
  ~LimitsGuard() { set_input_limits(saved); }
};

template <typename F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("no InputError");
  return {};
}

// An alias bomb: one 1000-entry row, referenced 1000 times, a file of a few KB.
std::string alias_plant(int n) {
  std::string row = "r: &r [";
  for (int j = 0; j < n; ++j) row += j ? ",0" : "0";
  std::string a = "]\nA: [";
  for (int i = 0; i < n; ++i) a += i ? ", *r" : "*r";
  return row + a + "]\nB: [[1]]\n";
}

}  // namespace

TEST_CASE("A lowercase ts in a plant file is refused with file, line and the known keys") {
  const auto p = scratch().file("ts.yaml", "A: [[0]]\nB: [[1]]\nts: 0.01\n");
  const std::string msg = input_error([&] { load_state_space(p); });
  CHECK_THAT(msg, Contains(p + ":3: unknown key 'ts'"));
  CHECK_THAT(msg, Contains("did you mean 'Ts'"));
  CHECK_THAT(msg, Contains("A, B, C, D, Ts"));
}

// The Riccati problem reader's case is in synthesis, beside the reader (tests/synthesis/test_riccati_problem.cpp).
TEST_CASE("Every reader refuses an unknown key") {
  const std::vector<std::pair<std::string, std::function<void(const std::string&)>>> readers = {
      {"plant", [](const std::string& f) { load_state_space(f); }},
      {"generalized plant", [](const std::string& f) { load_generalized_plant(f); }},
      {"controller", [](const std::string& f) { load_controller(f); }},
      {"model", [](const std::string& f) { load_qball_parameters(f); }},
  };
  for (const auto& reader : readers) {
    const auto& name = reader.first;  // not bindings: the lambda below captures them (clang 14)
    const auto& read = reader.second;
    DYNAMIC_SECTION(name) {
      const auto p = scratch().file("unknown_" + std::to_string(name.size()) + ".yaml", "bogus_key: 1\n");
      CHECK_THAT(input_error([&] { read(p); }), Contains("unknown key 'bogus_key'"));
    }
  }
  const auto nested = scratch().file("model_nested.yaml", "parameters:\n  Kf: 100\n  mass: 2\n");
  CHECK_THAT(input_error([&] { load_qball_parameters(nested); }),
             Contains(nested + ":3: unknown key 'parameters.mass'"));
}

TEST_CASE("A duplicate key is refused with both lines, at any depth") {
  const auto top = scratch().file("dup.yaml", "A: [[0]]\nB: [[1]]\nA: [[5]]\n");
  CHECK_THAT(input_error([&] { load_state_space(top); }), Contains(top + ":3: duplicate key 'A' (first at line 1)"));
  const auto nested = scratch().file("dup_model.yaml", "parameters:\n  Kf: 100\n  m: 1\n  Kf: 200\n");
  CHECK_THAT(input_error([&] { load_qball_parameters(nested); }),
             Contains(nested + ":4: duplicate key 'Kf' (first at line 2)"));
}

TEST_CASE("A list or map where a value is expected names the file and key, never yaml-cpp's bad conversion") {
  const auto ts = scratch().file("ts_list.yaml", "A: [[0]]\nB: [[1]]\nTs: [0.01]\n");
  std::string msg = input_error([&] { load_state_space(ts); });
  CHECK_THAT(msg, Contains(ts + ":3: key 'Ts'"));
  CHECK_THAT(msg, !Contains("bad conversion"));
  const auto kf = scratch().file("kf_map.yaml", "parameters:\n  Kf: {a: 1}\n");
  msg = input_error([&] { load_qball_parameters(kf); });
  CHECK_THAT(msg, Contains(kf + ":2: key 'parameters.Kf'"));
  const auto prov = scratch().file("prov.yaml", "Dk: [[1]]\nTs: 0.01\nprovenance:\n  design: [h2]\n");
  msg = input_error([&] { load_controller(prov); });
  CHECK_THAT(msg, Contains(prov + ":4: key 'design'"));
  CHECK_THAT(msg, !Contains("bad conversion"));
}

TEST_CASE("A partial model file reports which parameters it set") {
  const auto p = scratch().file("partial.yaml", "parameters:\n  delta: 12\n  Kf: 100\n");
  std::vector<std::string> from_file;
  const qball::Parameters q = load_qball_parameters(p, &from_file);
  CHECK(from_file == std::vector<std::string>{"Kf", "delta"});  // sorted by name
  CHECK(q.delta == 12.0);
  CHECK(q.m == qball::Parameters{}.m);
  // The CLI tells the user which values are Table 3.1's.
  const auto r = test::run_cli("lqr --json --model " + p, true);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.out, Contains(p + " sets Kf, delta; Ky, m, l, Ixx, Iyy, Izz, g from Table 3.1"));
}

TEST_CASE("File problems name the path: missing, directory, not a regular file, unreadable") {
  CHECK_THAT(input_error([&] { load_state_space(scratch().path("absent.yaml")); }),
             Contains(scratch().path("absent.yaml") + ": no such file"));
  const auto dir = scratch().path("a_folder");
  std::filesystem::create_directories(dir);
  CHECK_THAT(input_error([&] { load_state_space(dir); }), Contains(dir + ": is a directory"));
  CHECK_THAT(input_error([&] { load_state_space("/dev/null"); }), Contains("/dev/null: not a regular file"));
  if (geteuid() != 0) {
    const auto locked = scratch().file("locked.yaml", "A: [[0]]\nB: [[1]]\n");
    chmod(locked.c_str(), 0);
    CHECK_THAT(input_error([&] { load_state_space(locked); }), Contains(locked + ": cannot open file"));
  } else {
    WARN("running as root: the unreadable-file case cannot be made here");
  }
}

TEST_CASE("The file size limit is named") {
  LimitsGuard guard;
  InputLimits l = input_limits();
  l.max_file_bytes = 64;
  set_input_limits(l);
  const auto p = scratch().file("big.yaml", "A: [[0]]\nB: [[1]]\n# " + std::string(100, 'x') + "\n");
  CHECK_THAT(input_error([&] { load_state_space(p); }), Contains("SDTK_MAX_FILE_BYTES"));
}

TEST_CASE("The matrix dimension limit is named") {
  LimitsGuard guard;
  InputLimits l = input_limits();
  l.max_matrix_dim = 3;
  set_input_limits(l);
  const auto p = scratch().file("dim.yaml", "A: [[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0]]\nB: [[1],[1],[1],[1]]\n");
  CHECK_THAT(input_error([&] { load_state_space(p); }), Contains("matrix dimension limit 3 (SDTK_MAX_MATRIX_DIM)"));
  const auto row = scratch().file("row.yaml", "A: [[0]]\nB: [1, 2, 3, 4]\n");
  CHECK_THAT(input_error([&] { load_state_space(row); }), Contains("SDTK_MAX_MATRIX_DIM"));
}

TEST_CASE("A small file with YAML aliases does not expand into a 1000x1000 plant") {
  const std::string text = alias_plant(1000);
  REQUIRE(text.size() < 14000);
  const auto p = scratch().file("aliases.yaml", text);
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_THAT(input_error([&] { load_state_space(p); }), Contains("SDTK_MAX_YAML_NODES"));
  // Not a timing assertion: the refusal comes from the node budget, before any matrix exists.
  INFO("seconds " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // Aliases themselves are fine when small.
  const auto ok = scratch().file("alias_ok.yaml", "A: [&r [0, 1], *r]\nB: [[0], [1]]\n");
  CHECK(load_state_space(ok).A(1, 1) == 1.0);
}

TEST_CASE("A recursive YAML alias is refused, not followed for ever") {
  const auto p = scratch().file("recursive.yaml", "A: &a [*a]\nB: [[1]]\n");
  CHECK_THAT(input_error([&] { load_state_space(p); }), Contains("nested deeper than 64 levels"));
}

TEST_CASE("The limits come from the environment and a bad value is named") {
  const auto p = scratch().file("three.yaml", "A: [[0,1,0],[0,0,1],[0,0,0]]\nB: [[0],[0],[1]]\n");
  auto r = test::run_cli("c2d --Ts 0.01 --json --plant " + p, true);
  CHECK(r.exit_code == 0);
  setenv("SDTK_MAX_MATRIX_DIM", "2", 1);
  r = test::run_cli("c2d --Ts 0.01 --json --plant " + p, true);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Contains("SDTK_MAX_MATRIX_DIM"));
  setenv("SDTK_MAX_MATRIX_DIM", "-4", 1);
  r = test::run_cli("c2d --Ts 0.01 --json --plant " + p, true);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Contains("SDTK_MAX_MATRIX_DIM='-4' must be a positive integer"));
  unsetenv("SDTK_MAX_MATRIX_DIM");
}

TEST_CASE("No writer writes a non-finite matrix") {
  Eigen::MatrixXd bad = Eigen::MatrixXd::Ones(2, 2);
  bad(1, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(matrix_to_json(bad), NumericalError);
  YAML::Emitter out;
  CHECK_THROWS_AS(emit_matrix(out, bad), NumericalError);
  const auto path = scratch().path("nan_controller.yaml");
  ControllerFile c;
  c.controller = {Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 2), Eigen::MatrixXd(2, 0), bad, 0.01};
  CHECK_THROWS_AS(save_controller(path, c), NumericalError);
  CHECK_FALSE(std::filesystem::exists(path));
}

TEST_CASE("Output files are written whole or not at all, and their problems name the path") {
  const auto missing_folder = scratch().path("no_such_folder/out.yaml");
  CHECK_THAT(input_error([&] { write_output_file(missing_folder, "x"); }),
             Contains(missing_folder + ": cannot write file: the folder"));
  const auto dir = scratch().path("out_folder");
  std::filesystem::create_directories(dir);
  CHECK_THAT(input_error([&] { write_output_file(dir, "x"); }), Contains(dir + ": is a directory"));
  const auto good = scratch().path("good.txt");
  write_output_file(good, "hello\n");
  std::ifstream in(good);
  std::string line;
  std::getline(in, line);
  CHECK(line == "hello");
  for (const auto& e : std::filesystem::directory_iterator(scratch().path("")))
    CHECK_THAT(e.path().string(), !Contains(".tmp-"));
}

// Found by fuzz/fuzz_model.cpp (docs/testing.md): a model file with one Latin-1 byte in the
// identified reason loaded, and the --json output (nlohmann's writer) then threw type_error
// 316 (exit 4, no file named). Text in every file is refused unless it is UTF-8; UTF-8 text
// (escapes included) passes.
TEST_CASE("Text that is not UTF-8 is refused with file and line") {
  const std::string latin1 =
      scratch().file("latin1.yaml",
                     "parameters: {Kf: 120, delta: 15}\nidentified:\n  Kf: {value: 121, std: 0, unit: N per PWM unit, "
                     "identifiable: false, reason: constant comma\xE6nd}\n");
  CHECK_THAT(input_error([&] { load_qball_model(latin1); }),
             Contains(latin1 + ":3") && Contains("not UTF-8 text (byte 0xE6"));
  // yaml-cpp itself refuses an escape that is no character (a lone surrogate).
  const std::string surrogate = scratch().file("surrogate.yaml", "A: [[1]]\nB: [[1]]\nnote: \"\\uD800\"\n");
  CHECK_THAT(input_error([&] { load_yaml_file(surrogate); }), Contains(surrogate + ":3"));
  const std::string key = scratch().file("key.yaml", "A: [[1]]\nB\xC0\xAF: [[1]]\n");  // an overlong '/'
  CHECK_THAT(input_error([&] { load_state_space(key); }), Contains(key + ":2") && Contains("byte 0xC0"));
  const std::string utf8 = scratch().file("utf8.yaml",
                                          "parameters: {Kf: 120}\nprovenance: {note: \"Schub \xC3\xBC"
                                          "ber 1 N, \xE2\x88\x86t = 2 ms, \\u00e9 \xF0\x9F\x9A\x81\"}\n");
  const QballModel m = load_qball_model(utf8);
  REQUIRE(m.provenance.count("note") == 1);
  CHECK(m.provenance.at("note").find("\xE2\x88\x86t = 2 ms, \xC3\xA9") != std::string::npos);
  CHECK_NOTHROW(to_json(m).dump());
}
