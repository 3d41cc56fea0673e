#pragma once
// The fixture of the log import tests (log_import_test for ImportLog, import_command_test for
// `msact-recorder import`): lcm-logger logs of the deterministic traffic of test_traffic.h,
// optionally with RECORDER_CONTROL messages, written as a live stack's logger would.

#include <gtest/gtest.h>

#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <string>
#include <vector>

#include "msact/recorder_control_t.hpp"
#include "msact/service_heartbeat_t.hpp"
#include "services/common/channels.h"
#include "services/recorder/log_import.h"
#include "services/recorder/recorder.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {

class LogImportTest : public RecorderFixture {
 protected:
  void SetUp() override { log_path_ = (dir_ / "traffic.lcmlog").string(); }

  template <typename Msg>
  void Write(lcm::LogFile* log, const std::string& channel, const Msg& msg, int64_t utime) {
    std::vector<uint8_t> bytes(msg.getEncodedSize());
    msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    WriteRaw(log, channel, bytes, utime);
  }
  void WriteRaw(lcm::LogFile* log, const std::string& channel, std::vector<uint8_t> bytes,
                int64_t utime) {
    lcm::LogEvent event;
    event.eventnum = 0;
    event.timestamp = utime;
    event.channel = channel;
    event.datalen = static_cast<int32_t>(bytes.size());
    event.data = bytes.data();
    ASSERT_EQ(log->writeEvent(&event), 0);
  }

  /// A RECORDER_CONTROL command (START: the next free index).
  static recorder_control_t Control(int8_t command, double duration_s = 0) {
    recorder_control_t control{};
    control.command = command;
    control.episode_index = -1;
    control.duration_s = duration_s;
    return control;
  }

  // 30 ticks of traffic, with `controls[k]` logged before tick k, and one garbage ALOHA_STATE
  // event at tick 7. The same messages are also fed to `live` in the same order.
  void WriteLog(const std::map<int64_t, recorder_control_t>& controls, Recorder* live) {
    lcm::LogFile log(log_path_, "w");
    ASSERT_TRUE(log.good());
    for (int64_t k = 0; k < 30; ++k) {
      const int64_t utime = Utime(k);
      if (const auto it = controls.find(k); it != controls.end()) {
        recorder_control_t control = it->second;
        control.utime = utime;
        Write(&log, kRecorderControlChannel, control, utime);
        std::string error;
        if (live) {
          ASSERT_TRUE(ApplyControl(control, live, &error)) << error;
        }
      }
      const image_t top = FrameAt(k, 0, false);
      const image_t front = FrameAt(k, 1, true);
      const arm_state_t state = test_traffic::State(k, utime);
      const arm_command_t command = test_traffic::Command(k, utime);
      Write(&log, "CAMERA_TOP", top, utime + 1);
      Write(&log, "CAMERA_FRONT", front, utime + 2);
      Write(&log, kStateChannel, state, utime + 3);
      Write(&log, kCommandChannel, command, utime + 4);
      Write(&log, "SERVICE_HEARTBEAT", service_heartbeat_t{}, utime + 5);  // ignored channel
      if (k == 7) WriteRaw(&log, kStateChannel, {1, 2, 3, 4, 5, 6, 7, 8, 9}, utime + 6);
      if (live) {
        live->OnFrame(0, top, utime + 1);
        live->OnFrame(1, front, utime + 2);
        live->OnState(state, utime + 3);
        live->OnCommand(command, utime + 4);
      }
    }
  }
  // With `control`, a RECORDER_CONTROL START (10 ticks) before tick 5.
  void WriteLog(bool control, Recorder* live) {
    std::map<int64_t, recorder_control_t> controls;
    if (control) controls[5] = Control(recorder_control_t::COMMAND_START, 0.2);
    WriteLog(controls, live);
  }

  std::string log_path_;
};

}  // namespace msact::recorder
