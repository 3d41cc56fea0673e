#include "services/policy/train/training_log.h"

#include <algorithm>

#include "services/common/atomic_file.h"
#include "services/common/line_plot.h"
#include "services/common/metrics_csv.h"

namespace msact::policy {

TrainingLog::TrainingLog(const std::filesystem::path& out_dir,
                         std::optional<int64_t> resumed_at_step)
    : csv_path_(out_dir / "metrics.csv"), png_path_(out_dir / "loss_curve.png") {
  const bool keep = resumed_at_step && std::filesystem::exists(csv_path_);
  if (keep) {
    // The whole rows of the steps at or before the resumed one.
    std::ifstream in(csv_path_);
    std::string kept = std::string(MetricsRow::kHeader) + '\n';
    for (const MetricsRow& row : MetricsRow::ReadAll(in)) {
      if (row.step <= *resumed_at_step) kept += row.Format() + '\n';
    }
    try {
      WriteFileAtomically(csv_path_, kept);
    } catch (const FileWriteError&) {
      // A full disk keeps the CSV as it was, extra rows and all, rather than a truncated one.
    }
  }
  csv_.open(csv_path_, keep ? std::ios::app : std::ios::trunc);
  if (!keep) csv_ << MetricsRow::kHeader << '\n' << std::flush;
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
  csv_ << MetricsRow{step, split, v.total, v.reconstruction, v.kl, v.attention, elapsed_s}.Format()
       << '\n';
  csv_.flush();
}

void TrainingLog::Plot() const {
  LineSeries train_total{"train total", {}, {}}, train_rec{"train L_rec", {}, {}},
      train_att{"train L_att", {}, {}}, val_total{"val total", {}, {}};
  std::ifstream in(csv_path_);
  for (const MetricsRow& row : MetricsRow::ReadAll(in)) {
    auto add = [step = static_cast<double>(row.step)](LineSeries* series, double value) {
      series->x.push_back(step);
      series->y.push_back(value);
    };
    if (row.split == "train") {
      add(&train_total, row.total);
      add(&train_rec, row.reconstruction);
      add(&train_att, row.attention);
    } else {
      add(&val_total, row.total);
    }
  }
  WriteLinePlotPng(png_path_.string(), {train_total, train_rec, train_att, val_total},
                   {"training losses", "step", true, 0, 0, false, {}});
}

}  // namespace msact::policy
