#include "services/policy/train/training_log.h"

#include <cstdlib>
#include <sstream>

#include "services/common/line_plot.h"

namespace msact::policy {
namespace {

constexpr char kMetricsHeader[] = "step,split,total,reconstruction,kl,attention,elapsed_s";

}  // namespace

TrainingLog::TrainingLog(const std::filesystem::path& out_dir,
                         std::optional<int64_t> resumed_at_step)
    : csv_path_(out_dir / "metrics.csv"), png_path_(out_dir / "loss_curve.png") {
  const bool keep = resumed_at_step && std::filesystem::exists(csv_path_);
  if (keep) {
    std::ifstream in(csv_path_);
    std::string kept, line;
    while (std::getline(in, line)) {
      // The header and every row of a step at or before the resumed one.
      if (kept.empty() || std::strtoll(line.c_str(), nullptr, 10) <= *resumed_at_step) {
        kept += line + '\n';
      }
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
    std::stringstream fields(line);
    std::string step, split, total, rec, kl, att;
    std::getline(fields, step, ',');
    std::getline(fields, split, ',');
    std::getline(fields, total, ',');
    std::getline(fields, rec, ',');
    std::getline(fields, kl, ',');
    std::getline(fields, att, ',');
    if (step.empty() || total.empty()) continue;
    const double s = std::stod(step);
    if (split == "train") {
      train_total.x.push_back(s);
      train_total.y.push_back(std::stod(total));
      train_rec.x.push_back(s);
      train_rec.y.push_back(std::stod(rec));
      train_att.x.push_back(s);
      train_att.y.push_back(std::stod(att));
    } else {
      val_total.x.push_back(s);
      val_total.y.push_back(std::stod(total));
    }
  }
  WriteLinePlotPng(png_path_.string(), {train_total, train_rec, train_att, val_total},
                   {"training losses", "step", true, 0, 0, false, {}});
}

}  // namespace msact::policy
