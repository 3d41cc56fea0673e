#include "services/stack/stack_file.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "services/stack/command_line.h"

namespace msact::stack {
namespace {

const char* const kRoleNames = "control-pc, gpu-host, any";

// Turns problems into StackFileError messages that say where: "FILE:LINE: CONTEXT: FIELD: WHAT".
class Reporter {
 public:
  explicit Reporter(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(uint32_t line, const std::string& context, const std::string& what) const {
    std::string message = source_;
    if (line > 0) message += ":" + std::to_string(line);
    message += ": ";
    if (!context.empty()) message += context + ": ";
    throw StackFileError(message + what);
  }

 private:
  std::string source_;
};

uint32_t LineOf(const toml::node& node) { return node.source().begin.line; }

/// The longest duration a stack file may give [s].
constexpr double kMaxDurationS = 7 * 24 * 3600;

// The fields of one table: typed reads that expand ${...} and report the line of the field.
class Fields {
 public:
  /// With `unresolved`, an unset variable is recorded there (the first one) instead of thrown.
  Fields(const toml::table& table, std::string context, const Reporter& reporter,
         VariableLookup lookup, std::string* unresolved = nullptr)
      : table_(table),
        context_(std::move(context)),
        reporter_(reporter),
        lookup_(std::move(lookup)),
        unresolved_(unresolved) {}

  void RejectUnknownKeys(const std::vector<std::string>& allowed) const {
    for (auto&& [key, value] : table_) {
      if (std::find(allowed.begin(), allowed.end(), key.str()) != allowed.end()) continue;
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      reporter_.Fail(key.source().begin.line, context_,
                     "unknown key '" + std::string(key.str()) + "' (expected " + list + ")");
    }
  }

  const toml::node* Find(const std::string& key) const { return table_.get(key); }

  std::optional<std::string> String(const std::string& key) const {
    const toml::node* node = Find(key);
    if (node == nullptr) return std::nullopt;
    if (!node->is_string()) Fail(*node, key, "must be a string");
    return Expand(*node, key, node->as_string()->get());
  }

  std::string RequiredString(const std::string& key, uint32_t line) const {
    std::optional<std::string> value = String(key);
    if (!value) reporter_.Fail(line, context_, "missing '" + key + "'");
    return *value;
  }

  std::vector<std::string> StringList(const std::string& key) const {
    std::vector<std::string> out;
    const toml::node* node = Find(key);
    if (node == nullptr) return out;
    const toml::array* array = node->as_array();
    if (array == nullptr) Fail(*node, key, "must be an array of strings");
    for (const toml::node& element : *array) {
      if (!element.is_string()) Fail(element, key, "must be an array of strings");
      out.push_back(Expand(element, key, element.as_string()->get()));
    }
    return out;
  }

  /// A duration in seconds (integer or float) converted to ms; must be > 0 unless zero_ok.
  std::optional<int64_t> DurationMs(const std::string& key, bool zero_ok = false) const {
    const toml::node* node = Find(key);
    if (node == nullptr) return std::nullopt;
    std::optional<double> seconds = node->value<double>();
    if (!seconds || !(node->is_integer() || node->is_floating_point())) {
      Fail(*node, key, "must be a number of seconds");
    }
    if (!std::isfinite(*seconds) || *seconds < 0 || (*seconds == 0 && !zero_ok)) {
      Fail(*node, key, zero_ok ? "must be >= 0" : "must be > 0");
    }
    // Deadlines are computed in int64 nanoseconds: 1e10 s would overflow them (and the
    // supervisor would kill at once instead of waiting).
    if (*seconds > kMaxDurationS) {
      Fail(*node, key,
           "must be at most " + std::to_string(static_cast<int>(kMaxDurationS)) + " s (a week)");
    }
    return static_cast<int64_t>(std::llround(*seconds * 1000));
  }

  /// A table of string values (an environment), expanded.
  std::map<std::string, std::string> StringTable(const std::string& key) const {
    std::map<std::string, std::string> out;
    const toml::node* node = Find(key);
    if (node == nullptr) return out;
    const toml::table* table = node->as_table();
    if (table == nullptr) Fail(*node, key, "must be a table of strings");
    for (auto&& [name, value] : *table) {
      if (!value.is_string()) Fail(value, key + "." + std::string(name.str()), "must be a string");
      out[std::string(name.str())] =
          Expand(value, key + "." + std::string(name.str()), value.as_string()->get());
    }
    return out;
  }

  [[noreturn]] void Fail(const toml::node& node, const std::string& key,
                         const std::string& what) const {
    reporter_.Fail(LineOf(node), context_, key + ": " + what);
  }

  std::string Expand(const toml::node& node, const std::string& key,
                     const std::string& text) const {
    try {
      return ExpandVariables(text, lookup_);
    } catch (const UnsetVariableError& error) {
      if (unresolved_ == nullptr) Fail(node, key, error.what());
      if (unresolved_->empty()) {
        try {
          Fail(node, key, error.what());
        } catch (const StackFileError& located) {
          *unresolved_ = located.what();
        }
      }
      return "";
    } catch (const SubstitutionError& error) {
      Fail(node, key, error.what());
    }
  }

 private:
  const toml::table& table_;
  std::string context_;
  const Reporter& reporter_;
  VariableLookup lookup_;
  std::string* unresolved_;
};

// Looks `name` up in `first`, then falls back to `next`.
VariableLookup Overlay(const std::map<std::string, std::string>* first, VariableLookup next) {
  return [first, next = std::move(next)](const std::string& name) -> std::optional<std::string> {
    const auto it = first->find(name);
    if (it != first->end()) return it->second;
    return next(name);
  };
}

bool IsValidName(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
  });
}

std::vector<std::string> ParseCommand(const Fields& fields, const toml::node& node) {
  std::vector<std::string> argv;
  if (const auto* text = node.as_string()) {
    try {
      for (const std::string& word : SplitCommandLine(text->get())) {
        argv.push_back(fields.Expand(node, "command", word));
      }
    } catch (const CommandLineError& error) {
      fields.Fail(node, "command", error.what());
    }
  } else if (node.is_array()) {
    argv = fields.StringList("command");
  } else {
    fields.Fail(node, "command", "must be a string or an array of strings");
  }
  if (argv.empty()) fields.Fail(node, "command", "is empty");
  return argv;
}

ServiceSpec ParseService(const toml::table& table, size_t index, const StackSpec& stack,
                         const Reporter& reporter, const VariableLookup& stack_lookup) {
  ServiceSpec service;
  service.line = static_cast<int>(table.source().begin.line);
  const uint32_t line = table.source().begin.line;
  // The name first, unexpanded by the service's own env, so later messages can say which.
  const Fields outer(table, "service #" + std::to_string(index + 1), reporter, stack_lookup,
                     &service.unresolved);
  outer.RejectUnknownKeys(
      {"name", "command", "role", "heartbeat", "restart", "after", "stop_timeout_s", "env"});
  service.name = outer.RequiredString("name", line);
  if (!IsValidName(service.name)) {
    outer.Fail(*table.get("name"), "name",
               "'" + service.name + "' must be letters, digits, - and _ only");
  }
  service.env = stack.env;
  for (auto& [key, value] : outer.StringTable("env")) service.env[key] = value;
  const Fields fields(table, "service '" + service.name + "'", reporter,
                      Overlay(&service.env, stack_lookup), &service.unresolved);

  const toml::node* command = table.get("command");
  if (command == nullptr)
    reporter.Fail(line, "service '" + service.name + "'", "missing 'command'");
  service.argv = ParseCommand(fields, *command);

  if (const auto role = fields.String("role")) {
    try {
      service.role = ParseHostRole(*role);
    } catch (const std::invalid_argument&) {
      fields.Fail(*table.get("role"), "role", "unknown role '" + *role + "' (" + kRoleNames + ")");
    }
  }
  service.heartbeat = fields.String("heartbeat")
                          .value_or(std::filesystem::path(service.argv[0]).filename().string());
  if (const auto restart = fields.String("restart")) {
    if (*restart == "always") {
      service.restart = RestartPolicy::kAlways;
    } else if (*restart == "on-failure") {
      service.restart = RestartPolicy::kOnFailure;
    } else if (*restart == "never") {
      service.restart = RestartPolicy::kNever;
    } else {
      fields.Fail(*table.get("restart"), "restart",
                  "unknown policy '" + *restart + "' (always, on-failure, never)");
    }
  }
  service.after = fields.StringList("after");
  for (const std::string& dependency : service.after) {
    const bool listed_before =
        std::any_of(stack.services.begin(), stack.services.end(),
                    [&](const ServiceSpec& s) { return s.name == dependency; });
    if (!listed_before) {
      fields.Fail(*table.get("after"), "after",
                  "'" + dependency + "' is not a service listed before '" + service.name + "'");
    }
  }
  service.stop_timeout_ms = fields.DurationMs("stop_timeout_s").value_or(service.stop_timeout_ms);
  return service;
}

}  // namespace

HostRole ParseHostRole(const std::string& name) {
  if (name == "control-pc") return HostRole::kControlPc;
  if (name == "gpu-host") return HostRole::kGpuHost;
  if (name == "any") return HostRole::kAny;
  throw std::invalid_argument("unknown host role '" + name + "' (" + kRoleNames + ")");
}

const char* HostRoleName(HostRole role) {
  switch (role) {
    case HostRole::kControlPc:
      return "control-pc";
    case HostRole::kGpuHost:
      return "gpu-host";
    case HostRole::kAny:
      break;
  }
  return "any";
}

const char* RestartPolicyName(RestartPolicy policy) {
  switch (policy) {
    case RestartPolicy::kAlways:
      return "always";
    case RestartPolicy::kOnFailure:
      return "on-failure";
    case RestartPolicy::kNever:
      break;
  }
  return "never";
}

StackSpec ParseStackFile(const std::string& text, const std::string& source_name,
                         const VariableLookup& variables) {
  const Reporter reporter(source_name);
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& error) {
    reporter.Fail(error.source().begin.line, "", std::string(error.description()));
  }
  StackSpec stack;
  stack.source = source_name;
  stack.name = std::filesystem::path(source_name).stem().string();
  const Fields top(root, "", reporter, variables);
  top.RejectUnknownKeys({"stack", "env", "service"});

  if (const toml::node* env = root.get("env")) {
    if (!env->is_table()) top.Fail(*env, "env", "must be a table of strings");
    const Fields env_fields(*env->as_table(), "[env]", reporter, variables);
    for (auto&& [key, value] : *env->as_table()) {
      const std::string name(key.str());
      if (!value.is_string()) env_fields.Fail(value, name, "must be a string");
      stack.env[name] = env_fields.Expand(value, name, value.as_string()->get());
    }
  }
  const VariableLookup stack_lookup = Overlay(&stack.env, variables);

  if (const toml::node* header = root.get("stack")) {
    if (!header->is_table()) top.Fail(*header, "stack", "must be a table");
    const Fields fields(*header->as_table(), "[stack]", reporter, stack_lookup);
    fields.RejectUnknownKeys({"description", "lcm_url", "heartbeat_timeout_s", "restart_delay_s",
                              "restart_max_delay_s", "restart_reset_after_s"});
    stack.description = fields.String("description").value_or("");
    stack.lcm_url = fields.String("lcm_url").value_or("");
    stack.heartbeat_timeout_ms =
        fields.DurationMs("heartbeat_timeout_s").value_or(stack.heartbeat_timeout_ms);
    BackoffConfig& backoff = stack.restart_backoff;
    backoff.initial_ms = fields.DurationMs("restart_delay_s").value_or(backoff.initial_ms);
    backoff.max_ms = fields.DurationMs("restart_max_delay_s").value_or(backoff.max_ms);
    backoff.reset_after_ms =
        fields.DurationMs("restart_reset_after_s", true).value_or(backoff.reset_after_ms);
    if (backoff.max_ms < backoff.initial_ms) {
      fields.Fail(*header, "restart_max_delay_s", "must not be below restart_delay_s");
    }
  }

  const toml::node* services = root.get("service");
  if (services == nullptr) reporter.Fail(0, "", "no [[service]] tables: the stack runs nothing");
  const toml::array* array = services->as_array();
  if (array == nullptr || !array->is_array_of_tables()) {
    top.Fail(*services, "service", "must be [[service]] tables");
  }
  for (size_t i = 0; i < array->size(); ++i) {
    ServiceSpec service =
        ParseService(*array->get(i)->as_table(), i, stack, reporter, stack_lookup);
    for (const ServiceSpec& other : stack.services) {
      if (other.name == service.name) {
        reporter.Fail(static_cast<uint32_t>(service.line), "service '" + service.name + "'",
                      "name: already used by the service at line " + std::to_string(other.line));
      }
    }
    stack.services.push_back(std::move(service));
  }
  return stack;
}

StackSpec LoadStackFile(const std::string& path, const VariableLookup& variables) {
  std::ifstream in(path);
  if (!in) throw StackFileError(path + ": cannot read the stack file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseStackFile(text.str(), path, variables);
}

void CheckRunnable(const std::vector<ServiceSpec>& services) {
  for (const ServiceSpec& service : services) {
    if (!service.unresolved.empty()) throw StackFileError(service.unresolved);
  }
}

std::vector<ServiceSpec> ServicesForRole(const StackSpec& stack, std::optional<HostRole> role) {
  std::vector<ServiceSpec> out;
  for (const ServiceSpec& service : stack.services) {
    if (!role || service.role == *role || service.role == HostRole::kAny) out.push_back(service);
  }
  return out;
}

}  // namespace msact::stack
