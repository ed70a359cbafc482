#include "sdtk/runtime/csv_log.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include "sdtk/model/error.h"

namespace sdtk::runtime {

CsvLog::CsvLog(const std::string& path, std::vector<std::string> header, std::size_t capacity_rows)
    : path_(path), columns_(header.size()), ring_(capacity_rows) {
  if (columns_ == 0 || columns_ > kMaxColumns)
    throw InputError(fmt::format("{}: a log has 1 to {} columns, not {}", path, kMaxColumns, columns_));
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) throw InputError(fmt::format("{}: cannot open the log for writing", path));
  fmt::print(file_, "{}\n", fmt::join(header, ","));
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
  fmt::memory_buffer line;
  auto tail = tail_.load(std::memory_order_relaxed);
  const auto head = head_.load(std::memory_order_acquire);
  if (tail == head) return;
  for (; tail != head; ++tail) {
    const Row& row = ring_[tail % ring_.size()];
    line.clear();
    for (std::size_t c = 0; c < columns_; ++c) {
      if (c) line.push_back(',');
      fmt::format_to(std::back_inserter(line), "{}", row[c]);
    }
    line.push_back('\n');
    if (std::fwrite(line.data(), 1, line.size(), file_) != line.size()) write_failed_ = true;
    tail_.store(tail + 1, std::memory_order_release);
  }
  std::fflush(file_);  // complete rows on disk within ~5 ms: a running flight can be followed
}

void CsvLog::write_loop() {
  while (!stop_.load(std::memory_order_acquire)) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  drain();
}

void CsvLog::close() {
  if (!file_) return;
  stop_.store(true, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
  const bool failed = write_failed_ || std::fclose(file_) != 0;
  file_ = nullptr;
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
