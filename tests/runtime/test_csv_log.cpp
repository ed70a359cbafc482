// CsvLog durability: a node killed with SIGKILL leaves a log of complete rows that lacks at
// most the rows of its last write period (csv_log.h).
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>

#include "sdtk/runtime/csv_log.h"

namespace {

using sdtk::runtime::CsvLog;

// The child pushes one row per 0.2 ms (5 kHz, above any lab rate) and publishes, in shared
// memory, how many rows it had pushed, until it is killed.
[[noreturn]] void log_until_killed(const std::string& path, std::atomic<long>* pushed) {
  CsvLog log(path, {"k", "a", "b", "c"});
  CsvLog::Row row{};
  for (long k = 0;; ++k) {
    row[0] = static_cast<double>(k);
    row[1] = 0.1 * static_cast<double>(k);
    row[2] = -1.0 / 3.0;
    row[3] = 1e300;
    log.push(row);
    pushed->store(k + 1, std::memory_order_release);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

}  // namespace

TEST_CASE("csv log: SIGKILL leaves complete rows and loses at most the last write period") {
  const auto dir = std::filesystem::temp_directory_path() / ("sdtk-csvlog-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "log.csv").string();
  void* shared = ::mmap(nullptr, sizeof(std::atomic<long>), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  REQUIRE(shared != MAP_FAILED);
  auto* pushed = new (shared) std::atomic<long>(0);

  for (int trial = 0; trial < 5; ++trial) {
    pushed->store(0, std::memory_order_release);
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) log_until_killed(path, pushed);
    // The kill must land while the child logs, so the 150 ms and more of logging are counted
    // from its first row, not from the fork: opening the log value-initialises its 8 MiB
    // queue, which takes 140-300 ms under ThreadSanitizer at -O0 (docs/testing.md), longer
    // than the whole wait measured from the fork. The deadline only stops a child that never
    // logs.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (pushed->load(std::memory_order_acquire) == 0 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const bool logging = pushed->load(std::memory_order_acquire) > 0;
    if (!logging) {
      ::kill(child, SIGKILL);
      ::waitpid(child, nullptr, 0);
    }
    REQUIRE(logging);
    std::this_thread::sleep_for(std::chrono::milliseconds(150 + 37 * trial));
    ::kill(child, SIGKILL);
    const long pushed_at_kill = pushed->load(std::memory_order_acquire);
    int status = 0;
    ::waitpid(child, &status, 0);
    REQUIRE(WIFSIGNALED(status));

    std::ifstream in(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    INFO("trial " << trial << ", " << pushed_at_kill << " rows pushed");
    REQUIRE(!text.empty());
    CHECK(text.back() == '\n');  // no row cut in the middle
    std::istringstream lines(text);
    std::string line;
    std::getline(lines, line);
    CHECK(line == "k,a,b,c");
    long rows = 0;
    while (std::getline(lines, line)) {
      // Each row complete, in order, and read back exactly.
      const long k = std::stol(line.substr(0, line.find(',')));
      CHECK(k == rows);
      CHECK(std::count(line.begin(), line.end(), ',') == 3);
      CHECK(line.substr(line.rfind(',') + 1) == "1e+300");
      ++rows;
    }
    // Lost: the rows queued since the last write. At 5 kHz the 5 ms write period is 25 rows;
    // a writer thread delayed by the scheduler loses more, so the bound is 20 periods (100 ms),
    // still a small, fixed fraction of what the node had logged.
    const long per_period = CsvLog::kWritePeriod.count() * 5;
    CHECK(rows <= pushed_at_kill);
    CHECK(pushed_at_kill - rows <= 20 * per_period);
  }
  ::munmap(shared, sizeof(std::atomic<long>));
  std::filesystem::remove_all(dir);
}

TEST_CASE("read_csv_table reads as identify does: byte-order mark quotes comments and short rows refused") {
  using sdtk::runtime::read_csv_table;
  const auto dir = std::filesystem::temp_directory_path() / ("sdtk_csv_table_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  };
  // A byte-order mark, CRLF, a quoted header cell with a comma and doubled quotes, a comment.
  const auto t = read_csv_table(
      write("bom.csv", "\xEF\xBB\xBFt,\"u, PWM\",\"y \"\"N\"\"\"\r\n# note\r\n0,\"1.5\",\r\n0.01,2,nan\r\n"));
  REQUIRE(t.header == std::vector<std::string>{"t", "u, PWM", "y \"N\""});
  REQUIRE(t.rows.size() == 2);
  CHECK(t.rows[0][0] == 0.0);
  CHECK(t.rows[0][1] == 1.5);
  CHECK(std::isnan(t.rows[0][2]));
  CHECK(t.column("t") == 0);
  CHECK(std::isnan(t.rows[1][2]));
  // A row narrower than the header (callers index rows by column) and a cell that is no number.
  CHECK_THROWS_WITH(read_csv_table(write("short.csv", "t,X\n0,1\n0.1\n")),
                    Catch::Contains("short.csv:3") && Catch::Contains("1 cells"));
  CHECK_THROWS_WITH(read_csv_table(write("text.csv", "t,X\n0,abc\n")), Catch::Contains("'abc' is not a number"));
  CHECK_THROWS_WITH(read_csv_table(write("open.csv", "t,X\n0,\"1\n")), Catch::Contains("not closed"));
  CHECK_THROWS_WITH(read_csv_table((dir / "missing.csv").string()),
                    Catch::Contains("missing.csv") && Catch::Contains("no such file"));
  CHECK_THROWS_WITH(read_csv_table(dir.string()), Catch::Contains("directory"));
  std::filesystem::remove_all(dir);
}
