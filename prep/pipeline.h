// `dsag prep`: estimator outputs of many videos -> one tracked, filtered,
// refined, labelled dataset (schema v1), the paper's dataset-creation
// pipeline (NTU-Xpose).
//
// Per video, independently (oneTBB over videos):
//   read (expose_reader.h / vibe_reader.h) -> track people (track.h) -> keep
//   the class's actors in a fixed order -> rest skeleton -> motion in the
//   output frame -> measure and apply the filters (filters.h) -> refine
//   (refine/) -> FK joints.
// The output frame is the camera's, turned to +y up: x right, y up, z towards
// the viewer (camera axes rotated 180 degrees about x), camera at the origin.
// No floor or camera tilt is estimated.
//
// Every input left out is a /rejects row: name ("<video>" or
// "<video>/<file or track>"), a reason word and a readable detail with the
// measured value. Nothing disappears silently.
//
// Streaming and resume: each finished video is written at once to a journal
// folder (`<out>.journal/`, one small dataset file per video, atomically), so
// memory does not grow with the corpus, and the output is assembled from the
// journal in name order at the end (formats::WriteDatasetStreaming). With
// `resume`, videos already in the journal are not redone; the journal records
// the effective configuration and the input, and a journal made with another
// one is refused. The output is the same bytes whether or not the run was
// interrupted and resumed, and whatever the thread count.
//
// Sharding: shard k of n (1-based) takes every video whose index in the
// name-sorted list is k - 1 modulo n; MergeDatasets() joins the shard outputs
// in name order into what one run would have written (provenance aside).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/logging.h"
#include "core/sequence.h"
#include "formats/config.h"
#include "prep/body_model.h"
#include "prep/filters.h"
#include "prep/ntu.h"
#include "prep/observation.h"
#include "prep/track.h"
#include "refine/options.h"

namespace dsag::prep {

struct FilterOptions {
  int min_frames = 30;  // One second at 30 fps (also: frames both actors share).
  // Longer is not an NTU-style clip, or frame numbers gone wrong: it bounds
  // what the frame numbers of a file can make prep allocate.
  int max_frames = 20000;
  // Longest run of frames an actor is missing, its leading and trailing
  // frames (before it appears, after it leaves) included.
  int max_gap_frames = 45;
  // A rest bone longer than this is a broken estimate (the longest human
  // bone, the femur, is about half a metre).
  double max_bone_length_m = 1.0;
  double max_outlier_fraction = 0.2;  // Of an actor's observed frames.
  // off | release | geometric | both (release and geometric).
  std::string front_facing_mode = "release";
  // (camera, replication) pairs the release rule keeps, flattened.
  std::vector<int> release_views = {3, 1, 2, 2};
  double max_facing_angle_deg = 60.0;
  bool contact_enabled = true;
  double contact_min_distance_m = 0.08;
  double contact_quantile = 0.05;
  OutlierOptions outliers;

  std::string Check() const;
};

struct PrepOptions {
  std::string source = "expose";  // expose | vibe
  double fps = 30.0;
  CameraIntrinsics camera;
  int first_frame_number = 0;  // ExPose image numbering.
  std::vector<std::string> splits = {"cross_subject", "cross_setup"};
  // auto | posed_joints | template | body_model.
  std::string rest_offsets = "auto";
  std::string body_model;  // Body-model npz for rest_offsets = body_model.
  TrackerOptions tracking;
  FilterOptions filters;
  bool refine = true;
  refine::RefineOptions refine_options;
  ClassTable classes;
  formats::ConfigBinder::Table class_rows;  // classes as the config lists them.

  // Binds every key (configs/ntu_xpose.yaml); call Finalize() after loading.
  void Bind(formats::ConfigBinder* binder);
  // Builds the class table from class_rows; throws InputError (source names
  // the config) for a malformed row.
  void Finalize(const std::string& source);
  std::string Check() const;
};

// What to run over.
struct PrepInput {
  std::string root;      // Folder with one subfolder per video.
  std::string manifest;  // Optional CSV (ntu.h ReadManifest); "" = NTU folder names.
  int shard_index = 1;   // 1-based.
  int shard_count = 1;
  // Process at most this many videos not yet in the journal, then stop
  // without writing the output (a later run with resume goes on); -1: all.
  // For jobs under a time limit, and to test resuming.
  int64_t stop_after = -1;
};

// One video to process, with everything known before reading it.
struct VideoJob {
  std::string folder;  // Path of the video's folder.
  std::string key;     // The folder relative to the input root (unique per job).
  std::string name;    // Sequence name.
  int label = -1;
  int source_id = -1;
  int actors = 1;
  int setup = -1, camera = -1, performer = -1, replication = -1;
  std::map<std::string, uint8_t> splits;
  std::vector<core::Reject> rejects;  // Non-empty: rejected before reading.
};

// Every video of `input` (all shards), sorted by name. Folders the manifest
// does not list, listed folders that are missing, unparsable names and
// classes that are unknown or not kept become jobs with rejects. Throws
// UsageError when the root is not a folder or the shard is invalid,
// InputError for a bad manifest.
// The class-table policy (docs/PREP.md, "Class tables"): `manifest_option`
// as --manifest gives it ("": <input->root>/manifest.csv when it is a class
// table; "none": no manifest) becomes input->manifest, and a manifest that
// is a class table replaces options->classes. Returns the manifest used.
std::string UseManifest(const std::string& manifest_option, PrepInput* input,
                        PrepOptions* options);

std::vector<VideoJob> ListVideos(const PrepInput& input, const PrepOptions& options);

// The jobs of shard `index` of `count` (1-based): every count-th from the
// index-th.
std::vector<VideoJob> ShardJobs(std::vector<VideoJob> jobs, int index, int count);

// "K/N" with 1 <= K <= N, or nullopt.
std::optional<std::pair<int, int>> ParseShard(const std::string& text);

// The result of one video: the sequence (or none) and its rejects.
struct VideoResult {
  std::vector<core::Sequence> sequences;  // 0 or 1.
  std::vector<core::Reject> rejects;
  int64_t detections = 0;  // Detections read from the video's files.
};

// Processes one job (never throws for bad input; unexpected errors become an
// "internal_error" reject).
VideoResult ProcessVideo(const VideoJob& job, const PrepOptions& options,
                         const core::Skeleton& skeleton, const BodyModel* body_model);

struct PrepReport {
  int64_t videos = 0;      // Jobs of this shard.
  int64_t all_videos = 0;  // Jobs of every shard.
  int64_t resumed = 0;     // Taken from the journal.
  int64_t sequences = 0;
  int64_t frames = 0;
  int64_t detections = 0;  // In the kept sequences (their filter_detections).
  int64_t rejects = 0;
  int64_t internal_errors = 0;
  std::map<std::string, int64_t> rejects_by_reason;
  bool stopped = false;  // stop_after reached: the journal holds the work, no output.
  double time_s = 0;
};

// Runs the pipeline and writes `out` (schema v1, atomically). `provenance`
// goes into the file (its config_yaml the effective configuration);
// `progress`, when given, gets the shard's video count as its total. Throws
// UsageError for bad options or a journal of another configuration.
PrepReport RunPrep(const PrepInput& input, const PrepOptions& options, const std::string& out,
                   bool resume, const core::Provenance& provenance,
                   core::ProgressBar* progress = nullptr);

struct MergeReport {
  int64_t inputs = 0;
  int64_t sequences = 0;
  int64_t frames = 0;
  int64_t rejects = 0;
};

struct MergeOptions {
  // Inputs whose command line says `--shard K/N` must be all N shards, each
  // once; this lets a subset through.
  bool allow_partial_shards = false;
};

// Joins dataset files (e.g. prep shards) into `out` in name order, streaming.
// The inputs must agree on skeleton, classes, source and configuration, no
// video (sequence name, or the part of a reject name before '/') may be in
// two of them, and prep shards must be complete (MergeOptions); otherwise
// InputError naming the file. `provenance` (command line) goes into the
// output; its source and config are the inputs'.
MergeReport MergeDatasets(const std::vector<std::string>& inputs, const std::string& out,
                          core::Provenance provenance, const MergeOptions& options = {});

// The K/N of a prep command line's --shard, or nullopt.
std::optional<std::pair<int, int>> ShardOfCommandLine(const std::string& command_line);

}  // namespace dsag::prep
