#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "services/policy/model/train_step.h"

namespace msact::policy {

/// The record of a training run in its output directory: metrics.csv (one row per
/// --log-interval steps of training, the mean of their losses, and one per validation; columns
/// step, split, total, reconstruction, kl, attention, elapsed_s) and loss_curve.png, drawn from
/// every row of the CSV, so that a resumed run's picture covers its whole history. Rows are
/// flushed as they are written: a killed run keeps what it logged.
class TrainingLog {
 public:
  /// A run resumed at step `resumed_at_step` keeps the CSV's rows up to that step and adds to
  /// them; the rows after it, which a run killed after its checkpoint wrote, are dropped (the
  /// resumed run writes them again), and so is a row cut short by a kill or a full disk. A new
  /// run (nullopt, or no CSV yet) starts the CSV afresh.
  TrainingLog(const std::filesystem::path& out_dir, std::optional<int64_t> resumed_at_step);

  /// Adds one training step's losses to the row being gathered.
  void AddStep(const LossValues& losses);
  /// The row being gathered: the sum of its steps' losses and their number (0 right after a
  /// row), for a checkpoint; RestorePending gives a resumed run the row its checkpoint held.
  const LossValues& pending_sum() const { return sum_; }
  int64_t pending_steps() const { return steps_; }
  void RestorePending(const LossValues& sum, int64_t steps);
  /// Writes the train row of the steps added since the last one; returns their mean.
  LossValues WriteTrainRow(int64_t step, double elapsed_s);
  void WriteValidationRow(int64_t step, const LossValues& losses, double elapsed_s);
  /// Redraws loss_curve.png from the CSV's whole rows.
  void Plot() const;

  const std::filesystem::path& csv_path() const { return csv_path_; }
  const std::filesystem::path& png_path() const { return png_path_; }

 private:
  void WriteRow(int64_t step, const char* split, const LossValues& v, double elapsed_s);

  std::filesystem::path csv_path_, png_path_;
  std::ofstream csv_;
  LossValues sum_;
  int64_t steps_ = 0;
};

}  // namespace msact::policy
