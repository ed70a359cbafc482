// The enum <-> name tables (enum_names.h).
#include <catch2/catch.hpp>

#include "sdtk/model/enum_names.h"

namespace {

enum class Fruit { kApple, kPear, kQuince };
constexpr sdtk::EnumNames<Fruit, 3> kFruitNames{
    {{Fruit::kApple, "apple"}, {Fruit::kPear, "pear"}, {Fruit::kQuince, "quince"}}};

}  // namespace

TEST_CASE("enum names: both directions agree for every entry and the error lists the valid names") {
  for (const auto& e : kFruitNames) CHECK(sdtk::parse_enum(kFruitNames, e.name, "--fruit") == e.value);
  static_assert(std::string_view(sdtk::enum_name(kFruitNames, Fruit::kPear)) == "pear");  // usable at compile time
  CHECK(std::string(sdtk::enum_name(kFruitNames, static_cast<Fruit>(7))) == "?");
  CHECK(sdtk::enum_name_list(kFruitNames) == "apple, pear, quince");
  CHECK_THROWS_AS(sdtk::parse_enum(kFruitNames, "Apple", "--fruit"), sdtk::InputError);  // exact spelling only
  CHECK_THROWS_WITH(sdtk::parse_enum(kFruitNames, "fig", "--fruit"), "--fruit 'fig' is not one of apple, pear, quince");
  CHECK_THROWS_AS(sdtk::parse_enum(kFruitNames, "", "--fruit"), sdtk::InputError);
}
