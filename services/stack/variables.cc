#include "services/stack/variables.h"

#include <cctype>

namespace msact::stack {
namespace {

// Bounds that keep a hostile or broken stack file from costing gigabytes: every nesting level
// copies its default, so 120 KB of nested ${A:-...} needed over 2 GB.
constexpr int kMaxNestingDepth = 16;
constexpr size_t kMaxExpandedBytes = 1 << 20;

bool IsNameStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool IsNameChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// The end of the `${...}` that opens at text[open] (index of its closing brace), honouring
// nested references in a default; npos when it is not closed.
size_t MatchingBrace(const std::string& text, size_t open) {
  int depth = 0;
  for (size_t i = open; i < text.size(); ++i) {
    if (text[i] == '$' && i + 1 < text.size() && text[i + 1] == '{') {
      ++depth;
      ++i;
    } else if (text[i] == '}' && --depth == 0) {
      return i;
    }
  }
  return std::string::npos;
}

// One reference's parts: `${NAME}` or `${NAME:-default}`.
struct Reference {
  std::string name;
  std::optional<std::string> fallback;
};

// Parses the inside of `${...}`; std::nullopt when it is not NAME or NAME:-default.
std::optional<Reference> ParseReference(const std::string& inside) {
  size_t i = 0;
  if (inside.empty() || !IsNameStart(inside[0])) return std::nullopt;
  while (i < inside.size() && IsNameChar(inside[i])) ++i;
  Reference ref{inside.substr(0, i), std::nullopt};
  if (i == inside.size()) return ref;
  if (inside.compare(i, 2, ":-") != 0) return std::nullopt;
  ref.fallback = inside.substr(i + 2);
  return ref;
}

/// The start of a long text, for messages (the whole of a 120 KB value would not help).
std::string Excerpt(const std::string& text) {
  constexpr size_t kShown = 80;
  return text.size() <= kShown ? text : text.substr(0, kShown) + "...";
}

std::string Expand(const std::string& text, const VariableLookup& lookup, int depth) {
  if (depth > kMaxNestingDepth) {
    throw SubstitutionError("${...:-...} nested deeper than " + std::to_string(kMaxNestingDepth) +
                            " levels in \"" + Excerpt(text) + "\"");
  }
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (out.size() > kMaxExpandedBytes) {
      throw SubstitutionError("expands to more than " + std::to_string(kMaxExpandedBytes) +
                              " bytes: \"" + Excerpt(text) + "\"");
    }
    if (text[i] != '$') {
      out += text[i];
      continue;
    }
    if (i + 1 < text.size() && text[i + 1] == '$') {
      out += '$';
      ++i;
      continue;
    }
    if (i + 1 >= text.size() || text[i + 1] != '{') {
      throw SubstitutionError(
          "'$' must start ${NAME} or ${NAME:-default} (write $$ for a "
          "literal $) in \"" +
          Excerpt(text) + "\"");
    }
    const size_t close = MatchingBrace(text, i);
    if (close == std::string::npos) {
      throw SubstitutionError("unterminated ${ in \"" + Excerpt(text) + "\"");
    }
    const std::string inside = text.substr(i + 2, close - i - 2);
    const std::optional<Reference> ref = ParseReference(inside);
    if (!ref) {
      throw SubstitutionError("bad reference ${" + Excerpt(inside) +
                              "}: expected ${NAME} or ${NAME:-default}");
    }
    const std::optional<std::string> value = lookup(ref->name);
    if (ref->fallback) {
      out += value && !value->empty() ? *value : Expand(*ref->fallback, lookup, depth + 1);
    } else if (value) {
      out += *value;
    } else {
      throw UnsetVariableError(ref->name + " is not set (use ${" + ref->name +
                               ":-default} for a default)");
    }
    i = close;
  }
  if (out.size() > kMaxExpandedBytes) {
    throw SubstitutionError("expands to more than " + std::to_string(kMaxExpandedBytes) +
                            " bytes: \"" + Excerpt(text) + "\"");
  }
  return out;
}

}  // namespace

std::string ExpandVariables(const std::string& text, const VariableLookup& lookup) {
  if (text.size() > kMaxExpandedBytes) {
    throw SubstitutionError("a value of " + std::to_string(text.size()) + " bytes (at most " +
                            std::to_string(kMaxExpandedBytes) + "): \"" + Excerpt(text) + "\"");
  }
  return Expand(text, lookup, 0);
}

}  // namespace msact::stack
