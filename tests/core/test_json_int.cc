// core/json_int.h: integers read from JSON are checked, never cast blindly.
#include "core/json_int.h"

#include <gtest/gtest.h>

#include <limits>

namespace facerig {
namespace {

using nlohmann::json;

TEST(JsonInt, AcceptsIntegerValuedNumbersWithinInt) {
  EXPECT_EQ(JsonInt(json(3)), 3);
  EXPECT_EQ(JsonInt(json(-2)), -2);
  EXPECT_EQ(JsonInt(json(3.0)), 3);
  EXPECT_EQ(JsonInt(json::parse("7")), 7);  // parsed as unsigned
  EXPECT_EQ(JsonInt(json(std::numeric_limits<int>::max())), std::numeric_limits<int>::max());
  EXPECT_EQ(JsonInt(json(std::numeric_limits<int>::min())), std::numeric_limits<int>::min());
}

TEST(JsonInt, RefusesWhatACastWouldMangle) {
  for (const char* text : {"3.5", "1.6e88", "-1e300", "4294967301", "2147483648", "-2147483649",
                           "18446744073709551615", "\"3\"", "null", "true", "[1]"}) {
    EXPECT_THROW(JsonInt(json::parse(text)), json::type_error) << text;
  }
  try {
    JsonInt(json::parse("4294967301"));
    FAIL();
  } catch (const json::type_error& e) {
    EXPECT_NE(std::string(e.what()).find("expected an integer"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4294967301"), std::string::npos) << e.what();
  }
}

TEST(JsonInt, VectorsAndDefaults) {
  EXPECT_EQ(JsonIntVector(json::parse("[1, 2.0, -3]")), (std::vector<int>{1, 2, -3}));
  EXPECT_TRUE(JsonIntVector(json::array()).empty());
  EXPECT_THROW(JsonIntVector(json::parse("[1, 1e20]")), json::type_error);
  EXPECT_THROW(JsonIntVector(json::parse("{\"a\": 1}")), json::type_error);
  const json obj = json::parse(R"({"vertices": 12, "bad": 0.5})");
  EXPECT_EQ(JsonIntValue(obj, "vertices", 0), 12);
  EXPECT_EQ(JsonIntValue(obj, "missing", 42), 42);
  EXPECT_THROW(JsonIntValue(obj, "bad", 0), json::type_error);
}

TEST(JsonSize, NonNegativeWithinJsonsExactRange) {
  EXPECT_EQ(JsonSize(json(0)), 0);
  EXPECT_EQ(JsonSize(json(1LL << 40)), 1LL << 40);
  EXPECT_EQ(JsonSize(json(1LL << 53)), 1LL << 53);
  for (const char* text : {"-1", "9007199254740993", "1e300", "0.5", "\"8\""})
    EXPECT_THROW(JsonSize(json::parse(text)), json::type_error) << text;
}

}  // namespace
}  // namespace facerig
