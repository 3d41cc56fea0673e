#include "services/experiment/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "services/common/metrics_csv.h"
#include "services/common/statistics.h"
#include "services/experiment/experiment_runner.h"
#include "tests/experiment/protocol_fixture.h"

namespace msact::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class ReportTest : public testing::ProtocolFixture {
 protected:
  void SetUp() override {
    ProtocolFixture::SetUp();
    protocol_ = Parse(kProtocolText);
  }

  // Marks evaluation `id` done (or only started) with `successes` per stage of 10 episodes.
  void Evaluated(const std::string& id, const std::vector<int>& successes, bool complete = true) {
    AdoptStage(protocol_, id, complete);
    json summary;
    summary["episodes"] = 10;
    summary["mean_response_ms"] = 12.5;
    const char* names[] = {"touch", "lift", "transfer"};
    for (size_t i = 0; i < successes.size(); ++i) {
      summary["stages"].push_back({{"name", names[i]}, {"successes", successes[i]}});
    }
    std::ofstream(Dir(id) / "summary.json") << summary.dump();
  }
  fs::path Dir(const std::string& id) const {
    for (const Stage& s : PlanStages(protocol_)) {
      if (s.id == id) return s.dir;
    }
    ADD_FAILURE() << "no stage " << id;
    return {};
  }
  std::string Report() const {
    std::ifstream in(fs::path(protocol_.output_dir) / "report.md");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  json Results() const {
    std::ifstream in(fs::path(protocol_.output_dir) / "results.json");
    return json::parse(in);
  }
  static std::string Cell(int successes) {
    const Interval ci = WilsonInterval(successes, 10);
    char text[64];
    std::snprintf(text, sizeof(text), "%d%% [%.0f, %.0f]", successes * 10, 100 * ci.lo,
                  100 * ci.hi);
    return text;
  }

  // One task, so that the report's tables are the transfer cube's.
  static constexpr const char* kProtocolText = R"(
output_dir = "out"
tasks = ["transfer_cube"]
[training]
model_config = "model.json"
steps = 40
[[variant]]
name = "act"
[[variant]]
name = "msact"
[[variant]]
name = "sa"
[[variant]]
name = "sa_clean_only"
model = "sa"
conditions = []
[evaluation]
episodes = 10
series_steps = [20]
[evaluation.conditions]
tint = 2
)";
  Protocol protocol_;
};

TEST_F(ReportTest, SuccessCellsCarryWilsonIntervalsAndFisherTestsAgainstMsact) {
  Evaluated("eval transfer_cube/act/clean", {9, 7, 3});
  Evaluated("eval transfer_cube/msact/clean", {10, 10, 9});
  Evaluated("eval transfer_cube/sa/clean", {10, 9, 8}, /*complete=*/false);  // still running
  WriteReport(protocol_);
  const std::string md = Report();
  EXPECT_NE(md.find("| act | " + Cell(9) + " | " + Cell(7) + " | " + Cell(3) + " |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| msact | " + Cell(10) + " | " + Cell(10) + " | " + Cell(9) + " |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| sa | not run"), std::string::npos) << md;
  const json results = Results();
  EXPECT_EQ(results["protocol_hash"], protocol_.hash);
  const json& task = results["tasks"]["transfer_cube"];
  EXPECT_DOUBLE_EQ(task["fisher_final_vs_msact"]["act"].get<double>(),
                   FisherExactTwoSided(9, 10, 3, 10));
  EXPECT_FALSE(task["fisher_final_vs_msact"].contains("sa"));
  EXPECT_EQ(task["clean"]["act"]["episodes"], 10);
  // What has not run is listed as such, never as 0%.
  EXPECT_NE(md.find("not run"), std::string::npos);
  EXPECT_EQ(md.find("0% [0,"), std::string::npos) << md;
}

TEST_F(ReportTest, DisturbancesAreReportedBesideTheCleanResult) {
  Evaluated("eval transfer_cube/act/clean", {9, 7, 6});
  Evaluated("eval transfer_cube/act/tint", {8, 5, 2});
  WriteReport(protocol_);
  const std::string md = Report();
  EXPECT_NE(md.find("| act | " + Cell(6) + " | " + Cell(2) + " |"), std::string::npos) << md;
  EXPECT_NE(md.find("| msact | not run | not run |"), std::string::npos) << md;
  // A condition the protocol does not evaluate a variant under is not a missing result.
  EXPECT_NE(md.find("| sa_clean_only | not run | not planned |"), std::string::npos) << md;
}

TEST_F(ReportTest, AStageAdoptedAsCompleteWithoutItsOutputsIsNotReportedAsStillToRun) {
  protocol_.evaluation.analysis_episodes = 3;
  Evaluated("eval transfer_cube/msact/clean", {10, 10, 9});
  // Run on a machine that is gone: its figures are recorded elsewhere, not here.
  AdoptStage(protocol_, "eval transfer_cube/sa/clean", /*complete=*/true);
  AdoptStage(protocol_, "eval transfer_cube/sa/analysis", /*complete=*/true);
  WriteReport(protocol_);
  const std::string md = Report();
  EXPECT_NE(md.find("| sa | complete, no outputs | complete, no outputs | complete, no outputs |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| sa | complete, no outputs | | |"), std::string::npos) << md;
  EXPECT_NE(md.find("| act | not run | not run | not run |"), std::string::npos) << md;
  EXPECT_NE(md.find("| act | not run | | |"), std::string::npos) << md;
  EXPECT_FALSE(Results()["tasks"]["transfer_cube"]["fisher_final_vs_msact"].contains("sa"));
}

TEST_F(ReportTest, TheValidationLossIsTheLastWholeValidationRowOfMetricsCsv) {
  AdoptStage(protocol_, "train transfer_cube/msact", /*complete=*/false);
  std::ofstream(Dir("train transfer_cube/msact") / "metrics.csv")
      << MetricsRow::kHeader << "\n"
      << "10,train,0.9,0.5,0.1,0.3,5\n10,val,0.8,0.5,0.1,0.3,6\n"
      << "20,val,zero point seven,0.4,0.1,0.3,9\n"  // anyone's file
      << "20,train,0.6,0.4,0.1,0.2,10\n"
      << "20,val,0.5,0.3,0.1,0.2,1";  // being written, or cut short by a kill: no newline yet
  WriteReport(protocol_);
  EXPECT_DOUBLE_EQ(
      Results()["tasks"]["transfer_cube"]["final_validation_loss"]["msact"].get<double>(), 0.8);
  EXPECT_TRUE(fs::exists(fs::path(protocol_.output_dir) / "loss_transfer_cube.png"));
}

TEST_F(ReportTest, AStageDirectoryOfAnotherProtocolStopsTheReport) {
  Evaluated("eval transfer_cube/act/clean", {9, 7, 3});
  std::string changed = kProtocolText;
  changed.replace(changed.find("episodes = 10"), 13, "episodes = 11");
  EXPECT_THROW(WriteReport(Parse(changed)), ProtocolError);
}

}  // namespace
}  // namespace msact::experiment
