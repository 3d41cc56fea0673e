#include "services/experiment/experiment_runner.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "services/common/atomic_file.h"
#include "services/common/build_info.h"
#include "services/common/episode_files.h"
#include "services/common/exit_codes.h"
#include "services/common/progress.h"
#include "services/experiment/child_process.h"
#include "services/stack/log_tail.h"

namespace msact::experiment {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr char kRecordFile[] = "stage.json";
constexpr double kRecordWallEveryS = 30;  // [s] how often a running stage's wall time is saved
constexpr double kProgressIntervalS = 10;
// [ms] how long a stopped training may take to finish its step and write the checkpoint of the
// steps done (a paper-size step on a 2-core CPU takes about 20 s) before it is killed.
constexpr int kTrainingStopTimeoutMs = 120'000;
// [s] how long a run waits for the children of one killed a moment ago to exit (a training
// child of a killed runner still ends its step and writes its checkpoint).
constexpr double kLockWaitS = kTrainingStopTimeoutMs / 1000.0 + 30;
/// Starts every call's lines in a stage log.
constexpr char kCallMarker[] = "== msact-experiment: ";

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  try {
    return json::parse(in);
  } catch (const json::exception& error) {
    throw std::runtime_error(path.string() + ": " + error.what());
  }
}

void WriteJsonAtomically(const fs::path& path, const json& value) {
  WriteFileAtomically(path, value.dump(2) + "\n");
}

std::string LogPath(const Protocol& protocol, const Stage& stage, const std::string& suffix = "") {
  std::string name = stage.id;
  std::replace(name.begin(), name.end(), ' ', '_');
  std::replace(name.begin(), name.end(), '/', '_');
  return (fs::path(protocol.output_dir) / "logs" / (name + suffix + ".log")).string();
}

int64_t CountFiles(const fs::path& dir, const std::regex& pattern) {
  std::error_code ec;
  int64_t count = 0;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (std::regex_match(entry.path().filename().string(), pattern)) ++count;
  }
  return count;
}

/// Finished episode files (not partials) in `dir`, as the trainer will read them.
int64_t CountFinishedEpisodes(const std::string& dir) {
  const std::vector<EpisodeFileEntry> entries = ListEpisodeFiles(dir);
  return std::count_if(entries.begin(), entries.end(),
                       [](const EpisodeFileEntry& e) { return !e.partial; });
}

const std::regex kEpisodeResult(R"(episode_\d+\.json)");

/// The step of a checkpoints/step_N directory; 0 for none ("").
int64_t CheckpointStep(const std::string& checkpoint_dir) {
  return checkpoint_dir.empty()
             ? 0
             : std::stoll(fs::path(checkpoint_dir).filename().string().substr(5));
}

/// The steps a training has reached by the last of its progress lines in a log. The trainer's
/// bar counts the steps of its own call ("done/total"), which a resumed call starts short of
/// `run_steps`, the run's total.
int64_t TrainingStepsInLog(const std::string& log_path, int64_t run_steps) {
  std::ifstream in(log_path, std::ios::binary);
  if (!in) return 0;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 4096);
  in.seekg(from);
  const std::string tail(std::istreambuf_iterator<char>(in), {});
  static const std::regex kBar(R"(train \w+ \[[#.]*\] (\d+)/(\d+))");
  int64_t steps = 0;
  // Only the lines of the newest call count: an earlier, killed call's bar ran further.
  const size_t call_start = tail.rfind(kCallMarker);
  const auto from_it = call_start == std::string::npos ? tail.begin() : tail.begin() + call_start;
  for (auto it = std::sregex_iterator(from_it, tail.end(), kBar); it != std::sregex_iterator();
       ++it) {
    steps = run_steps - std::stoll((*it)[2].str()) + std::stoll((*it)[1].str());
  }
  return steps;
}

/// The last lines of a log, for an error message.
std::string LogTail(const std::string& log_path, int lines = 8) {
  std::istringstream last(stack::ReadLastLines(log_path, lines));
  std::string text, line;
  while (std::getline(last, line)) {
    // Progress bars redraw with '\r': keep the last drawing.
    const size_t cr = line.rfind('\r');
    text += "\n  | " + (cr == std::string::npos ? line : line.substr(cr + 1));
  }
  return text;
}

int64_t UnitsDone(const Stage& stage, const Protocol& protocol) {
  switch (stage.kind) {
    case StageKind::kDemonstrations:
      return CountFinishedEpisodes(stage.dir);
    case StageKind::kTraining: {
      const std::string newest = NewestCheckpoint(stage.dir);
      const int64_t saved = CheckpointStep(newest);
      return std::max(saved, TrainingStepsInLog(LogPath(protocol, stage), stage.steps));
    }
    case StageKind::kEvaluation:
      return CountFiles(fs::path(stage.dir) / "episodes", kEpisodeResult);
  }
  return 0;
}

int64_t UnitsTotal(const Stage& stage) {
  return stage.kind == StageKind::kTraining ? stage.steps : stage.episodes;
}

/// The stage's record, checked against the stage's identity; null when it has none.
json ReadRecord(const Stage& stage) {
  const fs::path dir(stage.dir);
  const fs::path record_path = dir / kRecordFile;
  std::error_code ec;
  if (!fs::exists(record_path)) {
    if (fs::exists(dir) && !fs::is_empty(dir, ec)) {
      throw ProtocolError(stage.id + ": " + stage.dir +
                          " holds files but no stage.json, so nothing says which protocol made "
                          "them; move it away (or delete it) and run again");
    }
    return nullptr;
  }
  json record = ReadJson(record_path);
  if (record.value("identity_hash", "") != stage.identity_hash) {
    throw ProtocolError(stage.id + ": " + stage.dir +
                        " holds results of a different protocol (stage.json identity " +
                        record.value("identity", std::string("?")) +
                        "); use a new output_dir, or delete that directory to redo the stage");
  }
  return record;
}

std::string IdentityText(const Protocol& protocol, const Stage& stage) {
  const VariantSpec* v = stage.variant.empty() ? nullptr : &FindVariant(protocol, stage.variant);
  switch (stage.kind) {
    case StageKind::kDemonstrations:
      return DemonstrationsIdentity(protocol, stage.task);
    case StageKind::kTraining:
      return TrainingIdentity(protocol, stage.task, *v);
    case StageKind::kEvaluation:
      return EvaluationIdentity(protocol, stage.task, *v, stage.condition, stage.episodes,
                                stage.checkpoint_step);
  }
  return "";
}

/// Seconds per unit measured by complete or started stages, by kind (and variant for training).
std::string RateKey(const Stage& stage) {
  return std::string(StageKindName(stage.kind)) +
         (stage.kind == StageKind::kTraining ? "/" + stage.variant : "");
}

}  // namespace

const char* StageStateName(StageStatus::State state) {
  switch (state) {
    case StageStatus::State::kPending:
      return "pending";
    case StageStatus::State::kStarted:
      return "started";
    case StageStatus::State::kComplete:
      return "complete";
  }
  return "?";
}

std::string NewestCheckpoint(const std::string& run_dir) {
  static const std::regex kStep(R"(step_(\d{1,18}))");  // stoll never overflows
  std::string newest;
  int64_t newest_step = -1;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(run_dir) / "checkpoints", ec)) {
    std::smatch match;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, match, kStep)) continue;  // *.partial is unfinished
    if (!fs::exists(entry.path() / "training_state.json")) continue;
    const int64_t step = std::stoll(match[1].str());
    if (step > newest_step) {
      newest_step = step;
      newest = entry.path().string();
    }
  }
  return newest;
}

std::vector<StageStatus> ReadStatus(const Protocol& protocol) {
  std::vector<StageStatus> statuses;
  for (const Stage& stage : PlanStages(protocol)) {
    StageStatus status;
    status.stage = stage;
    status.total = UnitsTotal(stage);
    const json record = ReadRecord(stage);
    if (!record.is_null()) {
      status.wall_s = record.value("wall_s", 0.0);
      status.build = record.value("build", "");
      // The children's commits, when they differ from the runner's.
      std::string children;
      if (record.contains("child_builds") && record["child_builds"].is_object()) {
        for (const auto& [program, build] : record["child_builds"].items()) {
          if (build.is_string() && build.get<std::string>() != status.build) {
            children += (children.empty() ? "" : ", ") + program + " " + build.get<std::string>();
          }
        }
      }
      if (!children.empty()) status.build += " (" + children + ")";
      if (record.value("complete", false)) {
        status.state = StageStatus::State::kComplete;
        status.done = status.total;
      } else {
        status.state = StageStatus::State::kStarted;
        status.done = UnitsDone(stage, protocol);
      }
    }
    statuses.push_back(status);
  }
  return statuses;
}

void AdoptStage(const Protocol& protocol, const std::string& stage_id, bool complete) {
  for (const Stage& stage : PlanStages(protocol)) {
    if (stage.id != stage_id) continue;
    const fs::path record_path = fs::path(stage.dir) / kRecordFile;
    json record = fs::exists(record_path) ? ReadRecord(stage) : json::object();
    record["id"] = stage.id;
    record["identity_hash"] = stage.identity_hash;
    record["identity"] = IdentityText(protocol, stage);
    record["protocol"] = protocol.name;
    record["complete"] = complete;
    record["adopted"] = true;
    if (complete) record["build"] = "adopted";
    fs::create_directories(stage.dir);
    WriteJsonAtomically(record_path, record);
    return;
  }
  throw ProtocolError(protocol.source_path + ": no stage '" + stage_id +
                      "' (msact-experiment status lists them)");
}

ExperimentRunner::ExperimentRunner(Protocol protocol, CommandContext context, std::FILE* progress)
    : protocol_(std::move(protocol)), context_(std::move(context)), progress_(progress) {
  stages_ = PlanStages(protocol_);
  for (const char* program : {"msact-sim", "msact-policy"}) {
    child_builds_.emplace_back(program,
                               BinaryBuild((fs::path(context_.bin_dir) / program).string()));
  }
}

bool ExperimentRunner::Run(const std::function<bool()>& stop_requested) {
  const fs::path out(protocol_.output_dir);
  fs::create_directories(out / "logs");
  // One runner per output directory: a second would train into the same run.
  const std::string lock_path = (out / ".lock").string();
  // Not close-on-exec: the children share the lock, so it is held until the last of them has
  // exited, even when this process was killed first.
  // A run killed a moment ago leaves children that are still exiting: wait for them a while.
  const int lock = open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
  if (lock < 0) throw std::runtime_error("cannot open " + lock_path);
  const double give_up_s = NowS() + kLockWaitS;
  while (flock(lock, LOCK_EX | LOCK_NB) != 0) {
    if (NowS() > give_up_s) {
      close(lock);
      throw std::runtime_error("another msact-experiment (or a child of one) is running on " +
                               out.string() + " (lock " + lock_path + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::unique_ptr<int, void (*)(int*)> unlock(new int(lock), [](int* fd) {
    close(*fd);
    delete fd;
  });
  json root;
  root["protocol"] = protocol_.name;
  root["protocol_file"] = fs::absolute(protocol_.source_path).string();
  root["protocol_hash"] = protocol_.hash;
  WriteJsonAtomically(out / "experiment.json", root);

  for (stage_index_ = 0; stage_index_ < stages_.size(); ++stage_index_) {
    const Stage& stage = stages_[stage_index_];
    const json record = ReadRecord(stage);
    if (!record.is_null() && record.value("complete", false)) continue;
    if (stop_requested()) {
      std::fprintf(progress_,
                   "experiment %s: stopped before %s; run the same command to continue\n",
                   protocol_.name.c_str(), stage.id.c_str());
      return false;
    }
    if (!RunStage(stage, stop_requested)) return false;
  }
  std::fprintf(progress_, "experiment %s: all %zu stages complete in %s\n", protocol_.name.c_str(),
               stages_.size(), out.string().c_str());
  return true;
}

bool ExperimentRunner::RunStage(const Stage& stage, const std::function<bool()>& stop_requested) {
  const fs::path dir(stage.dir);
  fs::create_directories(dir);
  json record = ReadRecord(stage);
  if (record.is_null()) record = json::object();
  record["id"] = stage.id;
  record["identity_hash"] = stage.identity_hash;
  record["identity"] = IdentityText(protocol_, stage);
  record["protocol"] = protocol_.name;
  record["complete"] = false;
  const double wall_before = record.value("wall_s", 0.0);
  WriteJsonAtomically(dir / kRecordFile, record);

  const std::string log = LogPath(protocol_, stage);
  std::string resume;
  if (stage.kind == StageKind::kTraining) resume = NewestCheckpoint(stage.dir);
  if (stage.kind == StageKind::kEvaluation) {
    const std::string checkpoint = EvaluatedCheckpoint(stage);
    if (!fs::exists(fs::path(checkpoint) / "config.json")) {
      throw std::runtime_error(stage.id + ": the checkpoint to evaluate, " + checkpoint +
                               ", does not exist (the training kept no checkpoint at that step?)");
    }
  }
  const int64_t done_at_start =
      stage.kind == StageKind::kTraining ? CheckpointStep(resume) : UnitsDone(stage, protocol_);
  std::string children;
  for (const auto& [program, build] : child_builds_) children += ", " + program + " " + build;
  std::ofstream(log, std::ios::app) << "\n"
                                    << kCallMarker << stage.id << " from " << done_at_start
                                    << ", build " << BuildCommit() << children << "\n";
  std::fprintf(progress_, "experiment %s: stage %zu/%zu %s%s\n", protocol_.name.c_str(),
               stage_index_ + 1, stages_.size(), stage.id.c_str(),
               resume.empty()
                   ? (done_at_start > 0 ? " (continuing)" : "")
                   : (" (resuming from " + fs::path(resume).filename().string() + ")").c_str());
  const double started_s = NowS();
  std::unique_ptr<ChildProcess> policy;
  if (stage.kind == StageKind::kEvaluation) {
    policy = std::make_unique<ChildProcess>(ServeCommand(protocol_, stage, context_),
                                            LogPath(protocol_, stage, "_serve"));
  }
  ChildProcess main(
      StageCommand(protocol_, stage, context_, resume), log,
      stage.kind == StageKind::kTraining ? kTrainingStopTimeoutMs : kDefaultStopTimeoutMs);
  last_print_s_ = NowS();
  double recorded_s = NowS();
  bool stopping = false;
  while (main.Running()) {
    // A runner killed outright (SIGKILL, a session that ends) keeps the stage's wall time up to
    // its last write, not only that of the runs that ended or were stopped.
    if (NowS() - recorded_s >= kRecordWallEveryS) {
      recorded_s = NowS();
      record["wall_s"] = wall_before + (recorded_s - started_s);
      WriteJsonAtomically(dir / kRecordFile, record);
    }
    if (stop_requested()) {
      // The child ends what it is doing (a training its step, which it checkpoints); a stage it
      // completed meanwhile counts below.
      std::fprintf(progress_, "experiment %s: stopping %s\n", protocol_.name.c_str(),
                   stage.id.c_str());
      stopping = true;
      main.Stop();
      break;
    }
    if (policy && !policy->Running()) {
      if (stop_requested()) continue;  // the stop, not a failure: the top of the loop takes it
      main.Stop();
      throw std::runtime_error(stage.id + ": the policy exited (code " +
                               std::to_string(policy->Wait()) + "); its log " +
                               LogPath(protocol_, stage, "_serve") +
                               " ends:" + LogTail(LogPath(protocol_, stage, "_serve")));
    }
    PrintProgress(stage, done_at_start, started_s, false);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const int code = main.Wait();
  if (policy) policy->Stop();
  const double run_s = NowS() - started_s;
  record["wall_s"] = wall_before + run_s;
  bool complete = code == 0;
  switch (stage.kind) {
    case StageKind::kDemonstrations:
      complete = complete && CountFinishedEpisodes(dir) == stage.episodes;
      break;
    case StageKind::kTraining:
      complete = complete && fs::exists(dir / "final" / "config.json");
      break;
    case StageKind::kEvaluation:
      complete = complete && fs::exists(dir / "summary.json");
      break;
  }
  if (!complete) WriteJsonAtomically(dir / kRecordFile, record);
  // A child that ended just before the runner saw the stop ended because of it.
  stopping = stopping || stop_requested();
  // A training stopped by a signal from elsewhere also kept its steps: not a failure either.
  if (!complete &&
      (stopping || (stage.kind == StageKind::kTraining && code == msact::kExitStopped))) {
    if (stage.kind == StageKind::kTraining && code != msact::kExitStopped) {
      std::fprintf(progress_,
                   "experiment %s: the stopped training exited with code %d, not after a "
                   "checkpoint of its step: it resumes from its newest checkpoint; see %s\n",
                   protocol_.name.c_str(), code, log.c_str());
    }
    std::fprintf(progress_, "experiment %s: stopped during %s; run the same command to continue\n",
                 protocol_.name.c_str(), stage.id.c_str());
    return false;
  }
  if (!complete) {
    throw std::runtime_error(stage.id + " failed (exit code " + std::to_string(code) +
                             "); its log " + log + " ends:" + LogTail(log));
  }
  const int64_t units_run = UnitsTotal(stage) - done_at_start;
  if (units_run > 0) record["seconds_per_unit"] = run_s / static_cast<double>(units_run);
  record["complete"] = true;
  record["build"] = BuildCommit();
  nlohmann::json child_builds = nlohmann::json::object();
  for (const auto& [program, build] : child_builds_) child_builds[program] = build;
  record["child_builds"] = std::move(child_builds);
  WriteJsonAtomically(dir / kRecordFile, record);
  PrintProgress(stage, done_at_start, started_s, true);
  return true;
}

void ExperimentRunner::PrintProgress(const Stage& stage, int64_t done_at_start, double started_s,
                                     bool force) {
  const double now = NowS();
  if (!force && now - last_print_s_ < kProgressIntervalS) return;
  last_print_s_ = now;
  const int64_t done = UnitsDone(stage, protocol_);
  const int64_t total = UnitsTotal(stage);
  // Seconds per unit: this stage's own rate so far, else what earlier stages measured. One
  // read of every stage record serves both the rates and which stages are left.
  std::map<std::string, std::vector<double>> measured;
  std::vector<bool> complete(stages_.size(), false);
  for (size_t i = 0; i < stages_.size(); ++i) {
    const fs::path record_path = fs::path(stages_[i].dir) / kRecordFile;
    std::error_code ec;
    if (!fs::exists(record_path, ec)) continue;
    const json r = ReadJson(record_path);
    complete[i] = r.value("complete", false);
    if (r.contains("seconds_per_unit")) {
      measured[RateKey(stages_[i])].push_back(r["seconds_per_unit"].get<double>());
    }
  }
  const double own_rate =
      done > done_at_start ? (now - started_s) / static_cast<double>(done - done_at_start) : -1;
  auto rate_of = [&](const Stage& s) -> double {
    if (&s == &stage && own_rate > 0) return own_rate;
    auto it = measured.find(RateKey(s));
    if (it == measured.end() && s.kind == StageKind::kTraining) {
      // Another variant's rate is a rough guess, better than none.
      for (auto other = measured.begin(); other != measured.end(); ++other) {
        if (other->first.rfind("training/", 0) == 0) it = other;
      }
    }
    if (it == measured.end()) return -1;
    double sum = 0;
    for (double r : it->second) sum += r;
    return sum / static_cast<double>(it->second.size());
  };
  const double stage_rate = rate_of(stage);
  const double stage_eta = stage_rate > 0 ? stage_rate * static_cast<double>(total - done) : -1;
  // The experiment's: the stages whose kind has been timed, with "+" when some has not.
  bool untimed = stage_eta < 0;
  double experiment_eta = std::max(0.0, stage_eta);
  for (size_t i = stage_index_ + 1; i < stages_.size(); ++i) {
    if (complete[i]) continue;
    const Stage& s = stages_[i];
    const double r = rate_of(s);
    if (r > 0) {
      experiment_eta += r * static_cast<double>(UnitsTotal(s));
    } else {
      untimed = true;
    }
  }
  auto eta = [](double s) { return s < 0 ? std::string("?") : ProgressBar::FormatDuration(s); };
  const std::string experiment_text =
      experiment_eta > 0 || !untimed ? eta(experiment_eta) + (untimed ? "+" : "") : "?";
  const char* units = stage.kind == StageKind::kTraining ? "steps" : "episodes";
  std::fprintf(progress_,
               "experiment %s: stage %zu/%zu %s  %lld/%lld %s, %s elapsed, stage ETA %s, "
               "experiment ETA %s\n",
               protocol_.name.c_str(), stage_index_ + 1, stages_.size(), stage.id.c_str(),
               static_cast<long long>(done), static_cast<long long>(total), units,
               ProgressBar::FormatDuration(now - started_s).c_str(), eta(stage_eta).c_str(),
               experiment_text.c_str());
  std::fflush(progress_);
}

}  // namespace msact::experiment
