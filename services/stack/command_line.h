#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace msact::stack {

/// Thrown for a command line that cannot be split (an unterminated quote, a trailing \).
class CommandLineError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Splits a stack file's `command` string into argv words the way sh splits a simple command,
/// without any of sh's other features (no globbing, pipes, redirection or variables: the stack
/// file expands ${...} itself, per word, so a value with spaces stays one argument):
/// words are separated by blanks; '...' is literal; in "..." a backslash escapes " \ and $;
/// outside quotes a backslash escapes the next character. @throws CommandLineError.
std::vector<std::string> SplitCommandLine(const std::string& line);

/// The inverse for display: words joined by spaces, each quoted for sh when it needs it, so a
/// printed command can be pasted into a shell.
std::string JoinCommandLine(const std::vector<std::string>& words);

}  // namespace msact::stack
