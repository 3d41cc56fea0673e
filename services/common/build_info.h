#pragma once

namespace msact {

/// The git commit the binary was built from (`git describe --always --dirty`), or "unknown"
/// outside a git checkout. Regenerated at every build (cmake/BuildInfo.cmake), so results that
/// record it name the code that produced them.
const char* BuildCommit();

}  // namespace msact
