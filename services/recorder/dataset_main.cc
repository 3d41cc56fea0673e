// msact-dataset: inspect, verify and summarise a directory of ACT-format episodes.
#include <CLI/CLI.hpp>

#include <fstream>
#include <iostream>

#include "services/common/exit_codes.h"
#include "services/common/service_options.h"
#include "services/recorder/dataset_tools.h"

int main(int argc, char** argv) {
  using namespace msact;
  using namespace msact::recorder;
  CLI::App app("msact-dataset: info, verify and stats of a directory of episodes");
  app.require_subcommand(1);
  std::string dir;
  CLI::App* info = app.add_subcommand("info", "episode count, lengths, cameras, rates, drops");
  info->add_option("dir", dir)->required()->check(CLI::ExistingDirectory);
  CLI::App* verify = app.add_subcommand("verify", "read every file fully and name what is wrong");
  verify->add_option("dir", dir)->required()->check(CLI::ExistingDirectory);
  bool act = false;
  verify->add_flag("--act", act, "also warn about what ACT's own loaders cannot take");
  CLI::App* stats = app.add_subcommand("stats", "state/action statistics training will use");
  stats->add_option("dir", dir)->required()->check(CLI::ExistingDirectory);
  std::string json_path;
  stats->add_option("--json", json_path, "also write the statistics as JSON to this file");
  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;

  return RunMain("msact-dataset", [&]() -> int {
    if (*info) {
      std::cout << FormatDatasetInfo(SummarizeDataset(dir));
      return 0;
    }
    if (*verify) {
      std::vector<VerifyIssue> issues = VerifyDataset(dir);
      if (act) {
        for (VerifyIssue& warning : ActLoaderWarnings(dir, SummarizeDataset(dir))) {
          issues.push_back(std::move(warning));
        }
      }
      int fatal = 0;
      for (const VerifyIssue& issue : issues) {
        std::cout << (issue.fatal ? "ERROR   " : "WARNING ") << issue.path << ": " << issue.problem
                  << "\n";
        if (issue.fatal) ++fatal;
      }
      std::cout << (fatal == 0 ? "OK" : "FAILED") << ": " << fatal << " error(s), "
                << issues.size() - fatal << " warning(s)\n";
      return fatal == 0 ? 0 : 1;
    }
    const DatasetStatistics statistics = ComputeDatasetStatistics(dir);
    std::cout << FormatDatasetStatistics(statistics);
    if (!json_path.empty()) {
      std::ofstream(json_path) << DatasetStatisticsJson(statistics) << "\n";
    }
    return 0;
  });
}
