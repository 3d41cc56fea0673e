#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace msact {

// The words every msact-* command's flags share, so that a flag reads the same in every
// service and a malformed value is a flag error (exit 2) before anything starts:
// - a duration is a number and its unit, `500us`, `60ms`, `20s`, `1.5min`, `2h`, in [0, 24 h].
//   A bare number is refused — a unit is required, so that `--watchdog 60` cannot silently
//   mean a minute where 60 ms was meant;
// - an image size is HEIGHTxWIDTH in pixels, `480x640` (image_size.h).

/// [s] the duration `text` states, or nullopt when it is not one (no unit, an unknown unit,
/// negative, over 24 h, not a number).
std::optional<double> ParseDurationS(const std::string& text);

/// `seconds` as the flags write it: the largest unit that keeps it short ("60ms", "20s", "500us").
std::string DurationText(double seconds);

/// Adds `name` as a duration flag (see above) whose field holds whole microseconds; its help
/// shows the field's current value as the default.
CLI::Option* AddDurationOption(CLI::App* app, const std::string& name, int64_t* field_us,
                               const std::string& description);
/// The same for a field in seconds.
CLI::Option* AddDurationOption(CLI::App* app, const std::string& name, double* field_s,
                               const std::string& description);

/// A CLI11 check that the value is an image size ParseImageSize reads (`480x640`).
CLI::Validator ImageSizeCheck();

}  // namespace msact
