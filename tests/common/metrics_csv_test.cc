#include "services/common/metrics_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace msact {
namespace {

TEST(MetricsCsvTest, ARowReadsBackAsWritten) {
  const MetricsRow written{1200, "val", 0.25, 0.125, 0.5, 0.0625, 3600.5};
  const std::optional<MetricsRow> read = MetricsRow::Parse(written.Format());
  ASSERT_TRUE(read) << written.Format();
  EXPECT_EQ(read->step, 1200);
  EXPECT_EQ(read->split, "val");
  EXPECT_DOUBLE_EQ(read->total, 0.25);
  EXPECT_DOUBLE_EQ(read->reconstruction, 0.125);
  EXPECT_DOUBLE_EQ(read->kl, 0.5);
  EXPECT_DOUBLE_EQ(read->attention, 0.0625);
  EXPECT_DOUBLE_EQ(read->elapsed_s, 3600.5);
}

TEST(MetricsCsvTest, ANonFiniteLossIsARow) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::string line = MetricsRow{7, "train", std::nan(""), 0.5, inf, 0.25, 1}.Format();
  const std::optional<MetricsRow> read = MetricsRow::Parse(line);
  ASSERT_TRUE(read) << line;
  EXPECT_TRUE(std::isnan(read->total));
  EXPECT_EQ(read->kl, inf);
}

TEST(MetricsCsvTest, TheHeaderAndWhatIsNoWholeRowAreNoRows) {
  const std::string whole = MetricsRow{30, "train", 1, 2, 3, 4, 5}.Format();
  ASSERT_TRUE(MetricsRow::Parse(whole));
  EXPECT_FALSE(MetricsRow::Parse(MetricsRow::kHeader));
  EXPECT_FALSE(MetricsRow::Parse(""));
  // Every cut of a whole row, as a kill or a full disk leaves the last line.
  for (size_t length = 0; length < whole.size(); ++length) {
    const std::string cut = whole.substr(0, length);
    EXPECT_FALSE(MetricsRow::Parse(cut)) << cut;
  }
  for (const char* line :
       {"30,train,1,2,3,4,5,", "30,train,1,2,3,4,5,6", "30,test,1,2,3,4,5", "3x,train,1,2,3,4,5",
        "30,val,1,two,3,4,5", "30,val,1,2,3,4,5s", ",val,1,2,3,4,5", "30,val,,2,3,4,5"}) {
    EXPECT_FALSE(MetricsRow::Parse(line)) << line;
  }
}

TEST(MetricsCsvTest, AFileReadsAsItsWholeRowsAndNotItsUnfinishedLastLine) {
  const MetricsRow first{10, "train", 1, 2, 3, 4, 5.5}, second{10, "val", 6, 7, 8, 9, 12.25};
  std::istringstream csv(std::string(MetricsRow::kHeader) + "\n" + first.Format() + "\n" +
                         "10,val,junk\n" + second.Format() + "\n" +
                         "20,train,1,2,3,4,1");  // of "...,17.75", no newline yet
  const std::vector<MetricsRow> rows = MetricsRow::ReadAll(csv);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].Format(), first.Format());
  EXPECT_EQ(rows[1].Format(), second.Format());
}

}  // namespace
}  // namespace msact
