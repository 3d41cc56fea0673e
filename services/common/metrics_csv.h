#pragma once

#include <cstdint>
#include <cstdlib>
#include <istream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace msact {

/// One row of a training run's metrics.csv: the mean losses of `--log-interval` training steps
/// (split "train") or one validation (split "val") at `step`, and the run's seconds so far.
/// Losses are unitless; a non-finite one is written and read as nan/inf. The trainer writes the
/// file (services/policy/train/training_log.h) and the experiment report reads it: both go
/// through this one definition of its columns.
struct MetricsRow {
  static constexpr char kHeader[] = "step,split,total,reconstruction,kl,attention,elapsed_s";

  int64_t step = 0;
  std::string split;  ///< "train" or "val"
  double total = 0, reconstruction = 0, kl = 0, attention = 0;
  double elapsed_s = 0;

  /// The row as a CSV line, without the newline.
  std::string Format() const {
    std::ostringstream line;
    line << step << ',' << split << ',' << total << ',' << reconstruction << ',' << kl << ','
         << attention << ',' << elapsed_s;
    return line.str();
  }

  /// The row a CSV line holds; nullopt for the header and for anything that is not a row of
  /// seven fields: a kill or a full disk cuts the last line short, and a file can be anyone's.
  static std::optional<MetricsRow> Parse(const std::string& line) {
    std::vector<std::string> fields;
    std::stringstream in(line);
    for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
    if (fields.size() != 7 || line.back() == ',') return std::nullopt;
    auto number = [](const std::string& text, double* out) {
      char* end = nullptr;
      *out = std::strtod(text.c_str(), &end);
      return !text.empty() && *end == '\0';
    };
    MetricsRow row;
    char* step_end = nullptr;
    row.step = std::strtoll(fields[0].c_str(), &step_end, 10);
    row.split = fields[1];
    const bool whole = !fields[0].empty() && *step_end == '\0' &&
                       (row.split == "train" || row.split == "val") &&
                       number(fields[2], &row.total) && number(fields[3], &row.reconstruction) &&
                       number(fields[4], &row.kl) && number(fields[5], &row.attention) &&
                       number(fields[6], &row.elapsed_s);
    if (!whole) return std::nullopt;
    return row;
  }

  /// The whole rows of a metrics.csv, in order. A last line with no newline after it is no
  /// whole row even where it parses: "0.0625,36" is what a cut leaves of "0.0625,3600.5".
  static std::vector<MetricsRow> ReadAll(std::istream& in) {
    std::vector<MetricsRow> rows;
    for (std::string line; std::getline(in, line) && !in.eof();) {
      if (std::optional<MetricsRow> row = Parse(line)) rows.push_back(*row);
    }
    return rows;
  }
};

}  // namespace msact
