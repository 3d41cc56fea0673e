#pragma once
// A small two-task protocol and the fixture that parses it in a temporary directory (with the
// model file it names), shared by the tests of protocol, stage_plan, report and
// experiment_runner.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "services/experiment/protocol.h"
#include "tests/common/test_support.h"

namespace msact::experiment::testing {

// Tasks transfer_cube and insertion; variants act, msact (lr 3e-4) and msact_no_latt (no
// disturbance conditions); 3 evaluation episodes; checkpoint series 10, 20, 40; condition tint.
inline constexpr const char* kProtocol = R"(
output_dir = "out"
tasks = ["transfer_cube", "insertion"]
[demonstrations]
episodes = 4
image = "48x64"
[training]
model_config = "model.json"
steps = 40
threads = 2
[[variant]]
name = "act"
[[variant]]
name = "msact"
lr = 3e-4
[[variant]]
name = "msact_no_latt"
model = "msact"
attention_loss_weight = 0
conditions = []
[evaluation]
episodes = 3
series_steps = [10, 20, 40]
[evaluation.conditions]
tint = 2
)";

class ProtocolFixture : public ::testing::Test {
 protected:
  void SetUp() override { std::ofstream(dir_.path() / "model.json") << R"({"hidden_dim": 32})"; }
  Protocol Parse(const std::string& text) const {
    return ParseProtocol(text, "p.toml", dir_.path().string());
  }
  std::string Error(const std::string& text) const {
    try {
      Parse(text);
    } catch (const ProtocolError& error) {
      return error.what();
    }
    return "";
  }
  msact::testing::ScopedTempDir dir_{"msact_protocol"};
};

}  // namespace msact::experiment::testing
