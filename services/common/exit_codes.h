#pragma once

#include <CLI/CLI.hpp>

#include <optional>

namespace msact {

/// The exit status of every msact-* executable. Header-only (CLI11 alone), so that the GPU
/// host's msact-policy, built without the services, keeps the same policy.
enum ExitStatus : int {
  kExitOk = 0,
  kExitFailure = 1,      ///< it ran and failed: a device, a file, the network, a lost process
  kExitConfigError = 2,  ///< it could not start as asked: a flag, a config file, a checkpoint
  /// SIGINT/SIGTERM stopped a job (train, an experiment) before its end; what it did is kept,
  /// and the same command continues it.
  kExitStopped = 3,
};

/// Parses the command line. Returns nullopt to go on, or the status to exit with: kExitOk after
/// --help, kExitConfigError (CLI11's message printed) for a malformed or missing flag.
inline std::optional<int> ParseFlags(CLI::App* app, int argc, char** argv) {
  try {
    app->parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int cli11_status = app->exit(error);
    return cli11_status == 0 ? kExitOk : kExitConfigError;
  }
  return std::nullopt;
}

}  // namespace msact
