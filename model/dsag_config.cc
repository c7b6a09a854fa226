#include "model/dsag_config.h"

#include <cmath>

#include "core/error.h"
#include "formats/config.h"
#include "formats/npy.h"
#include "model/builtin_configs.h"

#include <algorithm>
#include <filesystem>

namespace dsag::model {

void DsagConfig::Bind(formats::ConfigBinder* b) {
  b->Bind("frames", &frames, "time steps the network sees (multiple of 16, >= 32)");
  b->Bind("stride", &stride, "dataset frames per step (the paper: 4)");
  b->Bind("actors", &actors, "actor slots (one-actor sequences are duplicated into slot 2)");
  b->Bind("latent", &latent, "width of the latent code");
  b->Bind("components", &components, "mixture components of the prior (0: the number of classes)");
  b->Bind("heads", &heads, "attention heads");
  b->Bind("hand_stream", &hand_stream, "separate finger stream (false: one stream, 'no hand module')");
  b->Bind("attention", &attention, "temporal self-attention layers");
  b->Bind("wrist_encoder", &wrist_encoder, "wrist trajectory encoder");
  b->Bind("trajectory", &trajectory, "root trajectory encoder, decoder and loss");
  b->Bind("prior", &prior, "mixture | unimodal");
  b->Bind("st_blocks", &st_blocks, "ST levels per stream: 1 | 2 (the release)");
  b->Bind("st_order", &st_order, "spatial_first (the release) | temporal_first, inside each ST level");
  b->Bind("attention_position", &attention_position,
          "after (the release: attention after each encoder level) | before");
  b->Bind("duration", &duration, "cumulative (paper, monotone) | sigmoid (release)");
  b->Bind("component_choice", &component_choice,
          "class (paper: component = class mod K) | uniform (release)");
  b->Bind("duration_threshold", &duration_threshold, "theta_s of the duration curve");
  b->Bind("duration_hidden", &duration_hidden,
          "relu (the release) | leaky: the duration decoder's first activation");
  b->Bind("weight_pose", &weight_pose, "factor of the pose terms");
  b->Bind("weight_6d", &weight_6d, "factor of the body 6D term inside the pose terms");
  b->Bind("weight_leg", &weight_leg, "factor of the leg 6D term inside the pose terms");
  b->Bind("weight_kl", &weight_kl, "factor of the KL term");
  b->Bind("weight_root", &weight_root, "factor of the trajectory term");
  b->Bind("weight_length", &weight_length, "factor of the duration term");
  b->Bind("loss_3d", &loss_3d, "3D joint terms (FK)");
  b->Bind("loss_rotation", &loss_rotation, "6D rotation terms");
  b->Bind("loss_trajectory", &loss_trajectory, "trajectory term");
  b->Bind("loss_length", &loss_length, "duration term");
  b->Bind("leg_classes", &leg_classes, "source ids of the classes with the leg term");
  b->Bind("epochs", &epochs, "training epochs");
  b->Bind("batch_size", &batch_size, "sequences per Adam step");
  b->Bind("learning_rate", &learning_rate, "Adam learning rate");
  b->Bind("weight_decay", &weight_decay, "Adam weight decay");
  b->Bind("lr_step", &lr_step, "StepLR step size, epochs");
  b->Bind("lr_gamma", &lr_gamma, "StepLR factor");
  b->Bind("lr_step_until", &lr_step_until, "epoch after which the learning rate stays");
  b->Bind("noise_warmup", &noise_warmup,
          "epochs over which the posterior sample's noise grows linearly from 0 to 1 (0: none, the release)");
  b->Bind("restarts", &restarts,
          "runs with seeds seed, seed+1, ... tried for restart_epochs; the lowest loss trains on (1: none)");
  b->Bind("restart_epochs", &restart_epochs, "epochs each restart is tried for");
  b->Bind("restart_more", &restart_more,
          "further restarts tried, one at a time, while no candidate has left the static-pose plateau (0: none)");
  b->Bind("restart_escape", &restart_escape,
          "a candidate has left the plateau when its 3D term is below this times the static mean poses' error");
  b->Bind("seed", &seed, "seed of initialisation, order and sampling");
}

std::string DsagConfig::Check() const {
  if (frames < 32 || frames > 4096 || frames % 16 != 0)
    return "frames must be a multiple of 16 in 32..4096";
  if (stride < 1 || stride > 64) return "stride must be in 1..64";
  if (actors < 1 || actors > 4) return "actors must be in 1..4";
  if (latent < 2 || latent > 65536) return "latent must be in 2..65536";
  if (components < 0 || components > 4096) return "components must be in 0..4096";
  if (heads < 1 || heads > 64) return "heads must be in 1..64";
  if (prior != "mixture" && prior != "unimodal") return "prior must be mixture or unimodal";
  if (st_blocks == 3)
    return "st_blocks 3 is not built: after two levels the 6D axis is 2 wide, too narrow for a third 3x3 "
           "convolution, and the paper does not give the third level's kernels (docs/MODEL.md)";
  if (st_blocks != 1 && st_blocks != 2) return "st_blocks must be 1 or 2";
  if (st_order != "spatial_first" && st_order != "temporal_first")
    return "st_order must be spatial_first or temporal_first";
  if (attention_position != "after" && attention_position != "before")
    return "attention_position must be after or before";
  if (duration != "cumulative" && duration != "sigmoid")
    return "duration must be cumulative or sigmoid";
  if (duration_hidden != "relu" && duration_hidden != "leaky")
    return "duration_hidden must be relu or leaky";
  if (component_choice != "class" && component_choice != "uniform")
    return "component_choice must be class or uniform";
  if (!(duration_threshold > 0 && duration_threshold < 1)) return "duration_threshold must be in (0, 1)";
  for (double w : {weight_pose, weight_6d, weight_leg, weight_kl, weight_root, weight_length})
    if (!(w >= 0 && std::isfinite(w))) return "loss weights must be finite and >= 0";
  if (!loss_3d && !loss_rotation) return "loss_3d and loss_rotation cannot both be off";
  if (epochs < 0 || epochs > 100000) return "epochs must be in 0..100000";
  if (batch_size < 2 || batch_size > 65536) return "batch_size must be in 2..65536 (batch norm needs 2)";
  if (!(learning_rate > 0 && std::isfinite(learning_rate))) return "learning_rate must be positive";
  if (!(weight_decay >= 0 && std::isfinite(weight_decay))) return "weight_decay must be >= 0";
  if (lr_step < 1) return "lr_step must be >= 1";
  if (!(lr_gamma > 0 && lr_gamma <= 1)) return "lr_gamma must be in (0, 1]";
  if (lr_step_until < 0) return "lr_step_until must be >= 0";
  if (noise_warmup < 0 || noise_warmup > 100000) return "noise_warmup must be in 0..100000";
  if (restarts < 1 || restarts > 100) return "restarts must be in 1..100";
  if (restart_epochs < 1 || restart_epochs > 100000) return "restart_epochs must be in 1..100000";
  if (restart_more < 0 || restarts + restart_more > 100)
    return "restart_more must be in 0.." + std::to_string(100 - restarts) + " (restarts + restart_more at most 100)";
  if (!(restart_escape > 0 && std::isfinite(restart_escape))) return "restart_escape must be positive";
  if (seed < 0) return "seed must be >= 0";
  return "";
}

double LearningRateAt(const DsagConfig& c, int epoch0) {
  // The release calls scheduler.step() after each epoch below lr_step_until.
  const int steps = std::min(epoch0, c.lr_step_until);
  return c.learning_rate * std::pow(c.lr_gamma, steps / c.lr_step);
}

double PosteriorNoiseScale(const DsagConfig& c, int epoch0) {
  if (epoch0 >= c.noise_warmup) return 1.0;
  return static_cast<double>(std::max(epoch0, 0)) / c.noise_warmup;
}

DsagShape ShapeFor(const DsagConfig& c, int body_joints, int hand_joints, int classes) {
  DsagShape s;
  s.frames = c.frames;
  s.actors = c.actors;
  s.body_joints = c.hand_stream ? body_joints : body_joints + hand_joints;
  s.hand_joints = c.hand_stream ? hand_joints : 0;
  s.classes = classes;
  s.components = c.prior == "unimodal" ? 0 : (c.components > 0 ? c.components : classes);
  s.latent = c.latent;
  s.heads = c.heads;
  // Each stream: each ST level's 3x3 convolution takes rows R = P·J to
  // R - 2 and the 6D columns 6 -> 4 -> 2; time goes T -> T/16.
  const int d = c.frames / 16;
  const auto width = [&](int joints) {
    const int rows = c.actors * joints;
    return c.st_blocks == 1 ? d * (rows - 2) * 4 : d * (rows - 4) * 2;
  };
  s.body_feature = width(s.body_joints);
  s.hand_feature = s.hand_joints > 0 ? width(s.hand_joints) : 0;
  return s;
}

std::string GeneratorConfigText(const std::string& spec, std::string* source) {
  for (const auto& b : BuiltinConfigs())
    if (spec == b.name) {
      *source = std::string("built-in configs/dsag_") + b.name + ".yaml";
      return b.yaml;
    }
  if (!std::filesystem::is_regular_file(spec)) {
    std::string names;
    for (const auto& b : BuiltinConfigs()) names += std::string(names.empty() ? "" : ", ") + b.name;
    throw core::UsageError("--config " + spec + ": neither a file nor a built-in config (" + names + ")");
  }
  *source = spec;
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(spec);
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace dsag::model
