#include "services/stack/systemd_units.h"

#include <gtest/gtest.h>

namespace msact::stack {
namespace {

class StackSystemdUnitsTest : public ::testing::Test {
 protected:
  StackSystemdUnitsTest() {
    stack_.name = "real-policy";
    for (const auto& [name, timeout_ms] :
         std::vector<std::pair<std::string, int64_t>>{{"cameras", 10'000}, {"arms", 30'000}}) {
      ServiceSpec s;
      s.name = name;
      s.stop_timeout_ms = timeout_ms;
      stack_.services.push_back(s);
    }
    settings_.msact_stack = "/opt/msact/build/bin/msact-stack";
    settings_.stack_file = "/opt/msact/deploy/stacks/real-policy.toml";
    settings_.role = "control-pc";
    settings_.run_dir = "/root/.local/state/msact/real-policy";
    settings_.working_dir = "/opt/msact";
    settings_.setup_network = "/opt/msact/deploy/setup-network";
    settings_.environment = {{"MSACT_CAMERA_CONFIG", "/etc/msact/cams 100%.json"}};
  }
  StackSpec stack_;
  SystemdUnitSettings settings_;
};

TEST_F(StackSystemdUnitsTest, OneUnitPerStackAndRoleRunningTheSupervisorInTheForeground) {
  const std::vector<UnitFile> units = MakeSystemdUnits(stack_, stack_.services, settings_);
  ASSERT_EQ(units.size(), 2u);
  EXPECT_EQ(units[0].name, "msact-real-policy-control-pc.service");
  const std::string& text = units[0].text;
  for (const char* line :
       {"Description=msact stack real-policy (control-pc): cameras, arms\n",
        "ExecStart=/opt/msact/build/bin/msact-stack up /opt/msact/deploy/stacks/real-policy.toml "
        "--run-dir /root/.local/state/msact/real-policy --role control-pc\n",
        "WorkingDirectory=/opt/msact\n", "KillMode=mixed\n", "KillSignal=SIGTERM\n",
        "TimeoutStopSec=50\n", "Restart=on-failure\n", "Requires=msact-network.service\n",
        "After=network-online.target msact-network.service\n",
        "Environment=\"MSACT_CAMERA_CONFIG=/etc/msact/cams 100%%.json\"\n",
        "WantedBy=multi-user.target\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line << " in\n" << text;
  }
  EXPECT_EQ(text.find("User="), std::string::npos);
  EXPECT_EQ(units[1].name, "msact-network.service");
  EXPECT_NE(units[1].text.find("Type=oneshot\n"), std::string::npos);
  EXPECT_NE(units[1].text.find("ExecStart=/opt/msact/deploy/setup-network\n"), std::string::npos);
}

TEST_F(StackSystemdUnitsTest, WholeStackUserUrlAndNoNetworkUnit) {
  settings_.role = "";
  settings_.user = "robot";
  settings_.setup_network = "";
  settings_.lcm_url = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=16777216";
  const std::vector<UnitFile> units = MakeSystemdUnits(stack_, stack_.services, settings_);
  ASSERT_EQ(units.size(), 1u);
  EXPECT_EQ(units[0].name, "msact-real-policy.service");
  EXPECT_NE(units[0].text.find("User=robot\n"), std::string::npos);
  EXPECT_NE(
      units[0].text.find(" --lcm-url udpm://239.255.76.67:7667?ttl=1&recv_buf_size=16777216\n"),
      std::string::npos)
      << units[0].text;
  EXPECT_EQ(units[0].text.find("msact-network"), std::string::npos);
}

TEST_F(StackSystemdUnitsTest, ExecArgumentsAreEscapedForSystemd) {
  settings_.run_dir = "/var/lib/my stacks/$HOME%";
  const std::string text = MakeSystemdUnits(stack_, stack_.services, settings_)[0].text;
  EXPECT_NE(text.find("--run-dir \"/var/lib/my stacks/$$HOME%%\""), std::string::npos) << text;
}

}  // namespace
}  // namespace msact::stack
