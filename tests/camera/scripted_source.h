#pragma once

// A CameraSource whose behaviour a test scripts while the service runs it on a capture thread.

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "services/camera/camera_source.h"
#include "services/camera/frame_timing.h"

namespace msact::camera::testing {

/// What a ScriptedSource does now; the test flips it from its own thread.
enum class ScriptMode {
  kDeliver,    ///< a frame every period
  kStall,      ///< Read() waits a little and returns kTimeout (a silent camera)
  kUnplugged,  ///< Read() fails with kDeviceError, Open() throws CameraError
  kEnd,        ///< Read() returns kEndOfStream
  kGarbage,    ///< a frame every period, of bytes no encoder can use (half a frame's)
};

/// Shared between the test and the source (owned by the test, outlives the source).
struct ScriptControl {
  std::atomic<ScriptMode> mode{ScriptMode::kDeliver};
  std::atomic<int> opens{0};  ///< successful
  std::atomic<int> failed_opens{0};
  std::atomic<int> closes{0};
  std::atomic<int64_t> frames{0};
  std::mutex mutex;
  std::map<int64_t, std::vector<uint8_t>> delivered;  ///< frame_index -> bytes handed out
};

/// Delivers test-pattern frames of `camera` at its frame rate, paced on the clock like
/// PatternSource, as BGR8 or, with `jpeg`, as JPEG bytes encoded in advance (so the bytes are
/// exactly those a pass-through must publish; each one is recorded in control->delivered).
/// frame_index advances by one per delivered frame. Thread: see CameraSource.
class ScriptedSource final : public CameraSource {
 public:
  ScriptedSource(const CameraConfig& camera, bool jpeg, ScriptControl* control, Clock* clock);

  std::string Describe() const override { return "scripted"; }
  void Open() override;
  ReadResult Read(CapturedFrame* frame) override;
  void Close() override { ++control_->closes; }

 private:
  CameraConfig camera_;
  bool jpeg_;
  ScriptControl* control_;
  Clock* clock_;
  FramePacer pacer_;
  std::vector<std::vector<uint8_t>> jpegs_;  // a few distinct frames, cycled
  int64_t next_index_ = 0;
};

}  // namespace msact::camera::testing
