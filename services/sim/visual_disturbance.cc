#include "services/sim/visual_disturbance.h"

#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

namespace msact::sim {
namespace {

constexpr uint64_t kDisturbanceSalt = 0x5eed0f0d15717bedULL;  // apart from the object sampling
constexpr int kDistractors = 4;
constexpr double kDistractorClearanceM = 0.08;
/// The occluder sweeps x from -kOccluderReachM to +kOccluderReachM and back in this period.
constexpr int64_t kOccluderPeriodTicks = 200;
constexpr double kOccluderReachM = 0.75;
constexpr double kOccluderHeightM = 0.3;  // above the table, below the top camera (0.8 m)

const char* const kNames[] = {"none", "distractor", "tint", "low_light", "occluder"};

std::string GeomName(int i) { return "disturbance/distractor_" + std::to_string(i); }

/// How far a distractor's centre sits above the table top (z = 0) [m]: its vertical
/// half-extent as DisturbanceXml orients it.
double RestingHeight(const mjModel* m, int g) {
  const mjtNum* size = m->geom_size + 3 * g;
  switch (m->geom_type[g]) {
    case mjGEOM_BOX:
      return size[2];
    case mjGEOM_CYLINDER:
      return size[1];
    default:
      return size[0];  // a sphere, or a capsule lying on its side
  }
}

}  // namespace

Disturbance ParseDisturbance(const std::string& name) {
  if (name == "clean") return Disturbance::kNone;
  for (int i = 0; i < 5; ++i) {
    if (name == kNames[i]) return static_cast<Disturbance>(i);
  }
  throw std::invalid_argument("unknown disturbance '" + name +
                              "' (none, distractor, tint, low_light, occluder)");
}

const char* DisturbanceName(Disturbance disturbance) {
  return kNames[static_cast<int>(disturbance)];
}

std::string DisturbanceXml(Disturbance disturbance) {
  std::ostringstream x;
  const char* visual_only = R"( contype="0" conaffinity="0" group="0")";
  if (disturbance == Disturbance::kDistractor) {
    // Shapes and colours the demonstrations never show (the task objects are a red box, a red
    // peg and a blue socket). Reset() places them; here they wait below the table.
    const char* shapes[kDistractors] = {
        R"(type="cylinder" size="0.025 0.03" rgba="0.95 0.85 0.1 1")",
        R"(type="sphere" size="0.028" rgba="0.1 0.8 0.3 1")",
        R"(type="box" size="0.035 0.02 0.015" rgba="0.6 0.2 0.8 1")",
        R"(type="capsule" size="0.015 0.04" euler="0 1.5708 0" rgba="0.95 0.5 0.1 1")"};
    for (int i = 0; i < kDistractors; ++i) {
      x << "  <geom name=\"" << GeomName(i) << "\" pos=\"0 0 -1\" " << shapes[i] << visual_only
        << "/>\n";
    }
  } else if (disturbance == Disturbance::kOccluder) {
    x << R"(  <geom name="disturbance/occluder" type="capsule" size="0.045 0.2" euler="1.5708 0 0" pos="0 0 -1" rgba="0.87 0.68 0.55 1")"
      << visual_only << "/>\n";
  }
  return x.str();
}

VisualDisturbance::VisualDisturbance(Disturbance disturbance, mjModel* model)
    : disturbance_(disturbance), model_(model) {
  std::vector<std::string> names;
  if (disturbance == Disturbance::kDistractor) {
    for (int i = 0; i < kDistractors; ++i) names.push_back(GeomName(i));
  } else if (disturbance == Disturbance::kOccluder) {
    names.push_back("disturbance/occluder");
  }
  for (const std::string& name : names) {
    const int geom = mj_name2id(model, mjOBJ_GEOM, name.c_str());
    if (geom < 0 || model->geom_bodyid[geom] != 0) {
      throw std::runtime_error(std::string("the scene has no ") + name + " for the " +
                               DisturbanceName(disturbance) +
                               " disturbance (only the built-in scene has it)");
    }
    geoms_.push_back(geom);
  }
  light_diffuse_.assign(model->light_diffuse, model->light_diffuse + 3 * model->nlight);
  for (int c = 0; c < 3; ++c) {
    headlight_ambient_[c] = model->vis.headlight.ambient[c];
    headlight_diffuse_[c] = model->vis.headlight.diffuse[c];
  }
}

void VisualDisturbance::Reset(uint64_t seed, const std::vector<ObjectPose>& objects) {
  std::mt19937_64 rng(seed ^ kDisturbanceSalt);
  std::uniform_real_distribution<double> unit(0, 1);
  float gain[3] = {1, 1, 1};
  switch (disturbance_) {
    case Disturbance::kNone:
      break;
    case Disturbance::kDistractor:
      for (size_t i = 0; i < geoms_.size(); ++i) {
        const int g = geoms_[i];
        // On the table top (x -0.45..0.45, y 0.3..0.9), clear of every task object.
        double x = 0, y = 0;
        bool clear = false;
        for (int attempt = 0; attempt < 100 && !clear; ++attempt) {
          x = -0.45 + 0.9 * unit(rng);
          y = 0.3 + 0.6 * unit(rng);
          clear = true;
          for (const ObjectPose& o : objects) {
            clear = clear && std::hypot(x - o[0], y - o[1]) >= kDistractorClearanceM;
          }
        }
        model_->geom_pos[3 * g] = x;
        model_->geom_pos[3 * g + 1] = y;
        model_->geom_pos[3 * g + 2] = RestingHeight(model_, g);
      }
      break;
    case Disturbance::kTint: {
      static const float kWarm[3] = {1.0f, 0.72f, 0.45f};
      static const float kCool[3] = {0.5f, 0.72f, 1.0f};
      const float* tint = unit(rng) < 0.5 ? kWarm : kCool;
      for (int c = 0; c < 3; ++c) gain[c] = tint[c];
      break;
    }
    case Disturbance::kLowLight: {
      const float level = static_cast<float>(0.25 + 0.15 * unit(rng));
      gain[0] = gain[1] = gain[2] = level;
      break;
    }
    case Disturbance::kOccluder:
      occluder_phase_ticks_ = static_cast<int64_t>(unit(rng) * kOccluderPeriodTicks);
      occluder_y_m_ = 0.4 + 0.3 * unit(rng);
      break;
  }
  for (int l = 0; l < model_->nlight; ++l) {
    for (int c = 0; c < 3; ++c)
      model_->light_diffuse[3 * l + c] = light_diffuse_[3 * l + c] * gain[c];
  }
  for (int c = 0; c < 3; ++c) {
    model_->vis.headlight.ambient[c] = headlight_ambient_[c] * gain[c];
    model_->vis.headlight.diffuse[c] = headlight_diffuse_[c] * gain[c];
  }
  if (disturbance_ == Disturbance::kOccluder) Update(0, nullptr);
}

void VisualDisturbance::Update(int64_t tick, mjData* data) {
  if (disturbance_ != Disturbance::kOccluder) return;
  // A triangle wave: across the view and back once per period.
  const double phase = static_cast<double>((tick + occluder_phase_ticks_) % kOccluderPeriodTicks) /
                       kOccluderPeriodTicks;
  const double sweep = phase < 0.5 ? 2 * phase : 2 - 2 * phase;
  const int g = geoms_[0];
  model_->geom_pos[3 * g] = -kOccluderReachM + 2 * kOccluderReachM * sweep;
  model_->geom_pos[3 * g + 1] = occluder_y_m_;
  model_->geom_pos[3 * g + 2] = kOccluderHeightM;
  // A geom of the world body sits where its model position says (the world frame).
  if (data != nullptr) mju_copy3(data->geom_xpos + 3 * g, model_->geom_pos + 3 * g);
}

}  // namespace msact::sim
