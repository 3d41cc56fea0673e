// msact-recorder as a real process on real udpm LCM, fed by the test publisher (a stand-in for
// the sim): live recording, SIGKILL + repair, a write failure mid-episode, exact drop
// accounting, and lcm-logger import compared with the live recording.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "services/common/episode_files.h"
#include "services/common/lcm_node.h"
#include "services/recorder/dataset_tools.h"
#include "services/recorder/repair.h"
#include "tests/recorder/test_traffic.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

constexpr int kWidth = 24;
constexpr int kHeight = 18;

// Its own multicast port per test process (30000-39999), so parallel ctest runs and a stack on
// this machine never hear each other.
std::string UniqueUrl() {
  const int port = 30000 + static_cast<int>(getpid() % 10000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=2097152";
}

struct SpawnOptions {
  std::string output_path;  // stdout + stderr; empty: /dev/null
  rlim_t max_file_bytes = RLIM_INFINITY;
};

pid_t Spawn(const std::vector<std::string>& args, const SpawnOptions& options = {}) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  const int in = open("/dev/null", O_RDONLY);
  const int out = open(options.output_path.empty() ? "/dev/null" : options.output_path.c_str(),
                       O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(in, STDIN_FILENO);  // not a terminal: the recorder runs its countdown without keys
  dup2(out, STDOUT_FILENO);
  dup2(out, STDERR_FILENO);
  if (options.max_file_bytes != RLIM_INFINITY) {
    // Writes past the limit fail with EFBIG, as writes to a full disk fail with ENOSPC.
    signal(SIGXFSZ, SIG_IGN);
    rlimit limit{options.max_file_bytes, options.max_file_bytes};
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  execv(argv[0], argv.data());
  _exit(127);
}

// Waits for a process; returns its exit status, or -1 (and kills it) after timeout_s.
int Wait(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int Stop(pid_t pid, int signal_number = SIGTERM) {
  kill(pid, signal_number);
  return Wait(pid, 10);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class RecorderIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("msact_recorder_it_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    url_ = UniqueUrl();
  }
  void TearDown() override {
    for (pid_t pid : children_) Stop(pid, SIGKILL);
    if (!mount_point_.empty()) umount2(mount_point_.c_str(), MNT_DETACH);
    fs::remove_all(dir_);
  }

  pid_t StartPublisher(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {MSACT_RECORDER_TEST_PUBLISHER,
                                     "--url",
                                     url_,
                                     "--cameras",
                                     "top,front",
                                     "--jpeg-cameras",
                                     "front",
                                     "--width",
                                     std::to_string(kWidth),
                                     "--height",
                                     std::to_string(kHeight)};
    args.insert(args.end(), extra.begin(), extra.end());
    const pid_t pid = Spawn(args);
    children_.push_back(pid);
    return pid;
  }
  std::vector<std::string> Recorder(const std::string& mode, const std::string& out,
                                    const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> args = {MSACT_RECORDER_BIN,
                                     mode,
                                     "--lcm-url",
                                     url_,
                                     "--out",
                                     out,
                                     "--cameras",
                                     "top,front",
                                     "--image",
                                     std::to_string(kHeight) + "x" + std::to_string(kWidth)};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  void Forget(pid_t pid) { children_.erase(std::find(children_.begin(), children_.end(), pid)); }

  // Checks an episode against what the publisher sent: consecutive ticks, frames, actions.
  // Returns the first tick index.
  int64_t ExpectMatchesPublished(const std::string& path, int64_t expected_ticks) {
    EpisodeReader reader(path);
    EXPECT_TRUE(reader.complete());
    EXPECT_EQ(reader.num_ticks(), expected_ticks) << path;
    const std::vector<float> qpos = reader.ReadJointArray("qpos");
    const std::vector<float> action = reader.ReadJointArray("action");
    const std::vector<int64_t> utime = reader.ReadTickUtime();
    const int64_t first = TickOf(qpos[0]);
    ImageCodec codec;
    for (int64_t t = 0; t < reader.num_ticks(); ++t) {
      const int64_t k = first + t;
      SCOPED_TRACE(path + " tick " + std::to_string(t));
      EXPECT_EQ(TickOf(qpos[t * 14]), k) << "a state went missing";
      for (int j : {0, 6, 13}) {
        EXPECT_FLOAT_EQ(action[t * 14 + j], static_cast<float>(CommandPosition(k, j)));
      }
      const std::vector<uint8_t> top = reader.ReadStoredFrame("top", t);
      const std::vector<uint8_t> front = reader.ReadStoredFrame("front", t);
      if (reader.layout().storage == ImageStorage::kRaw) {
        EXPECT_EQ(Checksum(top), Checksum(Pixels(k, 0, kWidth, kHeight)));
        EXPECT_EQ(Checksum(front),
                  Checksum(codec.DecodeJpeg(JpegPixels(&codec, k, 1, kWidth, kHeight)).data));
      } else {
        EXPECT_EQ(Checksum(top), Checksum(JpegPixels(&codec, k, 0, kWidth, kHeight)));
        EXPECT_EQ(Checksum(front), Checksum(JpegPixels(&codec, k, 1, kWidth, kHeight)));
      }
      EXPECT_EQ(reader.ReadImageUtime("top")[t], utime[t]);
      EXPECT_EQ(reader.ReadFrameDropped("front")[t], 0);
    }
    return first;
  }

  fs::path dir_;
  std::string url_;
  std::vector<pid_t> children_;
  std::string mount_point_;  // a tmpfs this test mounted, if any
};

TEST_F(RecorderIntegrationTest, RecordsEpisodesFromLiveTrafficAndResumesAfterTheLast) {
  const pid_t publisher = StartPublisher();
  const std::string out = (dir_ / "episodes").string();
  const std::string log = (dir_ / "recorder.log").string();
  pid_t recorder =
      Spawn(Recorder("record", out,
                     {"--episodes", "2", "--duration", "1s", "--countdown", "0.2s", "--sim"}),
            {log});
  ASSERT_EQ(Wait(recorder, 30), 0) << ReadFile(log);
  EXPECT_NE(ReadFile(log).find("2 episode(s) kept"), std::string::npos) << ReadFile(log);
  const int64_t first0 = ExpectMatchesPublished(EpisodePath(out, 0), 50);
  const int64_t first1 = ExpectMatchesPublished(EpisodePath(out, 1), 50);
  EXPECT_GT(first1, first0 + 50);
  EXPECT_TRUE(EpisodeReader(EpisodePath(out, 0)).metadata().sim);

  // A second session resumes at episode 2, this time storing JPEG (ALOHA's compress).
  recorder = Spawn(Recorder("record", out,
                            {"--episodes", "1", "--duration", "0.5s", "--countdown", "0s",
                             "--storage", "jpeg", "--jpeg-colour", "standard"}),
                   {log});
  ASSERT_EQ(Wait(recorder, 30), 0) << ReadFile(log);
  ExpectMatchesPublished(EpisodePath(out, 2), 25);
  EXPECT_EQ(EpisodeReader(EpisodePath(out, 2)).layout().storage, ImageStorage::kJpeg);
  Stop(publisher);
  Forget(publisher);
  for (const VerifyIssue& issue : VerifyDataset(out)) {
    EXPECT_FALSE(issue.fatal) << issue.path << ": " << issue.problem;
  }
}

TEST_F(RecorderIntegrationTest, SigkillMidEpisodeKeepsEarlierEpisodesAndRepairTruncates) {
  StartPublisher();
  LcmNode node(url_, "recorder-integration-test");
  recorder_status_t last{};
  bool seen = false;
  node.Subscribe<recorder_status_t>("RECORDER_STATUS",
                                    [&](const recorder_status_t& m, const ReceiveInfo&) {
                                      last = m;
                                      seen = true;
                                    });
  const std::string out = (dir_ / "episodes").string();
  const pid_t recorder = Spawn(Recorder(
      "record", out,
      {"--episodes", "3", "--duration", "2s", "--countdown", "0.2s", "--flush-ticks", "10"}));
  children_.push_back(recorder);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!(seen && last.episode_index == 2 && last.state == recorder_status_t::STATE_RECORDING &&
           last.ticks >= 20) &&
         std::chrono::steady_clock::now() < deadline) {
    node.HandleFor(20);
  }
  ASSERT_EQ(last.episode_index, 2) << "the recorder never reached its third episode";
  ASSERT_EQ(Stop(recorder, SIGKILL), 128 + SIGKILL);
  Forget(recorder);

  const std::string partial = EpisodePath(out, 2) + ".partial";
  ASSERT_TRUE(fs::exists(partial));
  EXPECT_FALSE(fs::exists(EpisodePath(out, 2)));
  for (const VerifyIssue& issue : VerifyDataset(out)) {
    if (issue.fatal) {
      EXPECT_EQ(issue.path, partial) << issue.problem;
    }
  }
  ExpectMatchesPublished(EpisodePath(out, 0), 100);
  ExpectMatchesPublished(EpisodePath(out, 1), 100);

  const std::string repair_log = (dir_ / "repair.log").string();
  ASSERT_EQ(Wait(Spawn({MSACT_RECORDER_BIN, "repair", partial}, {repair_log}), 30), 0)
      << ReadFile(repair_log);
  EpisodeReader repaired(EpisodePath(out, 2));
  EXPECT_GE(repaired.num_ticks(), 10);
  EXPECT_LT(repaired.num_ticks(), 100);
  EXPECT_EQ(repaired.num_ticks() % 10, 0) << "truncated to the last flush";
  ExpectMatchesPublished(EpisodePath(out, 2), repaired.num_ticks());
  EXPECT_EQ(ReadNumericRootAttributes(EpisodePath(out, 2)).at("msact_repaired"), 1);
  for (const VerifyIssue& issue : VerifyDataset(out)) {
    EXPECT_FALSE(issue.fatal) << issue.path << ": " << issue.problem;
  }
}

// #15: SIGKILL at random points, many times, including before the first flush and between
// episodes. Every finished episode stays exactly what was published; every partial is either
// repaired to its flushed ticks or, holding none, discarded by `repair --discard-empty`; the
// dataset then verifies clean.
TEST_F(RecorderIntegrationTest, KilledAtRandomPointsLosesNothingFinishedAndEveryPartialResolves) {
  StartPublisher();
  const std::string out = (dir_ / "episodes").string();
  std::mt19937 random(15);
  std::uniform_int_distribution<int> delay_ms(0, 2500);
  constexpr int kKills = 8;
  int partials = 0;
  for (int kill_index = 0; kill_index < kKills; ++kill_index) {
    // The first kill comes within the first flush interval (0.2 s at 10 ticks).
    const int delay = kill_index == 0 ? 100 : delay_ms(random);
    SCOPED_TRACE("kill " + std::to_string(kill_index) + " after " + std::to_string(delay) + " ms");
    const pid_t recorder = Spawn(Recorder(
        "record", out,
        {"--episodes", "3", "--duration", "1s", "--countdown", "0s", "--flush-ticks", "10"}));
    children_.push_back(recorder);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay));
    Stop(recorder, SIGKILL);
    Forget(recorder);
    for (const EpisodeFileEntry& entry : ListEpisodeFiles(out)) {
      if (!entry.partial) continue;
      ++partials;
      const std::string log = (dir_ / "repair.log").string();
      EXPECT_EQ(
          Wait(Spawn({MSACT_RECORDER_BIN, "repair", "--discard-empty", entry.path}, {log}), 30), 0)
          << ReadFile(log);
      EXPECT_FALSE(fs::exists(entry.path)) << ReadFile(log);
    }
  }
  int64_t finished = 0;
  for (const EpisodeFileEntry& entry : ListEpisodeFiles(out)) {
    ASSERT_FALSE(entry.partial) << entry.path;
    const EpisodeReader reader(entry.path);
    ExpectMatchesPublished(entry.path, reader.num_ticks());
    ++finished;
  }
  EXPECT_GT(finished, 0);
  EXPECT_GE(partials, kKills / 2) << "most kills should land inside an episode";
  for (const VerifyIssue& issue : VerifyDataset(out)) {
    // Repaired episodes are shorter than 50 Hz x 1 s and may be gapped in numbering after a
    // discard: only those two warnings are expected.
    if (issue.problem.find("missing: ACT loads") != std::string::npos) continue;
    EXPECT_FALSE(issue.fatal) << issue.path << ": " << issue.problem;
  }
}

TEST_F(RecorderIntegrationTest, WriteFailureMidEpisodeIsAClearErrorAndDamagesNothing) {
  // A real full disk when this test may mount a small tmpfs (root), else a file-size limit:
  // either way the kernel fails the recorder's writes part-way through an episode.
  const std::string out = (dir_ / "episodes").string();
  fs::create_directories(out);
  const bool mounted = mount("tmpfs", out.c_str(), "tmpfs", 0, "size=640k") == 0;
  if (mounted) mount_point_ = out;
  const pid_t publisher = StartPublisher();
  const std::string log = (dir_ / "recorder.log").string();
  ASSERT_EQ(Wait(Spawn(Recorder("record", out,
                                {"--episodes", "1", "--duration", "1s", "--countdown", "0s",
                                 "--flush-ticks", "5"}),
                       {log}),
                 30),
            0)
      << ReadFile(log);
  const uintmax_t first_size = fs::file_size(EpisodePath(out, 0));
  SpawnOptions limited{log, RLIM_INFINITY};
  if (!mounted) limited.max_file_bytes = first_size / 2;
  // 4 s of episode: far more than is left on the tmpfs, or than the size limit allows.
  const int status = Wait(Spawn(Recorder("record", out,
                                         {"--episodes", "1", "--duration", "4s", "--countdown",
                                          "0s", "--flush-ticks", "5"}),
                                limited),
                          30);
  const std::string text = ReadFile(log);
  EXPECT_EQ(status, 1) << text;
  EXPECT_NE(text.find("episode 1"), std::string::npos) << text;
  EXPECT_NE(text.find(mounted ? "No space left" : "File too large"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(EpisodePath(out, 1))) << "a failed episode never gets a final name";
  EXPECT_EQ(fs::file_size(EpisodePath(out, 0)), first_size);
  ExpectMatchesPublished(EpisodePath(out, 0), 50);
  Stop(publisher);
  Forget(publisher);

  // #15.4: every tick flushed before the disk filled survives: the partial repairs to all of
  // them (a write failing part-way through a flush used to leave index nodes pointing at
  // chunks never written, and repair found no complete tick).
  const std::string partial = EpisodePath(out, 1) + ".partial";
  ASSERT_TRUE(fs::exists(partial)) << text;
  const std::string copy = (dir_ / "episode_1.hdf5.partial").string();
  fs::copy_file(partial, copy);
  const RepairResult repaired = RepairEpisode(copy);
  EXPECT_GE(repaired.kept_ticks, 5);
  EXPECT_EQ(repaired.kept_ticks, repaired.flushed_ticks);
  ExpectMatchesPublished(repaired.output_path, repaired.kept_ticks);
  if (!mounted) return;

  // A new episode on the full disk fails at once and leaves no empty .partial behind.
  const pid_t publisher_again = StartPublisher();
  EXPECT_EQ(Wait(Spawn(Recorder("record", out,
                                {"--episodes", "1", "--duration", "1s", "--countdown", "0s",
                                 "--flush-ticks", "5"}),
                       {log}),
                 30),
            1);
  EXPECT_NE(ReadFile(log).find("disk full"), std::string::npos) << ReadFile(log);
  EXPECT_FALSE(fs::exists(EpisodePath(out, 2) + ".partial"));
  EXPECT_TRUE(fs::exists(partial));
  Stop(publisher_again);
  Forget(publisher_again);
}

TEST_F(RecorderIntegrationTest, DroppedAndLateFramesAreCountedExactly) {
  const std::string out = (dir_ / "episodes").string();
  const std::string log = (dir_ / "recorder.log").string();
  // The recorder first, so that the recording starts at the publisher's first ticks.
  const pid_t recorder = Spawn(
      Recorder("record", out, {"--episodes", "1", "--duration", "3s", "--countdown", "0s"}), {log});
  children_.push_back(recorder);
  {
    LcmNode node(url_, "recorder-integration-test");
    bool up = false;
    node.Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                        [&](const service_heartbeat_t& m, const ReceiveInfo&) {
                                          up |= m.service == "msact-recorder";
                                        });
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!up && std::chrono::steady_clock::now() < deadline) node.HandleFor(20);
    ASSERT_TRUE(up) << ReadFile(log);
  }
  const std::set<std::pair<std::string, int64_t>> dropped = {
      {"top", 30}, {"top", 31}, {"front", 40}, {"front", 35}, {"top", 45}};
  StartPublisher(
      {"--withhold", "top:30,top:31,front:40", "--delay", "front:35", "--stale", "top:45"});
  ASSERT_EQ(Wait(recorder, 30), 0) << ReadFile(log);
  Forget(recorder);

  EpisodeReader reader(EpisodePath(out, 0));
  ASSERT_EQ(reader.num_ticks(), 150);
  const std::vector<float> qpos = reader.ReadJointArray("qpos");
  const int64_t first = TickOf(qpos[0]);
  ASSERT_LT(first, 30) << "the recording must cover the withheld frames";
  for (const std::string camera : {"top", "front"}) {
    const std::vector<uint8_t> flags = reader.ReadFrameDropped(camera);
    const std::vector<int64_t> capture = reader.ReadImageUtime(camera);
    const std::vector<int64_t> utime = reader.ReadTickUtime();
    for (int64_t t = 0; t < 150; ++t) {
      const int64_t k = first + t;
      SCOPED_TRACE(camera + " tick " + std::to_string(k));
      const bool expected = dropped.count({camera, k}) > 0;
      EXPECT_EQ(flags[t], expected ? 1 : 0);
      if (expected) {
        EXPECT_NE(capture[t], utime[t]) << "a dropped tick records the older frame's time";
      } else {
        EXPECT_EQ(capture[t], utime[t]);
      }
    }
  }
  const auto attributes = ReadNumericRootAttributes(EpisodePath(out, 0));
  EXPECT_EQ(attributes.at("quality_dropped_frames_top"), 3);
  EXPECT_EQ(attributes.at("quality_dropped_frames_front"), 2);
  EXPECT_EQ(attributes.at("quality_dropped_ticks"), 5);
  EXPECT_EQ(attributes.at("quality_late_frames_front"), 1);
  EXPECT_EQ(attributes.at("quality_late_frames_top"), 1);
  EXPECT_NE(ReadFile(log).find("dropped frames: front=2 top=3"), std::string::npos)
      << ReadFile(log);
}

TEST_F(RecorderIntegrationTest, ImportOfAnLcmLoggerLogEqualsTheLiveRecording) {
  const pid_t publisher = StartPublisher();
  const std::string log_file = (dir_ / "traffic.lcmlog").string();
  const pid_t logger =
      Spawn({"/usr/bin/lcm-logger", "--lcm-url=" + url_, "--quiet", "-f", log_file});
  children_.push_back(logger);
  const std::string live = (dir_ / "live").string();
  const pid_t recorder = Spawn(Recorder("run", live));
  children_.push_back(recorder);

  LcmNode node(url_, "recorder-integration-test");
  std::vector<recorder_status_t> statuses;
  bool recorder_up = false;
  node.Subscribe<recorder_status_t>(
      "RECORDER_STATUS",
      [&](const recorder_status_t& m, const ReceiveInfo&) { statuses.push_back(m); });
  node.Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                      [&](const service_heartbeat_t& m, const ReceiveInfo&) {
                                        recorder_up |= m.service == "msact-recorder";
                                      });
  auto wait_for = [&](const std::function<bool()>& done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!done() && std::chrono::steady_clock::now() < deadline) node.HandleFor(20);
    return done();
  };
  ASSERT_TRUE(wait_for([&] { return recorder_up; }));
  node.HandleFor(300);  // the logger and the recorder have both heard the traffic for a while
  recorder_control_t start{};
  start.utime = node.clock().NowUtime();
  start.command = recorder_control_t::COMMAND_START;
  start.episode_index = -1;
  start.task = "import_test";
  start.duration_s = 1.0;
  ASSERT_TRUE(node.Publish("RECORDER_CONTROL", &start));
  ASSERT_TRUE(wait_for([&] {
    return fs::exists(EpisodePath(live, 0)) && !statuses.empty() &&
           statuses.back().state == recorder_status_t::STATE_IDLE;
  }));
  node.HandleFor(200);
  EXPECT_EQ(Stop(logger, SIGINT), 0);
  Forget(logger);
  EXPECT_EQ(Stop(recorder), 0);
  Forget(recorder);
  Stop(publisher);
  Forget(publisher);

  const std::string imported = (dir_ / "imported").string();
  const std::string import_log = (dir_ / "import.log").string();
  ASSERT_EQ(
      Wait(Spawn({MSACT_RECORDER_BIN, "import", log_file, "--out", imported, "--cameras",
                  "top,front", "--image", std::to_string(kHeight) + "x" + std::to_string(kWidth)},
                 {import_log}),
           30),
      0)
      << ReadFile(import_log);
  EXPECT_NE(ReadFile(import_log).find("from RECORDER_CONTROL"), std::string::npos);
  ExpectMatchesPublished(EpisodePath(live, 0), 50);
  EpisodeReader a(EpisodePath(live, 0)), b(EpisodePath(imported, 0));
  ASSERT_EQ(a.num_ticks(), b.num_ticks());
  EXPECT_EQ(b.metadata().task, "import_test");
  for (const char* name : {"qpos", "qvel", "effort", "action"}) {
    EXPECT_EQ(a.ReadJointArray(name), b.ReadJointArray(name)) << name;
  }
  EXPECT_EQ(a.ReadTickUtime(), b.ReadTickUtime());
  for (const char* camera : {"top", "front"}) {
    EXPECT_EQ(a.ReadImageUtime(camera), b.ReadImageUtime(camera));
    EXPECT_EQ(a.ReadFrameDropped(camera), b.ReadFrameDropped(camera));
    for (int64_t t = 0; t < a.num_ticks(); ++t) {
      EXPECT_EQ(a.ReadStoredFrame(camera, t), b.ReadStoredFrame(camera, t)) << camera << " " << t;
    }
  }
  EXPECT_FALSE(fs::exists(EpisodePath(imported, 1)));
}

}  // namespace
}  // namespace msact::recorder
