#pragma once
// The command line's strictness in one place (README "Limits and input rules"): numeric
// option validators that refuse NaN and Inf (CLI11's own Range and PositiveNumber let NaN
// through), rules for options that apply only in some cases, deprecated spellings, and
// output folders that a failed command removes again.
//
// Usage errors (an option that does not apply, a value out of range) exit 1 through
// CLI::ValidationError; file problems are InputError (exit 2) from the readers.
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace sdtk::cli {

/// A finite number (no NaN, no Inf).
CLI::Validator finite_number();
/// A finite number > 0.
CLI::Validator positive_number();
/// A finite number >= 0.
CLI::Validator non_negative_number();
/// A number > 0 or +inf (Bryson's rule: an unweighted state); NaN refused.
CLI::Validator positive_or_infinite();
/// A finite number in [lo, hi].
CLI::Validator number_between(double lo, double hi);

/// The largest DDS domain id: DDSI's port mapping (7400 + 250 d + ...) leaves 0..232, the
/// range the runtime configuration file takes too.
inline constexpr int kMaxDomainId = 232;

/// Rules about which options apply, checked before a command runs. Each refusal is a usage
/// error naming the option and saying why.
class OptionRules {
 public:
  explicit OptionRules(const CLI::App* command) : command_(command) {}

  /// `option` is refused unless `applies()` holds when the command runs; `why` completes
  /// "--option does not apply: ..." (e.g. "it is the prewarp frequency of --method prewarp").
  OptionRules& only_if(const std::string& option, std::function<bool()> applies, const std::string& why);
  /// `option` is refused when `other` is also given.
  OptionRules& excludes(const std::string& option, const std::string& other, const std::string& why);
  /// `option` is refused unless `other` is also given.
  OptionRules& needs(const std::string& option, const std::string& other, const std::string& why);
  /// True when `option` was given on the command line (any of its names).
  bool given(const std::string& option) const;
  /// Throws CLI::ValidationError for the first rule that is broken.
  void check() const;

 private:
  struct Rule {
    std::string option;
    std::function<bool()> applies;
    std::string why;
  };
  const CLI::App* command_;
  std::vector<Rule> rules_;
};

/// The command's callback, run only after `rules` accepted what was given.
std::function<void()> checked(std::shared_ptr<const OptionRules> rules, std::function<void()> run);

/// Prints the deprecation note when `old` (named `old_name`: a hidden option has no name in
/// CLI11) is used, and makes giving both `old` and `current` a usage error (without CLI11's
/// excludes, which would list the hidden name in --help).
void not_both(CLI::Option* old, const std::string& old_name, CLI::Option* current);

/// Adds `old_name` as a hidden, deprecated spelling of `current` storing into the same
/// variable; using it prints "sdtk: warning: OLD is deprecated, use CURRENT" on stderr.
/// Giving both is a usage error.
template <typename T>
CLI::Option* deprecated_alias(CLI::App* command, const std::string& old_name, CLI::Option* current, T& variable) {
  auto* old = command->add_option(old_name, variable, "deprecated spelling of " + current->get_name());
  old->group("");
  not_both(old, old_name, current);
  return old;
}

/// The folder of a command's outputs: `dir` when given, else a new temporary folder named
/// `prefix`XXXXXX. A folder this object created is removed again when it goes out of scope
/// before keep() (a failed command leaves nothing behind); a folder that existed is kept.
/// Throws InputError naming the folder when it cannot be created or is a file.
class OutputFolder {
 public:
  OutputFolder(const std::string& dir, const std::string& prefix);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::string& path() const { return path_; }
  /// The command succeeded: leave the folder.
  void keep() { created_ = false; }

 private:
  std::string path_;
  std::string top_;  ///< the outermost folder this created (parents included)
  bool created_ = false;
};

}  // namespace sdtk::cli
