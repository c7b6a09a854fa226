// `dsag synth`: a procedural NTU-style corpus in the real ExPose and VIBE
// file layouts, with its clean truth (issue 3).
//
// A corpus directory holds
//   <video>/...          per sequence: ExPose's per-detection archives
//                        (expose_writer.h) or VIBE's vibe_output.pkl
//                        (vibe_writer.h); <video> is the NTU-style name
//                        SsssCcccPpppRrrrAaaa;
//   truth.h5             the clean motion, schema v1 (formats/dataset.h),
//                        world frame (+y up), every frame valid, splits
//                        "cross_subject" (NTU's training performers) and
//                        "cross_setup" (even setups train);
//   manifest.csv         one row per sequence (SynthManifestHeader()),
//                        written last: a corpus without it is incomplete.
//
// Sequence i of the corpus is class i / per_class; its performance, camera
// and defects come from random streams seeded by (seed, i) alone, so the
// corpus is the same bytes whatever the thread count, and sequences are
// built in parallel.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/sequence.h"
#include "formats/config.h"
#include "synth/expose_writer.h"
#include "prep/ntu.h"
#include "synth/actions.h"
#include "synth/corruption.h"
#include "synth/vibe_writer.h"

namespace dsag::synth {

enum class SynthFormat { kExpose, kVibe };

// "expose" | "vibe"; UsageError otherwise.
SynthFormat ParseSynthFormat(std::string_view name);
std::string_view SynthFormatName(SynthFormat format);

// Size, naming and within-class variation of the corpus.
struct SynthCorpusOptions {
  int classes = 20;     // Action classes, 1..120 (MakeSynthClasses).
  int per_class = 12;   // Sequences per class.
  int seed = 0;         // Same seed, same corpus (>= 0).
  double fps = 30.0;    // NTU's frame rate.
  int min_frames = 40;  // Durations are clamped to [min_frames, max_frames].
  int max_frames = 300;
  int setups = 32;      // Setup ids are drawn from 1..setups (NTU: 32).
  int performers = 40;  // Performer ids are drawn from 1..performers (NTU: 106).
  // Within-class variation, drawn per sequence.
  double speed_min = 0.8;  // Tempo factor range.
  double speed_max = 1.25;
  double amplitude_min = 0.8;  // Factor on the class's joint amplitudes.
  double amplitude_max = 1.2;
  double duration_jitter = 0.15;  // Duration factor in [1 - j, 1 + j] besides the tempo.
  double height_mean_m = 1.70;    // Performer heights (fixed per performer id).
  double height_sd_m = 0.08;
  double start_pose_deg = 6.0;  // sd of the start-pose offset of every body joint.

  std::string Check() const;
};

struct SynthOptions {
  SynthCorpusOptions corpus;
  SynthCameraOptions camera;
  SynthCorruptionOptions corruption;
  ExposeWriterOptions expose;
  VibeWriterOptions vibe;
  // "old": pickle protocol 3 without alignment, what VIBE's pinned joblib
  // 0.14 wrote; "new": protocol 4 with 16-byte aligned arrays (joblib >= 1.2).
  // Sets vibe.joblib.
  std::string joblib_variant = "old";
  // "none": uncompressed, byte for byte what VIBE writes; "zlib" or "gzip":
  // joblib.dump(compress=(method, level)), the same object once loaded and
  // about 100x smaller, since verts is all zeros. Sets vibe.joblib.
  std::string joblib_compress = "zlib";
  int joblib_compress_level = 3;  // joblib's level for compress=True.

  // Empty when sound, else the first problem.
  std::string Check() const;
};

// Binds every knob to its key in configs/synth.yaml (e.g. "corruption.outlier_rate").
void BindSynthOptions(SynthOptions* options, formats::ConfigBinder* binder);

// Where and as whom sequence `index` is filmed.
struct SynthSequencePlan {
  int index = 0;
  int label = 0;     // Index into the class list.
  std::string name;  // SsssCcccPpppRrrrAaaa.
  int setup = 1, camera = 1, performer = 1, replication = 1;
};

// Names for every sequence, class-major. Cameras and replications cycle
// within a class (camera k % cameras + 1, replication (k / cameras) %
// replications + 1); every sequence draws its setup and performer (unlike
// NTU, the camera views of a take are independent performances). Names are
// unique.
std::vector<SynthSequencePlan> PlanSynthCorpus(const SynthOptions& options,
                                               const std::vector<SynthClass>& classes);

// One row of manifest.csv.
struct SynthManifestRow {
  std::string name;
  int label = 0;
  std::string class_name;
  int source_id = 0;
  int actors = 1;
  int frames = 0;
  int setup = 0, camera = 0, performer = 0, replication = 0;
  bool front_view = false;  // camera == facing_camera[replication - 1]
  double view_angle_deg = 0.0;
  bool contact = false;              // The class has body contact.
  double min_actor_distance_m = -1;  // Closest joints of the two actors (-1: one actor).
  int64_t detections = 0;
  std::array<double, 3> camera_position{};
  std::array<double, 9> camera_from_world{};
  std::vector<SynthDefect> defects;
};

// The CSV header line (no newline):
// name,label,class_name,source_id,actors,frames,setup,camera,performer,replication,
// front_view,view_angle_deg,side_view,contact,min_actor_distance_m,detections,
// camera_position,camera_from_world,defects
// camera_position is "x y z" (metres, world), camera_from_world nine
// row-major values; defects is ';'-separated "kind:person:first:last[:value]"
// items (person -1: the whole sequence; frames inclusive).
std::string SynthManifestHeader();
std::string SynthManifestLine(const SynthManifestRow& row);

// Everything about one sequence.
struct SynthSequence {
  core::Sequence truth;
  SynthObservation observation;
  SynthManifestRow row;
};

// Builds sequence `plan.index` (truth, observation and manifest row).
// Deterministic in (options, plan).
SynthSequence MakeSynthSequence(const SynthOptions& options, const std::vector<SynthClass>& classes,
                                const SynthSequencePlan& plan);

// The truth of every sequence as a dataset, for tests and the demo; built in
// parallel, no files written.
core::Dataset MakeSynthTruth(const SynthOptions& options);

struct SynthSummary {
  int sequences = 0;
  int64_t frames = 0;
  int64_t detections = 0;
  int64_t files = 0;  // Estimator files written.
  int64_t bytes = 0;  // Bytes of all files written, truth and manifest included.
};

// Writes the corpus into `out_dir`. An existing non-empty folder is refused
// (UsageError) unless `force`; with `force` the videos a previous
// manifest.csv names are removed first, so no stale detection remains.
// `provenance` goes into truth.h5 (its config_yaml should be the effective
// configuration). Throws UsageError for invalid options, InputError when a
// file cannot be written.
SynthSummary WriteSynthCorpus(const SynthOptions& options, SynthFormat format,
                              const std::string& out_dir, bool force,
                              const core::Provenance& provenance);

}  // namespace dsag::synth
