#pragma once
// A CSV log written by its own thread. The control thread only copies a fixed-size row into
// a bounded single-producer/single-consumer queue (no lock, no allocation, no system call);
// the writer thread formats the rows (shortest round-trip decimal, so values read back
// exactly) with a header row, as `sdtk identify` reads CSV logs. Every kWritePeriod the
// writer puts all queued rows into the file with one write(2) of whole lines: a node killed
// (SIGKILL) leaves a log of complete rows that lacks at most the rows of its last period.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace sdtk::runtime {

class CsvLog {
 public:
  static constexpr std::size_t kMaxColumns = 32;
  /// How often the writer thread empties the queue into the file.
  static constexpr std::chrono::milliseconds kWritePeriod{5};
  using Row = std::array<double, kMaxColumns>;

  /// Opens `path` and writes the header. Throws InputError when the file cannot be opened
  /// or there are more than kMaxColumns columns.
  CsvLog(const std::string& path, std::vector<std::string> header, std::size_t capacity_rows = 1 << 15);
  ~CsvLog();
  CsvLog(const CsvLog&) = delete;
  CsvLog& operator=(const CsvLog&) = delete;

  std::size_t columns() const { return columns_; }
  /// Queues one row (the first columns() entries of `row`). Never blocks: when the queue is
  /// full the row is dropped and counted. Only one thread may push.
  void push(const Row& row) noexcept;
  /// Rows dropped because the writer fell behind.
  std::size_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  /// Writes what is queued, stops the writer thread and closes the file; throws InputError
  /// naming the file when a write failed. Called by the destructor (which does not throw).
  void close();

 private:
  void drain();
  void write_loop();
  void write_all(const char* data, std::size_t size);

  std::string path_;
  std::size_t columns_;
  std::vector<Row> ring_;
  std::atomic<std::size_t> head_{0}, tail_{0};  // written by push, resp. by the writer
  std::atomic<std::size_t> dropped_{0};
  std::atomic<bool> stop_{false};
  int fd_ = -1;
  bool write_failed_ = false;
  std::thread writer_;
};

/// A CSV log read back (the demo's report, tests): header names and rows of numbers.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  /// Index of the column `name`; throws InputError naming the file's columns otherwise.
  int column(const std::string& name) const;
};

/// Reads a CSV file with a header row, streamed and in identify's CSV dialect (model/csv.h:
/// RFC 4180 quotes, byte-order mark, '#' comments); empty cells and "nan" read as NaN.
/// Throws InputError naming the file when it cannot be read (open_input_file), is empty, a
/// row is not as wide as the header, a cell is not a number (with the line and column), or
/// it has more than InputLimits::max_log_rows rows.
CsvTable read_csv_table(const std::string& path);

}  // namespace sdtk::runtime
