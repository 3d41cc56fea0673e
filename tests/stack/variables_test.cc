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
