#include "metrics/files.h"

#include <fmt/core.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "core/error.h"
#include "formats/motion_set.h"
#include "formats/npy.h"
#include "metrics/arrays.h"
#include "metrics/score.h"

namespace dsag::metrics {

namespace {

MotionArray ToMotionArray(const ScoreSide& side) {
  MotionArray m;
  m.source = side.name;
  m.n = side.n;
  m.frames = side.frames;
  m.dim = side.dim;
  m.shape = {side.n, side.frames, side.dim};
  m.values.assign(side.joints.begin(), side.joints.end());
  return m;
}

std::vector<int64_t> ClassesOf(const ScoreSide& side) {
  return std::vector<int64_t>(side.classes.begin(), side.classes.end());
}

}  // namespace

MmdRun MmdFromFiles(const MmdFiles& files, const MmdOptions& options) {
  if (files.real_labels.empty() != files.generated_labels.empty())
    throw core::UsageError(
        "give labels for both sets (--labels-real and --labels-generated) or "
        "for neither");
  if (files.actor != "all" && files.actor != "1" && files.actor != "2")
    throw core::UsageError("--actor: expected all, 1 or 2, found '" + files.actor + "'");
  if (!files.length.empty() && files.length != "pad" && files.length != "resample")
    throw core::UsageError("--length: expected pad or resample, found '" + files.length + "'");
  if (files.frames < 0 || files.frames > (1 << 20))
    throw core::UsageError("--frames: expected 0 (the generated set's longest) .. 2^20");
  MmdRun run;
  run.inputs.real = files.real;
  run.inputs.generated = files.generated;
  run.inputs.actor = files.actor;
  // Each input's kind, read once from its first bytes.
  const formats::MotionFileKind real_kind = formats::DetectMotionFile(files.real);
  const formats::MotionFileKind gen_kind = formats::DetectMotionFile(files.generated);
  const bool plain = real_kind == formats::MotionFileKind::kNpy &&
                     gen_kind == formats::MotionFileKind::kNpy &&
                     files.real_lengths.empty() && files.generated_lengths.empty() &&
                     files.real_split.empty() && files.generated_split.empty() &&
                     files.key.empty() && files.key_generated.empty() && files.length.empty() && files.frames == 0 &&
                     files.actor == "all" && !files.by_class;
  if (plain) {
    // Two arrays of one shape, compared as stored (float64).
    const MotionArray real = LoadMotionArray(files.real);
    const MotionArray generated = LoadMotionArray(files.generated);
    if (real.frames != generated.frames)
      throw core::InputError(files.generated, "frames",
                             fmt::format("{} frames per sequence, but {} has {}: give --frames T "
                                         "(with --length pad|resample) to bring both to T",
                                         generated.frames, files.real, real.frames));
    CheckSameLayout(real, generated);
    std::vector<int64_t> real_labels, generated_labels;
    if (!files.real_labels.empty()) {
      real_labels = LoadLabels(files.real_labels, real.n, files.num_classes);
      generated_labels = LoadLabels(files.generated_labels, generated.n, files.num_classes);
      run.inputs.class_table = "the label numbers";
    }
    run.result = ComputeMmd(real.View(), generated.View(), real_labels, generated_labels, options,
                            files.real, files.generated, files.real_labels, files.generated_labels);
    return run;
  }

  // Datasets, .npz, ragged or selected inputs: one reader, one preparation.
  formats::MotionSpec real_spec, gen_spec;
  real_spec.path = files.real;
  real_spec.labels = files.real_labels;
  real_spec.lengths = files.real_lengths;
  real_spec.role = "--real";
  gen_spec.path = files.generated;
  gen_spec.labels = files.generated_labels;
  gen_spec.lengths = files.generated_lengths;
  gen_spec.role = "--generated";
  const bool real_npz = real_kind == formats::MotionFileKind::kNpz;
  const bool gen_npz = gen_kind == formats::MotionFileKind::kNpz;
  real_spec.labels_optional = gen_spec.labels_optional = true;
  if (real_npz) real_spec.key = files.key;
  if (gen_npz) gen_spec.key = files.key_generated.empty() ? files.key : files.key_generated;
  if (!files.key_generated.empty() && !gen_npz)
    throw core::UsageError("--key-generated: " + files.generated +
                           " is not an .npz (the option names a member of one)");
  if (!files.key.empty() && !real_npz && !gen_npz)
    throw core::UsageError("--key: neither input is an .npz (the option names a member of one)");
  if (!files.real_split.empty()) real_spec.split = formats::ParseSplit(files.real_split, "--split");
  if (!files.generated_split.empty())
    gen_spec.split = formats::ParseSplit(files.generated_split, "--split-generated");
  formats::MotionSet real = formats::MotionSet::Open(real_spec);
  formats::MotionSet generated = formats::MotionSet::Open(gen_spec);
  run.inputs.real = real.Describe();
  run.inputs.generated = generated.Describe();
  if (real.num_joints() != generated.num_joints())
    throw core::InputError(generated.Describe(), "joints",
                           fmt::format("{} joints per actor, but {} has {}", generated.num_joints(),
                                       real.Describe(), real.num_joints()));
  const bool labelled = files.by_class || !files.real_labels.empty();
  if (files.by_class)
    for (const formats::MotionSet* s : {&real, &generated})
      if (!s->has_labels())
        throw core::InputError(s->path(), "labels",
                               "--by-class: this set carries no labels (give --labels-real and "
                               "--labels-generated for .npy, a labels member in an .npz)");
  std::vector<int> real_map, gen_map;
  if (labelled) {
    for (const formats::MotionSet* s : {&real, &generated})
      if (files.num_classes > 0 && !s->is_dataset())
        for (int64_t i = 0; i < s->size(); ++i)
          if (s->label(i) >= files.num_classes)
            throw core::InputError(s == &real ? files.real_labels : files.generated_labels,
                                   "labels",
                                   fmt::format("label {} of sequence {} is not below "
                                               "--num-classes {}",
                                               s->label(i), i, files.num_classes));
    run.inputs.class_table = ResolveClassTables(&real, &generated);
    run.inputs.class_names = real.class_names();
    for (int c = 0; c < static_cast<int>(real.class_names().size()); ++c) real_map.push_back(c);
    gen_map = MapClasses(generated.class_names(), generated.class_source_ids(), real.class_names(),
                         real.class_source_ids());
  } else {
    real_map.assign(std::max(1, real.num_label_values()), 0);
    gen_map.assign(std::max(1, generated.num_label_values()), 0);
  }
  const int64_t frames = files.frames > 0 ? files.frames : generated.max_frames();
  const LengthPolicy policy =
      files.length == "resample" ? LengthPolicy::kResample : LengthPolicy::kPadLast;
  const int slots = files.actor == "all" ? std::max(real.actors(), generated.actors()) : 1;
  const int first = files.actor == "2" ? 1 : 0;
  run.inputs.prepared = true;
  run.inputs.length_policy = LengthPolicyName(policy);
  run.inputs.actor_slots = slots;
  const ScoreSide real_side =
      PrepareSide(real, frames, slots, policy, real_map, real.Describe(), first);
  const ScoreSide gen_side =
      PrepareSide(generated, frames, slots, policy, gen_map, generated.Describe(), first);
  const MotionArray x = ToMotionArray(real_side), y = ToMotionArray(gen_side);
  const std::vector<int64_t> real_labels = labelled ? ClassesOf(real_side) : std::vector<int64_t>();
  const std::vector<int64_t> gen_labels = labelled ? ClassesOf(gen_side) : std::vector<int64_t>();
  run.result = ComputeMmd(x.View(), y.View(), real_labels, gen_labels, options, real.Describe(),
                          generated.Describe(), files.real_labels, files.generated_labels);
  return run;
}

FidRun FidFromFiles(const FidFiles& files, const FrechetOptions& options) {
  std::error_code error;
  if (!files.save_stats.empty() && std::filesystem::exists(files.save_stats, error))
    throw core::InputError(files.save_stats, "",
                           "exists; statistics are never overwritten (remove it first)");
  FidRun run;
  run.real = LoadGaussianStats(files.real, files.key);
  const auto warn_rank = [](const GaussianStats& s, const std::string& name) {
    if (s.count > 0 && s.count <= s.mu.size())
      spdlog::warn("{}: N = {} features of D = {}: the covariance is rank-deficient (N <= D); "
                   "the FID is unreliable, use more samples",
                   name, s.count, s.mu.size());
  };
  warn_rank(run.real, files.real);
  if (files.generated.empty()) {
    // pytorch-fid's --save-stats habit: one input, its statistics only.
    if (files.save_stats.empty())
      throw core::UsageError("give --generated (or a second input), or --save-stats to save the "
                             "statistics of one input");
    SaveGaussianStats(files.save_stats, run.real);
    run.stats_only = true;
    return run;
  }
  run.generated = LoadGaussianStats(
      files.generated, files.key_generated.empty() ? files.key : files.key_generated);
  warn_rank(run.generated, files.generated);
  run.result = FrechetDistance(run.real, run.generated, options, files.real, files.generated);
  if (!files.save_stats.empty()) SaveGaussianStats(files.save_stats, run.real);
  return run;
}

DiversityResult DiversityFromFiles(const std::string& features, const std::string& labels,
                                   const DiversityOptions& options, const std::string& key) {
  const FeatureArray f = LoadFeaturesAny(features, key);
  if (!labels.empty()) {
    const std::vector<int64_t> l = LoadLabels(labels, f.n, options.num_classes);
    return ComputeDiversity(f.View(), l, options, f.source, labels);
  }
  // The labels of a features .npz (e.g. beside `classifier features` output).
  if (formats::DetectMotionFile(features) != formats::MotionFileKind::kNpz)
    throw core::UsageError("--labels: give the labels (N,) .npy of " + features);
  const formats::NpyArray l = formats::ReadNpzMember(features, "labels");
  return ComputeDiversity(f.View(), LabelsFromNpy(l, features + ":labels", f.n, options.num_classes),
                          options, f.source, features + ":labels");
}

}  // namespace dsag::metrics
