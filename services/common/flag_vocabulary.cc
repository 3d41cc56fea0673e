#include "services/common/flag_vocabulary.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>

#include "services/common/image_size.h"

namespace msact {
namespace {

constexpr double kMaxDurationS = 24 * 3600.0;

const std::map<std::string, double>& UnitSeconds() {
  static const std::map<std::string, double> units = {
      {"us", 1e-6}, {"ms", 1e-3}, {"s", 1}, {"min", 60}, {"h", 3600}};
  return units;
}

std::string Refusal(const std::string& value) {
  return "'" + value + "' is not a duration: give a number and its unit (500us, 60ms, 20s, " +
         "1.5min, 2h), at most 24h";
}

// Rewrites the flag's text into the field's unit, so that CLI11 stores a plain number.
CLI::Validator DurationTransform(double field_unit_s, bool whole) {
  return CLI::Validator(
      [field_unit_s, whole](std::string& value) -> std::string {
        const std::optional<double> seconds = ParseDurationS(value);
        if (!seconds) return Refusal(value);
        const double in_field_unit = *seconds / field_unit_s;
        if (whole) {
          value = std::to_string(std::llround(in_field_unit));
        } else {
          char text[64];
          std::snprintf(text, sizeof text, "%.17g", in_field_unit);
          value = text;
        }
        return std::string();
      },
      "");
}

}  // namespace

std::optional<double> ParseDurationS(const std::string& text) {
  if (text.empty()) return std::nullopt;
  const char* begin = text.c_str();
  char* end = nullptr;
  const double number = std::strtod(begin, &end);
  if (end == begin || !std::isfinite(number) || number < 0) return std::nullopt;
  const auto unit = UnitSeconds().find(std::string(end));
  if (unit == UnitSeconds().end()) return std::nullopt;
  const double seconds = number * unit->second;
  if (seconds > kMaxDurationS) return std::nullopt;
  return seconds;
}

std::string DurationText(double seconds) {
  const char* unit = "s";
  double value = seconds;
  if (seconds != 0 && seconds < 1e-3) {
    unit = "us";
    value = seconds * 1e6;
  } else if (seconds != 0 && seconds < 1) {
    unit = "ms";
    value = seconds * 1e3;
  }
  char text[64];
  std::snprintf(text, sizeof text, "%g%s", value, unit);
  return text;
}

CLI::Option* AddDurationOption(CLI::App* app, const std::string& name, int64_t* field_us,
                               const std::string& description) {
  return app->add_option(name, *field_us, description)
      ->transform(DurationTransform(1e-6, /*whole=*/true))
      ->default_str(DurationText(static_cast<double>(*field_us) * 1e-6))
      ->type_name("DURATION");
}

CLI::Option* AddDurationOption(CLI::App* app, const std::string& name, double* field_s,
                               const std::string& description) {
  return app->add_option(name, *field_s, description)
      ->transform(DurationTransform(1, /*whole=*/false))
      ->default_str(DurationText(*field_s))
      ->type_name("DURATION");
}

CLI::Validator ImageSizeCheck() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        int height_px = 0, width_px = 0;
        try {
          ParseImageSize(value, &height_px, &width_px);
        } catch (const std::invalid_argument& error) {
          return error.what();
        }
        return std::string();
      },
      "HxW");
}

}  // namespace msact
