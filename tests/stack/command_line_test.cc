#include "services/stack/command_line.h"

#include <gtest/gtest.h>

namespace msact::stack {
namespace {

using Words = std::vector<std::string>;

TEST(StackCommandLineTest, SplitsOnBlanksAndNewlines) {
  EXPECT_EQ(SplitCommandLine("  msact-sim run\n  --mode\trealtime \n"),
            (Words{"msact-sim", "run", "--mode", "realtime"}));
  EXPECT_TRUE(SplitCommandLine("   ").empty());
}

TEST(StackCommandLineTest, QuotesAndEscapesKeepWordsTogether) {
  EXPECT_EQ(SplitCommandLine("a 'b c' \"d \\\"e\\\" \\$f\" g\\ h ''"),
            (Words{"a", "b c", "d \"e\" $f", "g h", ""}));
  EXPECT_EQ(SplitCommandLine("--out='x y'/z"), (Words{"--out=x y/z"}));
  EXPECT_EQ(SplitCommandLine("'a\\b'"), (Words{"a\\b"}));  // literal inside single quotes
}

TEST(StackCommandLineTest, UnterminatedQuotesAreErrors) {
  EXPECT_THROW(SplitCommandLine("a 'b"), CommandLineError);
  EXPECT_THROW(SplitCommandLine("a \"b"), CommandLineError);
  EXPECT_THROW(SplitCommandLine("a \\"), CommandLineError);
}

TEST(StackCommandLineTest, JoinQuotesWhatNeedsIt) {
  const Words words = {"msact-sim", "--out", "my dir", "it's", "", "a=b,c"};
  const std::string joined = JoinCommandLine(words);
  EXPECT_EQ(joined, "msact-sim --out 'my dir' 'it'\\''s' '' a=b,c");
  // What is printed splits back into the same words.
  EXPECT_EQ(SplitCommandLine(joined), words);
}

}  // namespace
}  // namespace msact::stack
