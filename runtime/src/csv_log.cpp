#include "sdtk/runtime/csv_log.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cmath>
#include <fstream>
#include <sstream>

#include "sdtk/model/error.h"

namespace sdtk::runtime {

CsvLog::CsvLog(const std::string& path, std::vector<std::string> header, std::size_t capacity_rows)
    : path_(path), columns_(header.size()), ring_(capacity_rows) {
  if (columns_ == 0 || columns_ > kMaxColumns)
    throw InputError(fmt::format("{}: a log has 1 to {} columns, not {}", path, kMaxColumns, columns_));
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(fmt::format("{}: cannot open the log for writing: {}", path, std::strerror(errno)));
  const std::string first = fmt::format("{}\n", fmt::join(header, ","));
  write_all(first.data(), first.size());
  writer_ = std::thread([this] { write_loop(); });
}

CsvLog::~CsvLog() {
  try {
    close();
  } catch (const std::exception& e) {
    fmt::print(stderr, "sdtk: {}\n", e.what());
  }
}

void CsvLog::push(const Row& row) noexcept {
  const auto head = head_.load(std::memory_order_relaxed);
  if (head - tail_.load(std::memory_order_acquire) >= ring_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ring_[head % ring_.size()] = row;
  head_.store(head + 1, std::memory_order_release);
}

void CsvLog::drain() {
  // All queued rows go to the file in one write(2) of whole lines, without stdio buffering:
  // a process killed at any instant leaves only complete rows, and loses at most the rows
  // of the last write period (kWritePeriod) still queued.
  fmt::memory_buffer batch;
  auto tail = tail_.load(std::memory_order_relaxed);
  const auto head = head_.load(std::memory_order_acquire);
  if (tail == head) return;
  for (; tail != head; ++tail) {
    const Row& row = ring_[tail % ring_.size()];
    for (std::size_t c = 0; c < columns_; ++c) {
      if (c) batch.push_back(',');
      fmt::format_to(std::back_inserter(batch), "{}", row[c]);
    }
    batch.push_back('\n');
  }
  tail_.store(tail, std::memory_order_release);
  write_all(batch.data(), batch.size());
}

void CsvLog::write_all(const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      write_failed_ = true;
      return;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

void CsvLog::write_loop() {
  while (!stop_.load(std::memory_order_acquire)) {
    drain();
    std::this_thread::sleep_for(kWritePeriod);
  }
  drain();
}

void CsvLog::close() {
  if (fd_ < 0) return;
  stop_.store(true, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
  const bool failed = write_failed_ || ::close(fd_) != 0;
  fd_ = -1;
  if (failed) throw InputError(fmt::format("{}: writing the log failed", path_));
}

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  throw InputError(fmt::format("log has no column '{}' (columns: {})", name, fmt::join(header, ", ")));
}

CsvTable read_csv_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot open the log", path));
  CsvTable t;
  std::string line;
  if (!std::getline(in, line)) throw InputError(fmt::format("{}: empty log", path));
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) t.header.push_back(h);
  for (int number = 2; std::getline(in, line); ++number) {
    std::vector<double> row;
    std::stringstream rs(line);
    int col = 1;
    for (std::string cell; std::getline(rs, cell, ','); ++col) {
      char* end = nullptr;
      const double v = cell.empty() ? std::nan("") : std::strtod(cell.c_str(), &end);
      if (!cell.empty() && *end != '\0')
        throw InputError(fmt::format("{}: line {}, column {}: '{}' is not a number", path, number, col, cell));
      row.push_back(v);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace sdtk::runtime
