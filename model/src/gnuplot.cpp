#include "sdtk/model/gnuplot.h"

#include <fmt/format.h>

#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>

#include "sdtk/model/error.h"

namespace sdtk {

namespace {

// A path for the shell, in single quotes.
std::string shell_quoted(const std::string& text) {
  std::string q = "'";
  for (char c : text) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

void run_gnuplot(const std::string& dir, const std::string& script, const std::string& log) {
  const std::string cmd =
      fmt::format("cd {} && gnuplot {} 2> {}", shell_quoted(dir), shell_quoted(script), shell_quoted(log));
  if (std::system(cmd.c_str()) == 0) return;
  // gnuplot's message ends the log: its last lines say what failed.
  const std::string path = (std::filesystem::path(dir) / log).string();
  std::ifstream in(path);
  std::deque<std::string> last;
  for (std::string line; std::getline(in, line);) {
    last.push_back(line);
    if (last.size() > 3) last.pop_front();
  }
  std::string tail;
  for (const auto& l : last) tail += "\n  " + l;
  throw Error(fmt::format("gnuplot failed; see {}{}", path, tail));
}

std::string gnuplot_quoted(const std::string& text) {
  std::string q = "'";
  for (char c : text) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

std::string gnuplot_text(const std::string& text) {
  std::string q = "\"";
  for (char c : text)
    q += c == '\n' ? std::string("\\n") : c == '"' || c == '\\' ? std::string("\\") + c : std::string(1, c);
  return q + "\"";
}

}  // namespace sdtk
