#include "services/policy/train/training_log.h"

#include <cstdlib>
#include <optional>
#include <sstream>
#include <vector>

#include "services/common/line_plot.h"

namespace msact::policy {
namespace {

constexpr char kMetricsHeader[] = "step,split,total,reconstruction,kl,attention,elapsed_s";

/// One row of metrics.csv.
struct MetricsRow {
  int64_t step = 0;
  std::string split;
  double total = 0, reconstruction = 0, attention = 0;
};

// A row a run killed in the middle of writing it (or a full disk) cut short is no row: nullopt.
std::optional<MetricsRow> ParseRow(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
  if (fields.size() != 7) return std::nullopt;
  auto number = [](const std::string& text, double* out) {
    char* end = nullptr;
    *out = std::strtod(text.c_str(), &end);
    return !text.empty() && *end == '\0';
  };
  MetricsRow row;
  char* step_end = nullptr;
  row.step = std::strtoll(fields[0].c_str(), &step_end, 10);
  row.split = fields[1];
  double kl = 0, elapsed_s = 0;
  const bool whole =
      !fields[0].empty() && *step_end == '\0' && (row.split == "train" || row.split == "val") &&
      number(fields[2], &row.total) && number(fields[3], &row.reconstruction) &&
      number(fields[4], &kl) && number(fields[5], &row.attention) && number(fields[6], &elapsed_s);
  if (!whole) return std::nullopt;
  return row;
}

}  // namespace

TrainingLog::TrainingLog(const std::filesystem::path& out_dir,
                         std::optional<int64_t> resumed_at_step)
    : csv_path_(out_dir / "metrics.csv"), png_path_(out_dir / "loss_curve.png") {
  const bool keep = resumed_at_step && std::filesystem::exists(csv_path_);
  if (keep) {
    std::ifstream in(csv_path_);
    std::string kept, line;
    while (std::getline(in, line)) {
      // The header and every whole row of a step at or before the resumed one.
      const std::optional<MetricsRow> row = ParseRow(line);
      if (kept.empty() || (row && row->step <= *resumed_at_step)) kept += line + '\n';
    }
    const std::filesystem::path partial = csv_path_.string() + ".partial";
    std::ofstream out(partial, std::ios::trunc);
    out << kept;
    out.close();
    // A full disk keeps the CSV as it was, extra rows and all, rather than a truncated one.
    if (out) std::filesystem::rename(partial, csv_path_);
  }
  csv_.open(csv_path_, keep ? std::ios::app : std::ios::trunc);
  if (!keep) csv_ << kMetricsHeader << '\n' << std::flush;
}

void TrainingLog::AddStep(const LossValues& losses) {
  sum_ += losses;
  ++steps_;
}

void TrainingLog::RestorePending(const LossValues& sum, int64_t steps) {
  sum_ = sum;
  steps_ = steps;
}

LossValues TrainingLog::WriteTrainRow(int64_t step, double elapsed_s) {
  const double n = static_cast<double>(std::max<int64_t>(steps_, 1));
  const LossValues mean = sum_ / n;
  WriteRow(step, "train", mean, elapsed_s);
  sum_ = LossValues();
  steps_ = 0;
  return mean;
}

void TrainingLog::WriteValidationRow(int64_t step, const LossValues& losses, double elapsed_s) {
  WriteRow(step, "val", losses, elapsed_s);
}

void TrainingLog::WriteRow(int64_t step, const char* split, const LossValues& v, double elapsed_s) {
  csv_ << step << ',' << split << ',' << v.total << ',' << v.reconstruction << ',' << v.kl << ','
       << v.attention << ',' << elapsed_s << '\n';
  csv_.flush();
}

void TrainingLog::Plot() const {
  std::ifstream in(csv_path_);
  std::string line;
  std::getline(in, line);  // header
  LineSeries train_total{"train total", {}, {}}, train_rec{"train L_rec", {}, {}},
      train_att{"train L_att", {}, {}}, val_total{"val total", {}, {}};
  while (std::getline(in, line)) {
    const std::optional<MetricsRow> row = ParseRow(line);
    if (!row) continue;
    auto add = [step = static_cast<double>(row->step)](LineSeries* series, double value) {
      series->x.push_back(step);
      series->y.push_back(value);
    };
    if (row->split == "train") {
      add(&train_total, row->total);
      add(&train_rec, row->reconstruction);
      add(&train_att, row->attention);
    } else {
      add(&val_total, row->total);
    }
  }
  WriteLinePlotPng(png_path_.string(), {train_total, train_rec, train_att, val_total},
                   {"training losses", "step", true, 0, 0, false, {}});
}

}  // namespace msact::policy
