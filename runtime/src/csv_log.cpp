#include "sdtk/runtime/csv_log.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cmath>

#include "sdtk/model/csv.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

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

// The identify log reader's CSV layer (model/csv.h: streamed, RFC 4180 quotes, byte-order
// mark), so that a log read back here and one given to identify are read alike.
CsvTable read_csv_table(const std::string& path) {
  CsvReader records(path);
  CsvTable t;
  std::vector<std::string_view> cells;
  if (!records.next(cells)) throw InputError(fmt::format("{}: empty log", path));
  for (auto c : cells) t.header.emplace_back(c);
  const long max_rows = input_limits().max_log_rows;
  while (records.next(cells)) {
    if (static_cast<long>(t.rows.size()) >= max_rows)
      throw InputError(
          fmt::format("{}:{}: more than {} data rows (limit SDTK_MAX_LOG_ROWS)", path, records.line(), max_rows));
    // Every row as wide as the header: callers index rows by column().
    if (cells.size() != t.header.size())
      throw InputError(
          fmt::format("{}:{}: {} cells, the header has {}", path, records.line(), cells.size(), t.header.size()));
    std::vector<double> row;
    row.reserve(cells.size());
    for (std::size_t col = 0; col < cells.size(); ++col) {
      double v = std::nan("");
      if (!cells[col].empty() && !parse_csv_number(cells[col], v))
        throw InputError(
            fmt::format("{}: line {}, column {}: '{}' is not a number", path, records.line(), col + 1, cells[col]));
      row.push_back(v);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace sdtk::runtime
