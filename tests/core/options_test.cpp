#include "handrig/core/options.h"

#include <gtest/gtest.h>

#include "handrig/core/hash.h"

namespace handrig {
namespace {

enum class Colour { kRed, kGreen };

}  // namespace

template <>
struct EnumNames<Colour> {
  static constexpr std::array<std::pair<Colour, const char*>, 2> kNames{
      {{Colour::kRed, "red"}, {Colour::kGreen, "green"}}};
};

namespace {

struct ToyOptions {
  int count = 3;
  double ratio = 0.25;
  bool on = true;
  std::string name = "x";
  Colour colour = Colour::kRed;
  void Describe(Fields& f) {
    f("count", count, "a count");
    f("ratio", ratio, "a ratio");
    f("on", on, "a switch");
    f("name", name, "a name");
    f("colour", colour, "a colour");
  }
};

TEST(Options, FieldsReadAndWriteTheStruct) {
  ToyOptions o;
  auto fields = FieldsOf(o);
  ASSERT_EQ(fields.size(), 5u);
  EXPECT_EQ(CanonicalText(fields), "count=3\nratio=0.25\non=true\nname=x\ncolour=red\n");
  fields[0].set("12");
  fields[1].set("1e-3");
  fields[2].set("no");
  fields[3].set("hello world");
  fields[4].set("green");
  EXPECT_EQ(o.count, 12);
  EXPECT_DOUBLE_EQ(o.ratio, 0.001);
  EXPECT_FALSE(o.on);
  EXPECT_EQ(o.name, "hello world");
  EXPECT_EQ(o.colour, Colour::kGreen);
  EXPECT_EQ(fields[4].type, "red|green");
  EXPECT_THROW(fields[0].set("3.5"), InputError);
  EXPECT_THROW(fields[1].set("nan"), InputError);
  EXPECT_THROW(fields[2].set("maybe"), InputError);
  EXPECT_THROW(fields[4].set("blue"), InputError);
  EXPECT_EQ(o.count, 12);
}

TEST(Options, FormatDoubleReadsBackExactly) {
  for (double v : {0.1, 1.0 / 3.0, 1e-12, 12345.678, 0.004}) {
    EXPECT_EQ(std::stod(FormatDouble(v)), v);
  }
  EXPECT_EQ(FormatDouble(0.004), "0.004");
}

TEST(Hash, KnownValuesAndSeparation) {
  // FNV-1a 64 of "a" is af63dc4c8601ec8c; Add() appends a 0xff separator.
  Hasher raw;
  raw.Add("a", 1);
  EXPECT_EQ(raw.hex(), "af63dc4c8601ec8c");
  EXPECT_NE(Hasher().Add("ab").Add("c").hex(), Hasher().Add("a").Add("bc").hex());
}

}  // namespace
}  // namespace handrig
