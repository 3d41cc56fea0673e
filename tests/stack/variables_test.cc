#include "services/stack/variables.h"

#include <gtest/gtest.h>

#include <map>

namespace msact::stack {
namespace {

class StackVariablesTest : public ::testing::Test {
 protected:
  std::string Expand(const std::string& text) {
    return ExpandVariables(text, [this](const std::string& name) -> std::optional<std::string> {
      const auto it = values_.find(name);
      if (it == values_.end()) return std::nullopt;
      return it->second;
    });
  }
  std::map<std::string, std::string> values_ = {
      {"ROOT", "/opt/msact"}, {"EMPTY", ""}, {"SPACED", "a b"}};
};

TEST_F(StackVariablesTest, PlainTextIsUnchanged) {
  EXPECT_EQ(Expand("msact-sim run"), "msact-sim run");
}

TEST_F(StackVariablesTest, ExpandsSetVariables) {
  EXPECT_EQ(Expand("${ROOT}/config/x.json"), "/opt/msact/config/x.json");
  EXPECT_EQ(Expand("${ROOT}${ROOT}"), "/opt/msact/opt/msact");
  EXPECT_EQ(Expand("${SPACED}"), "a b");
}

TEST_F(StackVariablesTest, DefaultWhenUnsetOrEmptyAndDefaultsNest) {
  EXPECT_EQ(Expand("${CHECKPOINT:-runs/final}"), "runs/final");
  EXPECT_EQ(Expand("${EMPTY:-fallback}"), "fallback");
  EXPECT_EQ(Expand("${ROOT:-unused}"), "/opt/msact");
  EXPECT_EQ(Expand("${CHECKPOINT:-${ROOT}/quickstart}"), "/opt/msact/quickstart");
  EXPECT_EQ(Expand("${A:-${B:-deep}}"), "deep");
  EXPECT_EQ(Expand("${A:-}"), "");
}

TEST_F(StackVariablesTest, NestingAndSizeAreBoundedSoAHostileFileCostsNoMemory) {
  // 120 KB of nested defaults once needed over 2 GB: now a quick, short error.
  std::string nested;
  for (int i = 0; i < 10'000; ++i) nested += "${A:-";
  nested += "x";
  for (int i = 0; i < 10'000; ++i) nested += "}";
  try {
    Expand(nested);
    FAIL() << "expanded 10,000 nested defaults";
  } catch (const SubstitutionError& error) {
    EXPECT_NE(std::string(error.what()).find("nested deeper than 16"), std::string::npos);
    EXPECT_LT(std::string(error.what()).size(), 300u) << "the message quotes an excerpt";
  }
  std::string sixteen = "x";
  for (int i = 0; i < 16; ++i) sixteen = "${A:-" + sixteen + "}";
  EXPECT_EQ(Expand(sixteen), "x");
  // A value that expands past 1 MiB (a variable of 64 KiB used 20 times).
  values_["BIG"] = std::string(64 * 1024, 'b');
  std::string many;
  for (int i = 0; i < 20; ++i) many += "${BIG}";
  EXPECT_THROW(Expand(many), SubstitutionError);
  EXPECT_THROW(Expand(std::string(2 << 20, 'a')), SubstitutionError);
}

TEST_F(StackVariablesTest, DoubleDollarIsALiteralDollar) {
  EXPECT_EQ(Expand("cost $$5"), "cost $5");
}

TEST_F(StackVariablesTest, UnsetWithoutDefaultIsAnErrorNamingIt) {
  try {
    Expand("--checkpoint ${MSACT_CHECKPOINT}");
    FAIL() << "no error";
  } catch (const UnsetVariableError& error) {
    EXPECT_NE(std::string(error.what()).find("MSACT_CHECKPOINT is not set"), std::string::npos);
  }
}

TEST_F(StackVariablesTest, MalformedReferencesAreErrors) {
  EXPECT_THROW(Expand("$HOME/x"), SubstitutionError);  // sh would expand it: caught instead
  EXPECT_THROW(Expand("${ROOT"), SubstitutionError);
  EXPECT_THROW(Expand("${1X}"), SubstitutionError);
  EXPECT_THROW(Expand("${ROOT:default}"), SubstitutionError);
  EXPECT_THROW(Expand("trailing $"), SubstitutionError);
  try {
    Expand("${ROOT");
  } catch (const UnsetVariableError&) {
    FAIL() << "a syntax error is not an unset variable";
  } catch (const SubstitutionError&) {
  }
}

}  // namespace
}  // namespace msact::stack
