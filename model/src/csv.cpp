#include "sdtk/model/csv.h"

#include <fmt/format.h>

#include <charconv>
#include <cstring>

#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

void split_plain(std::string_view line, std::vector<std::string_view>& cells) {
  cells.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

}  // namespace

CsvLineReader::CsvLineReader(std::ifstream in, const std::string& path)
    : in_(std::move(in)), path_(path), buffer_(1 << 16), limit_(input_limits().max_line_bytes) {}

bool CsvLineReader::next(std::string& line) {
  line.clear();
  while (true) {
    if (begin_ == end_ && !fill()) {
      if (line.empty() && at_end_) return false;
      break;
    }
    const char* start = buffer_.data() + begin_;
    const void* nl = std::memchr(start, '\n', end_ - begin_);
    const std::size_t take = nl ? static_cast<const char*>(nl) - start : end_ - begin_;
    if (static_cast<long>(line.size() + take) > limit_)
      throw InputError(
          fmt::format("{}:{}: line longer than {} bytes (limit SDTK_MAX_LINE_BYTES)", path_, number_ + 1, limit_));
    line.append(start, take);
    begin_ += take;
    if (nl) {
      ++begin_;
      break;
    }
  }
  ++number_;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (number_ == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 byte-order mark
  return true;
}

bool CsvLineReader::fill() {
  if (at_end_) return false;
  in_.read(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  begin_ = 0;
  end_ = static_cast<std::size_t>(in_.gcount());
  if (in_.bad()) throw InputError(fmt::format("{}: read error after line {}", path_, number_));
  if (end_ < buffer_.size()) at_end_ = true;
  return end_ > 0;
}

CsvReader::CsvReader(const std::string& path) : lines_(open_input_file(path), path), path_(path) {}

bool CsvReader::next(std::vector<std::string_view>& cells) {
  while (lines_.next(line_)) {
    first_line_ = lines_.number();
    const std::string_view t = trim(line_);
    if (t.empty() || t.front() == '#') continue;
    if (line_.find('"') == std::string::npos) split_plain(t, cells);
    else split_quoted(cells);
    return true;
  }
  return false;
}

void CsvReader::split_quoted(std::vector<std::string_view>& cells) {
  text_.clear();
  std::vector<std::pair<std::size_t, std::size_t>> spans;
  std::size_t cell_start = 0;
  bool quoted = false, was_quoted = false;
  std::size_t i = 0;
  while (true) {
    if (i == line_.size()) {
      if (!quoted) break;
      text_.push_back('\n');  // a line break inside quotes belongs to the cell
      if (!lines_.next(line_))
        throw InputError(
            fmt::format("{}:{}: a quoted cell is not closed before the end of the file", path_, first_line_));
      i = 0;
      continue;
    }
    const char c = line_[i++];
    if (quoted) {
      if (c != '"') text_.push_back(c);
      else if (i < line_.size() && line_[i] == '"') text_.push_back('"'), ++i;
      else quoted = false;
    } else if (c == '"') {
      quoted = was_quoted = true;
      if (!trim(std::string_view(text_).substr(cell_start)).empty())
        throw InputError(fmt::format("{}:{}: a quote inside an unquoted cell (RFC 4180: quote the whole cell)", path_,
                                     lines_.number()));
      text_.resize(cell_start);
    } else if (c == ',') {
      spans.emplace_back(cell_start, text_.size() - cell_start);
      cell_start = text_.size();
      was_quoted = false;
    } else if (!was_quoted || (c != ' ' && c != '\t')) {
      if (was_quoted) throw InputError(fmt::format("{}:{}: text after a closing quote", path_, lines_.number()));
      text_.push_back(c);
    }
  }
  spans.emplace_back(cell_start, text_.size() - cell_start);
  cells.clear();
  for (const auto& [from, size] : spans) cells.push_back(trim(std::string_view(text_).substr(from, size)));
}

bool parse_csv_number(std::string_view cell, double& x) {
  if (cell.empty()) return false;
  if (cell.front() == '+') cell.remove_prefix(1);
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), x);
  return ec == std::errc() && end == cell.data() + cell.size();
}

}  // namespace sdtk
