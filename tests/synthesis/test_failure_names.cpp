// The name tables of the synthesis failures (RiccatiFailure, H2Failure): every enumerator
// named once, in order, and each name parsing back to its enumerator (enum_names.h). The
// names are in messages and the Python module's NumericalError.failure, so a few are pinned.
#include <catch2/catch.hpp>

#include <set>
#include <string>

#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/riccati.h"

using namespace sdtk;

namespace {

// Every entry i of `table` names enumerator i (the enumerators are 0 .. last), the names are
// distinct and parse back; returns the names.
template <class E, std::size_t N>
std::set<std::string> check_round_trip(const EnumNames<E, N>& table, E last) {
  REQUIRE(table.size() == static_cast<std::size_t>(last) + 1);
  std::set<std::string> names;
  for (std::size_t i = 0; i < table.size(); ++i) {
    const auto f = static_cast<E>(i);
    CHECK(table[i].value == f);
    CHECK(parse_enum(table, to_string(f), "failure") == f);
    names.insert(to_string(f));
  }
  CHECK(names.size() == table.size());
  return names;
}

}  // namespace

TEST_CASE("Riccati failure names: every enumerator once in the table and each name parses back", "[riccati]") {
  const auto names = check_round_trip(kRiccatiFailureNames, RiccatiFailure::kIllConditioned);
  CHECK(names.count("not stabilizable") == 1);
  CHECK(std::string(to_string(RiccatiFailure::kSingularClosedLoopR)) == "R + B'XB singular");
  CHECK(std::string(to_string(RiccatiFailure::kIllConditioned)) == "ill-conditioned");
  CHECK(std::string(to_string(static_cast<RiccatiFailure>(99))) == "?");
  CHECK_THROWS_AS(parse_enum(kRiccatiFailureNames, "Not stabilizable", "failure"), InputError);
  CHECK_THROWS_WITH(parse_enum(kRiccatiFailureNames, "singular", "failure"),
                    Catch::StartsWith("failure 'singular' is not one of dimension mismatch, non-finite data, "));
}

TEST_CASE("H2 failure names: every assumption once in the table and each name parses back", "[h2]") {
  check_round_trip(kH2FailureNames, H2Failure::kSensorZeroOnBoundary);
  // Each name starts with its assumption's number (the messages' first words).
  for (const auto& e : kH2FailureNames)
    CHECK_THAT(e.name, Catch::StartsWith("assumption " + std::to_string(assumption_number(e.value)) + ": "));
  CHECK(std::string(to_string(H2Failure::kNotDetectable)) == "assumption 3: (C2, A) not detectable");
  CHECK_THROWS_WITH(parse_enum(kH2FailureNames, "assumption 2", "failure"),
                    Catch::StartsWith("failure 'assumption 2' is not one of assumption 1: D11 != 0"));
}
