// Damaged episode files, as a failing disk, a killed writer or a hostile peer leaves them, fed
// to the tools that read episodes (`msact-dataset verify`, `msact-recorder repair`,
// `msact-policy train`) as real processes: each must answer with an exit code (never a signal),
// within a time limit and a memory bound, and never call a damaged dataset OK.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "services/common/hdf5_handle.h"
#include "tests/common/test_support.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int exit_code = -1;  ///< -1: killed by a signal (or by the time limit)
  int64_t max_rss_kb = 0;
  double seconds = 0;
};

// Runs `args` with output to `log`, killing it after `timeout_s`.
Outcome RunBounded(const std::vector<std::string>& args, const std::string& log, double timeout_s) {
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  Outcome outcome;
  int status = 0;
  struct rusage usage {};
  for (;;) {
    if (wait4(pid, &status, WNOHANG, &usage) == pid) break;
    if (std::chrono::steady_clock::now() - start > std::chrono::duration<double>(timeout_s)) {
      kill(pid, SIGKILL);
      wait4(pid, &status, 0, &usage);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  outcome.max_rss_kb = usage.ru_maxrss;
  outcome.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return outcome;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Every per-tick dataset grown to `ticks` rows with nothing written: a small file that claims
// an episode of days.
void ClaimTicks(const std::string& path, hsize_t ticks) {
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
  ASSERT_TRUE(file.valid());
  for (const char* name : {"/observations/qpos", "/observations/qvel", "/observations/effort",
                           "/action", "/observations/utime", "/observations/images/top",
                           "/observations/image_utime/top", "/observations/frame_dropped/top"}) {
    H5Handle dataset(H5Dopen2(file.get(), name, H5P_DEFAULT));
    if (!dataset.valid()) continue;
    H5Handle space(H5Dget_space(dataset.get()));
    std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(space.get()));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    dims[0] = ticks;
    H5Dset_extent(dataset.get(), dims.data());
  }
}

TEST(EpisodeFuzzTest, DamagedEpisodesGetAnAnswerWithinTimeAndMemoryAndAreNeverCalledOk) {
  testing::ScopedTempDir dir("msact_episode_fuzz");
  const fs::path demos = dir.path() / "demos";
  ASSERT_EQ(testing::WaitProcess(testing::SpawnProcess(
                {MSACT_SIM_BINARY, "record-scripted", "--task", "transfer_cube", "--episodes", "1",
                 "--episode-ticks", "60", "--out", demos.string(), "--cameras", "top", "--image",
                 "48x64", "--log-level", "warn"})),
            0);
  const std::string good = (demos / "episode_0.hdf5").string();
  ASSERT_TRUE(fs::exists(good));
  const uintmax_t size = fs::file_size(good);
  const std::string model = (dir.path() / "model.json").string();
  std::ofstream(model) << R"({"backbone_base_channels": 8, "hidden_dim": 32, "num_heads": 2,
      "feedforward_dim": 64, "num_encoder_layers": 1, "num_decoder_layers": 1, "chunk_size": 10})";
  std::mt19937 random(15);

  constexpr int kFiles = 10;
  constexpr int kTrainedFiles = 4;  // training starts LibTorch: a few seconds each
  for (int f = 0; f < kFiles; ++f) {
    const fs::path case_dir = dir.path() / ("case_" + std::to_string(f));
    fs::create_directories(case_dir);
    const std::string damaged = (case_dir / "episode_0.hdf5").string();
    fs::copy_file(good, damaged);
    std::string what;
    switch (f % 5) {
      case 0:
        what = "truncated";
        fs::resize_file(damaged, std::uniform_int_distribution<uintmax_t>(0, size - 1)(random));
        break;
      case 1:
      case 2: {
        what = "bytes overwritten";
        std::fstream file(damaged, std::ios::in | std::ios::out | std::ios::binary);
        for (int i = 0; i < 24; ++i) {
          file.seekp(std::uniform_int_distribution<uintmax_t>(0, size - 4)(random));
          const char word[4] = {'\x7f', '\xff', '\xff', '\xff'};
          file.write(word, 4);
        }
        break;
      }
      case 3:
        what = "claims 40M ticks";
        ClaimTicks(damaged, 40'000'000);
        break;
      default:
        what = "claims 2^31 ticks";
        ClaimTicks(damaged, hsize_t{1} << 31);
        break;
    }
    SCOPED_TRACE("file " + std::to_string(f) + ": " + what);
    const std::string log = (case_dir / "tool.log").string();

    const Outcome verify = RunBounded({MSACT_DATASET_BINARY, "verify", case_dir.string()}, log, 60);
    EXPECT_GE(verify.exit_code, 0) << "verify was killed: " << ReadFile(log);
    if (what != "bytes overwritten") {
      // Overwritten bytes may land in unused space; every other damage must be found.
      EXPECT_EQ(verify.exit_code, 1) << "verify called a damaged dataset OK: " << ReadFile(log);
    }
    EXPECT_LT(verify.max_rss_kb, 512 * 1024) << ReadFile(log);
    EXPECT_LT(verify.seconds, 30);

    const std::string partial = damaged + ".partial";
    fs::copy_file(damaged, partial);
    const Outcome repair = RunBounded(
        {MSACT_RECORDER_BINARY, "repair", partial, "--out", (case_dir / "repaired.hdf5").string()},
        log, 60);
    EXPECT_GE(repair.exit_code, 0) << "repair was killed: " << ReadFile(log);
    EXPECT_LT(repair.max_rss_kb, 512 * 1024) << ReadFile(log);
    fs::remove(partial);

    std::printf("file %d, %-18s verify exit %d (%.1f s, %lld MB), repair exit %d (%lld MB)\n", f,
                what.c_str(), verify.exit_code, verify.seconds,
                static_cast<long long>(verify.max_rss_kb / 1024), repair.exit_code,
                static_cast<long long>(repair.max_rss_kb / 1024));
    if (f >= kTrainedFiles) continue;
    const Outcome train = RunBounded({MSACT_POLICY_BINARY,
                                      "train",
                                      "--episodes",
                                      case_dir.string(),
                                      "--output",
                                      (case_dir / "run").string(),
                                      "--variant",
                                      "act",
                                      "--cameras",
                                      "top",
                                      "--image",
                                      "48x64",
                                      "--model-config",
                                      model,
                                      "--steps",
                                      "1",
                                      "--batch",
                                      "2",
                                      "--threads",
                                      "1",
                                      "--validation-fraction",
                                      "0",
                                      "--log-level",
                                      "warn"},
                                     log, 120);
    EXPECT_GE(train.exit_code, 0) << "train was killed: " << ReadFile(log);
    std::printf("file %d, %-18s train exit %d (%.1f s, %lld MB)\n", f, what.c_str(),
                train.exit_code, train.seconds, static_cast<long long>(train.max_rss_kb / 1024));
    EXPECT_LT(train.max_rss_kb, 2048 * 1024) << ReadFile(log);
  }
}

}  // namespace
}  // namespace msact
