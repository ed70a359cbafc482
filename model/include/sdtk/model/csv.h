#pragma once
// Reading CSV files as sdtk's logs are written and as users' tools write them: RFC 4180 (a
// cell in double quotes may hold commas, doubled quotes "" and line breaks), "\n" or "\r\n"
// line ends, a UTF-8 byte-order mark, '#' comment lines and empty lines skipped, spaces
// around a cell dropped. The file is read in blocks, never held whole, so a log of millions
// of rows costs only its rows; each line is at most InputLimits::max_line_bytes long.
// Used by identify's log reader and by the runtime's read_csv_table.
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace sdtk {

/// Physical lines of a file read in blocks, without the line end and (line 1) the UTF-8
/// byte-order mark. Throws InputError naming the path and line for a line over
/// InputLimits::max_line_bytes or a read error.
class CsvLineReader {
 public:
  /// `path` names the file in messages; it must outlive the reader.
  CsvLineReader(std::ifstream in, const std::string& path);
  /// The next line into `line`; false at the end of the file.
  bool next(std::string& line);
  /// 1-based number of the line last returned.
  int number() const { return number_; }

 private:
  bool fill();

  std::ifstream in_;
  const std::string& path_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0, end_ = 0;
  bool at_end_ = false;
  int number_ = 0;
  long limit_;
};

/// The records of a CSV file (see the top of this file).
class CsvReader {
 public:
  /// Opens `path` (open_input_file: InputError naming it when it is missing, a directory or
  /// unreadable); `path` must outlive the reader.
  explicit CsvReader(const std::string& path);
  /// The next record that is not empty or a '#' comment into `cells` (views valid until
  /// the next call); false at the end of the file. Throws InputError naming the file and
  /// line for a quote inside an unquoted cell, text after a closing quote, or a quoted
  /// cell not closed before the end of the file.
  bool next(std::vector<std::string_view>& cells);
  /// Line on which the last record starts.
  int line() const { return first_line_; }

 private:
  void split_quoted(std::vector<std::string_view>& cells);

  CsvLineReader lines_;
  const std::string& path_;
  std::string line_, text_;
  int first_line_ = 0;
};

/// Parses a whole cell as a double (a leading '+' allowed; "nan" and "inf" parse, callers
/// decide about them). False for anything else, an empty cell included.
bool parse_csv_number(std::string_view cell, double& x);

}  // namespace sdtk
