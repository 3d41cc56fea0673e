#pragma once

#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace msact::stack {

/// Thrown for a malformed `${...}` reference or a variable that is unset and has no default.
class SubstitutionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown for a variable that is unset and has no default (a SubstitutionError too).
class UnsetVariableError : public SubstitutionError {
 public:
  using SubstitutionError::SubstitutionError;
};

/// Value of a variable, or std::nullopt when it is unset.
using VariableLookup = std::function<std::optional<std::string>(const std::string& name)>;

/// Expands the variable references of a stack-file string, sh-style but strict:
///   ${NAME}           the value; an unset NAME is an error (a typo must not start a service with
///                     an empty flag value)
///   ${NAME:-default}  the value, or `default` (itself expanded) when NAME is unset or empty
///   $$                a literal $
/// Any other `$` is an error, so `$HOME` (which sh would expand) is caught instead of passed on.
/// NAME is [A-Za-z_][A-Za-z0-9_]*. Defaults nest at most 16 deep, and neither the text nor its
/// expansion may exceed 1 MiB. Pure: the caller decides what `lookup` sees.
/// @throws UnsetVariableError for an unset NAME without default, SubstitutionError for a
/// malformed reference or one beyond the bounds; both name it.
std::string ExpandVariables(const std::string& text, const VariableLookup& lookup);

}  // namespace msact::stack
