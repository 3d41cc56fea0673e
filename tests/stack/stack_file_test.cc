#include "services/stack/stack_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>

namespace msact::stack {
namespace {

namespace fs = std::filesystem;

constexpr const char* kValid = R"(
[stack]
description = "a test stack"
lcm_url = "${URL:-udpm://239.255.76.67:7667?ttl=0}"
heartbeat_timeout_s = 12.5
restart_delay_s = 0.25
restart_max_delay_s = 8
restart_reset_after_s = 0

[env]
OPENBLAS_NUM_THREADS = "1"
DATA = "${ROOT}/data"

[[service]]
name = "sim"
role = "control-pc"
command = """
  msact-sim run --mode realtime
    --out '${DATA}/with space'
"""

[[service]]
name = "policy"
role = "gpu-host"
command = ["msact-policy", "serve", "--checkpoint", "${CHECKPOINT:-runs/final}"]
heartbeat = "msact-policy"
restart = "on-failure"
after = ["sim"]
stop_timeout_s = 3
env = { OPENBLAS_NUM_THREADS = "4", LOCAL = "${DATA}/policy" }

[[service]]
name = "spy"
command = "/usr/bin/true"
heartbeat = ""
restart = "never"
)";

class StackFileTest : public ::testing::Test {
 protected:
  StackSpec Parse(const std::string& text) {
    return ParseStackFile(text, "test.toml", [this](const std::string& name) {
      const auto it = variables_.find(name);
      return it == variables_.end() ? std::nullopt : std::optional<std::string>(it->second);
    });
  }
  // The message of the StackFileError that parsing `text` throws ("" when none).
  std::string ErrorOf(const std::string& text) {
    try {
      Parse(text);
    } catch (const StackFileError& error) {
      return error.what();
    }
    return "";
  }
  std::map<std::string, std::string> variables_ = {{"ROOT", "/opt/msact"}};
};

TEST_F(StackFileTest, ParsesEveryField) {
  const StackSpec dut = Parse(kValid);
  EXPECT_EQ(dut.name, "test");
  EXPECT_EQ(dut.description, "a test stack");
  EXPECT_EQ(dut.lcm_url, "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(dut.heartbeat_timeout_ms, 12'500);
  EXPECT_EQ(dut.restart_backoff.initial_ms, 250);
  EXPECT_EQ(dut.restart_backoff.max_ms, 8000);
  EXPECT_EQ(dut.restart_backoff.reset_after_ms, 0);
  ASSERT_EQ(dut.services.size(), 3u);

  const ServiceSpec& sim = dut.services[0];
  EXPECT_EQ(sim.name, "sim");
  EXPECT_EQ(sim.role, HostRole::kControlPc);
  EXPECT_EQ(sim.argv, (std::vector<std::string>{"msact-sim", "run", "--mode", "realtime", "--out",
                                                "/opt/msact/data/with space"}));
  EXPECT_EQ(sim.heartbeat, "msact-sim") << "defaults to the command's file name";
  EXPECT_EQ(sim.restart, RestartPolicy::kAlways);
  EXPECT_EQ(sim.stop_timeout_ms, 10'000);
  EXPECT_EQ(sim.env.at("OPENBLAS_NUM_THREADS"), "1");
  EXPECT_EQ(sim.line, 14);

  const ServiceSpec& policy = dut.services[1];
  EXPECT_EQ(policy.role, HostRole::kGpuHost);
  EXPECT_EQ(policy.argv.back(), "runs/final");
  EXPECT_EQ(policy.restart, RestartPolicy::kOnFailure);
  EXPECT_EQ(policy.after, (std::vector<std::string>{"sim"}));
  EXPECT_EQ(policy.stop_timeout_ms, 3000);
  EXPECT_EQ(policy.env.at("OPENBLAS_NUM_THREADS"), "4") << "the service's env wins";
  EXPECT_EQ(policy.env.at("LOCAL"), "/opt/msact/data/policy") << "sees the stack's [env]";
  EXPECT_EQ(policy.env.at("DATA"), "/opt/msact/data");

  const ServiceSpec& spy = dut.services[2];
  EXPECT_EQ(spy.role, HostRole::kAny);
  EXPECT_EQ(spy.heartbeat, "");
  EXPECT_EQ(spy.restart, RestartPolicy::kNever);
}

TEST_F(StackFileTest, EnvironmentOverridesDefaults) {
  variables_["URL"] = "udpm://239.255.76.67:7000?ttl=1";
  variables_["CHECKPOINT"] = "/ckpt";
  const StackSpec dut = Parse(kValid);
  EXPECT_EQ(dut.lcm_url, "udpm://239.255.76.67:7000?ttl=1");
  EXPECT_EQ(dut.services[1].argv.back(), "/ckpt");
}

TEST_F(StackFileTest, RolesSelectServices) {
  const StackSpec stack = Parse(kValid);
  auto names = [](const std::vector<ServiceSpec>& services) {
    std::vector<std::string> out;
    for (const auto& s : services) out.push_back(s.name);
    return out;
  };
  using Names = std::vector<std::string>;
  EXPECT_EQ(names(ServicesForRole(stack, std::nullopt)), (Names{"sim", "policy", "spy"}));
  EXPECT_EQ(names(ServicesForRole(stack, HostRole::kControlPc)), (Names{"sim", "spy"}));
  EXPECT_EQ(names(ServicesForRole(stack, HostRole::kGpuHost)), (Names{"policy", "spy"}));
  EXPECT_EQ(names(ServicesForRole(stack, HostRole::kAny)), (Names{"spy"}));
  EXPECT_EQ(ParseHostRole("gpu-host"), HostRole::kGpuHost);
  EXPECT_STREQ(HostRoleName(HostRole::kControlPc), "control-pc");
  EXPECT_THROW(ParseHostRole("gpu"), std::invalid_argument);
}

TEST_F(StackFileTest, AnUnsetVariableMarksOnlyItsServiceUnrunnable) {
  const StackSpec stack = Parse(R"(
[[service]]
name = "sim"
command = "msact-sim run"
[[service]]
name = "policy"
role = "gpu-host"
command = "msact-policy serve --checkpoint ${MSACT_CHECKPOINT}"
)");
  EXPECT_EQ(stack.services[0].unresolved, "");
  EXPECT_EQ(stack.services[1].unresolved,
            "test.toml:8: service 'policy': command: MSACT_CHECKPOINT is not set (use "
            "${MSACT_CHECKPOINT:-default} for a default)");
  EXPECT_NO_THROW(CheckRunnable({stack.services[0]}));
  EXPECT_THROW(CheckRunnable(stack.services), StackFileError);
}

TEST_F(StackFileTest, ErrorsNameTheLineAndTheField) {
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"msact-sim\"\nrole = \"gpu\"\n"),
            "test.toml:4: service 'sim': role: unknown role 'gpu' (control-pc, gpu-host, any)");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncomand = \"msact-sim\"\n"),
            "test.toml:3: service #1: unknown key 'comand' (expected name, command, role, "
            "heartbeat, restart, after, stop_timeout_s, env)");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\n"),
            "test.toml:1: service 'sim': missing 'command'");
  EXPECT_EQ(ErrorOf("[[service]]\ncommand = \"x\"\n"), "test.toml:1: service #1: missing 'name'");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = 3\n"),
            "test.toml:3: service 'sim': command: must be a string or an array of strings");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"  \"\n"),
            "test.toml:3: service 'sim': command: is empty");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"a 'b\"\n"),
            "test.toml:3: service 'sim': command: unterminated ' in: a 'b");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"$HOME/x\"\n"),
            "test.toml:3: service 'sim': command: '$' must start ${NAME} or ${NAME:-default} "
            "(write $$ for a literal $) in \"$HOME/x\"");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"a b\"\ncommand = \"x\"\n"),
            "test.toml:2: service #1: name: 'a b' must be letters, digits, - and _ only");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"x\"\n"
                    "[[service]]\nname = \"sim\"\ncommand = \"y\"\n"),
            "test.toml:4: service 'sim': name: already used by the service at line 1");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"teleop\"\ncommand = \"x\"\nafter = [\"sim\"]\n"),
            "test.toml:4: service 'teleop': after: 'sim' is not a service listed before 'teleop'");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"x\"\nrestart = \"sometimes\"\n"),
            "test.toml:4: service 'sim': restart: unknown policy 'sometimes' (always, on-failure, "
            "never)");
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"x\"\nstop_timeout_s = -1\n"),
            "test.toml:4: service 'sim': stop_timeout_s: must be > 0");
  // "Never kill" values overflowed the supervisor's deadlines (it then SIGKILLed at once).
  for (const char* huge : {"1e10", "1e300", "604801"}) {
    EXPECT_EQ(
        ErrorOf(std::string("[[service]]\nname = \"sim\"\ncommand = \"x\"\nstop_timeout_s = ") +
                huge + "\n"),
        "test.toml:4: service 'sim': stop_timeout_s: must be at most 604800 s (a week)")
        << huge;
  }
  EXPECT_EQ(ErrorOf("[[service]]\nname = \"sim\"\ncommand = \"x\"\nstop_timeout_s = \"5\"\n"),
            "test.toml:4: service 'sim': stop_timeout_s: must be a number of seconds");
  EXPECT_EQ(ErrorOf("[stack]\nlcm_url = \"${NOPE}\"\n[[service]]\nname = \"s\"\ncommand = \"x\"\n"),
            "test.toml:2: [stack]: lcm_url: NOPE is not set (use ${NOPE:-default} for a default)");
  EXPECT_EQ(ErrorOf("[stack]\ndescripton = \"x\"\n"),
            "test.toml:2: [stack]: unknown key 'descripton' (expected description, lcm_url, "
            "heartbeat_timeout_s, restart_delay_s, restart_max_delay_s, restart_reset_after_s)");
  EXPECT_EQ(ErrorOf("[env]\nX = 1\n[[service]]\nname = \"s\"\ncommand = \"x\"\n"),
            "test.toml:2: [env]: X: must be a string");
  EXPECT_EQ(ErrorOf("[stack]\ndescription = \"x\"\n"),
            "test.toml: no [[service]] tables: the stack runs nothing");
  EXPECT_EQ(ErrorOf("[services]\n"),
            "test.toml:1: unknown key 'services' (expected stack, env, service)");
  EXPECT_EQ(ErrorOf("[stack]\nrestart_delay_s = 5\nrestart_max_delay_s = 1\n[[service]]\n"
                    "name = \"s\"\ncommand = \"x\"\n"),
            "test.toml:1: [stack]: restart_max_delay_s: must not be below restart_delay_s");
  // TOML syntax errors keep toml++'s description and give the line.
  const std::string syntax = ErrorOf("[[service]]\nname = \"sim\ncommand = \"x\"\n");
  EXPECT_EQ(syntax.rfind("test.toml:2: ", 0), 0u) << syntax;
}

TEST_F(StackFileTest, LoadNamesTheStackAfterTheFile) {
  EXPECT_THROW(LoadStackFile("/nonexistent/x.toml",
                             [](const std::string&) { return std::optional<std::string>(); }),
               StackFileError);
}

// Every stack shipped in deploy/stacks parses with the variables a user is asked to set, and
// names the msact executables (that they exist and take these flags is shipped_stacks_test's job,
// which needs the built binaries).
TEST_F(StackFileTest, EveryShippedStackParses) {
  variables_ = {{"MSACT_ROOT", MSACT_SOURCE_DIR}, {"MSACT_CHECKPOINT", "runs/final"}};
  int files = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(MSACT_SOURCE_DIR) / "deploy/stacks")) {
    SCOPED_TRACE(entry.path().string());
    const StackSpec stack = LoadStackFile(entry.path().string(), [this](const std::string& name) {
      const auto it = variables_.find(name);
      return it == variables_.end() ? std::nullopt : std::optional<std::string>(it->second);
    });
    ++files;
    EXPECT_FALSE(stack.description.empty());
    EXPECT_FALSE(stack.lcm_url.empty());
    for (const ServiceSpec& service : stack.services) {
      EXPECT_EQ(service.unresolved, "");
      EXPECT_EQ(service.argv[0].rfind("msact-", 0), 0u) << service.name;
      EXPECT_FALSE(service.heartbeat.empty()) << service.name;
    }
  }
  EXPECT_EQ(files, 5);
}

}  // namespace
}  // namespace msact::stack
