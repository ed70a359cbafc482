#include "cli_checks.h"

#include <fmt/format.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>

#include "sdtk/model/error.h"

namespace sdtk::cli {
namespace {

namespace fs = std::filesystem;

// The text of one value as CLI11 will convert it; "" when it is a finite number satisfying
// `ok`, else the refusal.
CLI::Validator number_check(const std::string& description, std::function<bool(double)> ok) {
  return CLI::Validator(
      [description, ok](std::string& text) -> std::string {
        double x = 0;
        std::size_t used = 0;
        try {
          x = std::stod(text, &used);
        } catch (const std::exception&) {
          return fmt::format("'{}' is not a number", text);
        }
        if (used != text.size()) return fmt::format("'{}' is not a number", text);
        if (!std::isfinite(x)) return fmt::format("{} is not finite; give {}", text, description);
        if (!ok(x)) return fmt::format("{} is out of range; give {}", text, description);
        return {};
      },
      description);
}

}  // namespace

CLI::Validator finite_number() {
  return number_check("a finite number", [](double) { return true; });
}
CLI::Validator positive_number() {
  return number_check("a number > 0", [](double x) { return x > 0; });
}
CLI::Validator non_negative_number() {
  return number_check("a number >= 0", [](double x) { return x >= 0; });
}
CLI::Validator positive_or_infinite() {
  const std::string description = "a number > 0 or inf";
  return CLI::Validator(
      [description](std::string& text) -> std::string {
        if (text == "inf" || text == "+inf") return {};
        return number_check(description, [](double x) { return x > 0; })(text);
      },
      description);
}
CLI::Validator number_between(double lo, double hi) {
  return number_check(fmt::format("a number in [{}, {}]", lo, hi), [lo, hi](double x) { return x >= lo && x <= hi; });
}

OptionRules& OptionRules::only_if(const std::string& option, std::function<bool()> applies, const std::string& why) {
  command_->get_option(option);  // throws OptionNotFound at registration for a misspelt rule
  rules_.push_back({option, std::move(applies), why});
  return *this;
}

OptionRules& OptionRules::excludes(const std::string& option, const std::string& other, const std::string& why) {
  command_->get_option(other);
  return only_if(
      option, [this, other] { return !given(other); },
      fmt::format("it cannot be combined with {}{}", other, why.empty() ? "" : ": " + why));
}

OptionRules& OptionRules::needs(const std::string& option, const std::string& other, const std::string& why) {
  command_->get_option(other);
  return only_if(
      option, [this, other] { return given(other); },
      fmt::format("it needs {}{}", other, why.empty() ? "" : ": " + why));
}

bool OptionRules::given(const std::string& option) const { return command_->get_option(option)->count() > 0; }

void OptionRules::check() const {
  for (const Rule& r : rules_)
    if (given(r.option) && !r.applies())
      throw CLI::ValidationError(r.option, fmt::format("does not apply here: {}", r.why));
}

std::function<void()> checked(std::shared_ptr<const OptionRules> rules, std::function<void()> run) {
  return [rules = std::move(rules), run = std::move(run)] {
    rules->check();
    run();
  };
}

void not_both(CLI::Option* old, const std::string& old_name, CLI::Option* current) {
  const std::string now = current->get_name();
  old->check(CLI::Validator(
      [old_name, now, current](std::string&) -> std::string {
        if (current->count() > 0) return fmt::format("give {} only (it replaces {})", now, old_name);
        fmt::print(stderr, "sdtk: warning: {} is deprecated and will be removed; use {}\n", old_name, now);
        return {};
      },
      ""));
  current->check(CLI::Validator(
      [old_name, now, old](std::string&) -> std::string {
        return old->count() > 0 ? fmt::format("give {} only (it replaces {})", now, old_name) : std::string{};
      },
      ""));
}

OutputFolder::OutputFolder(const std::string& dir, const std::string& prefix) {
  std::error_code ec;
  if (dir.empty()) {
    std::string tmpl = (fs::temp_directory_path() / (prefix + "XXXXXX")).string();
    if (!mkdtemp(tmpl.data())) throw Error(fmt::format("cannot create a temporary folder {}", tmpl));
    path_ = tmpl;
    created_ = true;
    return;
  }
  path_ = dir;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InputError(fmt::format("{}: exists and is not a folder", dir));
    return;
  }
  // Remember the outermost folder this creates, so that a failure removes all of it.
  fs::path top = fs::absolute(dir, ec);
  while (top.has_parent_path() && top.parent_path() != top && !fs::exists(top.parent_path(), ec))
    top = top.parent_path();
  if (!fs::create_directories(dir, ec) || ec)
    throw InputError(fmt::format("{}: cannot create the folder: {}", dir, ec ? ec.message() : "unknown error"));
  path_ = dir;
  created_ = true;
  top_ = top.string();
}

OutputFolder::~OutputFolder() {
  if (!created_) return;
  std::error_code ec;
  fs::remove_all(top_.empty() ? path_ : top_, ec);
}

}  // namespace sdtk::cli
