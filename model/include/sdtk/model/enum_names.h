#pragma once
// One name table per enum, and the two directions through it: an enum that is written to a
// file, a log, JSON or read from the command line declares
//
//   inline constexpr EnumNames<Loss, 3> kLossNames{{{Loss::kSquared, "squared"}, ...}};
//
// beside itself; to_string is enum_name(kLossNames, v) and the parser parse_enum(kLossNames,
// text, "--loss"), whose InputError lists the valid names. The names are the documented
// spellings (--json values, CLI options): changing one is an interface change.
#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "sdtk/model/error.h"

namespace sdtk {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

template <class E, std::size_t N>
using EnumNames = std::array<EnumName<E>, N>;

/// The name of `value`; "?" for a value the table does not list (a cast out of range).
template <class E, std::size_t N>
constexpr const char* enum_name(const EnumNames<E, N>& table, E value) {
  for (const auto& e : table)
    if (e.value == value) return e.name;
  return "?";
}

/// The names in table order, "a, b, c" (for messages and help texts).
template <class E, std::size_t N>
std::string enum_name_list(const EnumNames<E, N>& table) {
  std::string list;
  for (const auto& e : table) list += (list.empty() ? "" : ", ") + std::string(e.name);
  return list;
}

/// The names in table order, as a list (CLI11's IsMember checks of the options they name).
template <class E, std::size_t N>
std::vector<std::string> enum_name_strings(const EnumNames<E, N>& table) {
  std::vector<std::string> names;
  for (const auto& e : table) names.emplace_back(e.name);
  return names;
}

/// The value named `text`. Throws InputError "<what> '<text>' is not one of <names>" for
/// any other text (`what` names the option, key or field, with its file when there is one).
template <class E, std::size_t N>
E parse_enum(const EnumNames<E, N>& table, std::string_view text, std::string_view what) {
  for (const auto& e : table)
    if (text == e.name) return e.value;
  throw InputError(std::string(what) + " '" + std::string(text) + "' is not one of " + enum_name_list(table));
}

}  // namespace sdtk
