#pragma once

#include <cstdint>
#include <string>

namespace msact {

/// "step_<N>", zero-padded to 8 digits: the directory (under `<run>/checkpoints/`) into which
/// `msact-policy train` writes the checkpoint of step N, and where `msact-experiment` and a
/// resumed training look for it. Sorting the names sorts the steps.
std::string CheckpointDirName(int64_t step);

}  // namespace msact
