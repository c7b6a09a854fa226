// dsag import: whole-sequence datasets in the files their own tools ship ->
// one dataset file (schema of formats/dataset.h), no tracking (docs/IMPORT.md).
//
//   ntu-kinect  NTU RGB+D's Kinect .skeleton text files (a folder of them, or
//               one): ntu25 joints, no rotations; up to two bodies by the
//               usual rule (ntu_skeleton.h), as many as the class has actors;
//               NTU names, the NTU-120 class table, cross_subject,
//               cross_setup and cross_view splits
//   amass       AMASS .npz files anywhere under a folder, SMPL+H (poses
//               (T,156)) or SMPL-X (*_stageii.npz, poses (T,165)) release:
//               smplh52 (or smplx55) local rotations, z up turned to y up,
//               rest offsets from the betas with --body-model, else the
//               built-in template; labels from BABEL (--labels, clips per
//               segment and category) or a --manifest CSV, else one class
//               "unlabelled"
//   humanact12  ACTOR's humanact12poses.pkl (poses (T,72), joints3D
//               (T,24,3), y): smpl24 rotations with the rest skeleton read
//               off joints3D, the 12 coarse HumanAct12 classes
//   uestc       ACTOR's UESTC folder (vibe_cache_refined.pkl: pose (T,72),
//               joints3d, orig_cam lists; info/names.txt, num_frames_min.txt,
//               action_classes.txt): smpl24 rotations on the template
//               skeleton, the root from VIBE's camera as ACTOR computes it,
//               ACTOR's view normalisation, its cross-subject split
//   h36m        VideoPose3D's data_3d_h36m.npz (positions_3d: an object
//               array holding a pickled dict subject -> action -> (T,32,3)
//               metres, read with the safe pickle subset): h36m32 joints, no
//               rotations, the 15 actions, S9 and S11 as cross_subject test
//
// Each input item (a file, or an entry of a pickle) is read on its own, in
// parallel (oneTBB); a bad item becomes a /rejects row with its reason and
// the error, and the others go on. The output is written in sequence-name
// order by formats::WriteDatasetStreaming: items are read once for the
// metadata and again, a block at a time, for the frames, so memory stays at
// a block of sequences whatever the corpus size. The same inputs give the
// same bytes whatever the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/logging.h"
#include "core/sequence.h"
#include "prep/ntu.h"
#include "prep/ntu_skeleton.h"
#include "refine/options.h"

namespace dsag::prep {

struct ImportOptions {
  std::string source;  // ntu-kinect | amass | humanact12 | h36m | uestc
  std::string in;      // A file or a folder (see above).
  // Output frame rate; the source's own rate when 0. Sources whose rate
  // differs are resampled (rotations by slerp, positions linearly; joints
  // with rotations come from FK after resampling).
  double fps = 0.0;
  // humanact12, uestc: the rate of the shipped frames when 0: 20 for
  // HumanAct12 (ACTOR's and action2motion's), 30 for UESTC (Kinect v2
  // video). The other sources carry theirs.
  double source_fps = 0.0;
  // uestc: front (ACTOR's view normalisation: the second side's views turned
  // about y by -view * 45 degrees to face the camera, its view 8 left out)
  // or keep (as VIBE saw them).
  std::string uestc_views = "front";
  // amass: SMPL+H / SMPL-X / SMPL .npz body model for the rest offsets from
  // each file's betas (prep/body_model.h); "" uses the built-in template.
  std::string body_model;
  // amass: CSV with columns path (the .npz relative to --in, with or without
  // .npz), class_name, optional source_id and split_<name> (0/1 or
  // train/test); files it does not list are rejected as not_in_manifest.
  std::string manifest;
  // amass: BABEL's babel_v1.0_release folder (prep/babel.h): each file is
  // cut into one clip per (segment, action category) of its annotations,
  // labelled by the category, split `babel` from train.json (0) / val.json
  // (1). Exclusive with manifest.
  std::string labels;
  // amass with labels: the class set, BABEL's action-recognition subsets
  // babel60 or babel120, or babel150 (every category); clips of other
  // categories are rejected as class_not_kept.
  std::string babel_classes = "babel60";
  // amass: smplh52 (SMPL-X drops jaw and eyes) or smplx55 (SMPL-X files only).
  std::string topology = "smplh52";
  // The input's up axis: "" the source's convention (amass z, humanact12
  // auto, ntu-kinect y), auto (detected from the data, core/canonical.h:
  // the head above the feet), or y, -y, z, -z. The output is y up.
  std::string up;
  // Refine every sequence (refine::RefineSequence with refine_options) after
  // resampling: sources with rotations only. A sequence whose refinement
  // fails is kept unrefined, or with refine_options.on_failure = reject
  // becomes a refine_failed reject. The refined items wait in a journal
  // folder beside the output (<out>.import-journal/, removed at the end), so
  // each is refined once and memory stays bounded.
  bool refine = false;
  refine::RefineOptions refine_options;
  // Sequences shorter than this (after resampling) are rejected as too_short.
  int min_frames = 1;
  // ntu-kinect: the class table (names and actor counts by NTU action id);
  // the built-in NTU-120 table by default (RunImport fills it when empty).
  ClassTable ntu_classes;
  BodySelectionOptions bodies;

  std::string Check() const;
};

struct ImportReport {
  int64_t inputs = 0;  // Items read (files, or pickle entries).
  int64_t sequences = 0;
  int64_t frames = 0;
  int64_t rejects = 0;
  int64_t internal_errors = 0;
  std::map<std::string, int64_t> rejects_by_reason;
  int64_t classes = 0;
  std::string skeleton;  // Topology id written.
  std::string rest;      // Where the rest offsets came from.
  std::string up;        // The input's up axis, turned to y.
  double time_s = 0;
};

// Reads `options.in` and writes `out` atomically. `provenance` goes into the
// file (its source is set to options.source). Throws UsageError for bad
// options or an input that is neither the expected file nor a folder,
// InputError for a bad manifest or body model; per-item problems are rejects.
ImportReport RunImport(const ImportOptions& options, const std::string& out,
                       core::Provenance provenance, core::ProgressBar* progress = nullptr);

// The sources RunImport knows, for --help and messages.
const std::vector<std::string>& ImportSources();

// ---- Shared by the sources (prep/import_*.cc) ----

// What one input item gave: sequences whose label indexes the source's
// class table (ImportSource::classes()), and rejects.
struct ImportedItem {
  std::vector<core::Sequence> sequences;
  std::vector<core::Reject> rejects;
};

class ImportSource {
 public:
  virtual ~ImportSource() = default;
  virtual const core::Skeleton& skeleton() const = 0;
  virtual bool has_rotations() const = 0;
  virtual int64_t num_items() const = 0;
  // A stable name of item i for rejects (file relative path, pickle index).
  virtual std::string item_name(int64_t i) const = 0;
  // Reads item i; thread-safe. InputError becomes an `unreadable` reject of
  // the item, anything else an `internal_error` one.
  virtual ImportedItem Read(int64_t i) const = 0;
  // The source's class table; labels of Read()'s sequences index it.
  virtual const std::vector<ActionClass>& classes() const = 0;
  // true: the output keeps every class of the table (a fixed benchmark
  // table); false: only the classes some sequence has, in table order.
  virtual bool keep_all_classes() const = 0;
  // Where the rest offsets come from, for the report and the provenance.
  virtual std::string rest_description() const = 0;
  // Rejects found while listing the inputs (e.g. manifest rows without a file).
  virtual std::vector<core::Reject> listing_rejects() const { return {}; }
  // The up axis the input was turned from ("" when fixed by the source).
  virtual std::string up_axis() const { return ""; }
};

std::unique_ptr<ImportSource> MakeNtuKinectSource(const ImportOptions& options);
std::unique_ptr<ImportSource> MakeAmassSource(const ImportOptions& options);
std::unique_ptr<ImportSource> MakeHumanAct12Source(const ImportOptions& options);
std::unique_ptr<ImportSource> MakeH36mSource(const ImportOptions& options);
std::unique_ptr<ImportSource> MakeUestcSource(const ImportOptions& options);

// Helpers for the sources.
// Resamples `sequence` from its fps to `fps` (no-op when 0 or equal); with
// rotations the joints are recomputed by FK from the resampled rotations.
void ResampleImported(const core::Skeleton& skeleton, bool has_rotations, double fps,
                      core::Sequence* sequence);
// The frame count of `num_frames` frames at from_fps resampled to fps (0:
// not resampled).
int ResampledFrames(int num_frames, double from_fps, double fps);
// Rest offsets of a positions-only actor: each bone's median length along
// its mean direction (the set has no rest rotations to refer to).
std::vector<float> RestOffsetsOfPositions(const core::Skeleton& skeleton, int num_frames,
                                          const std::vector<float>& joints);
// Local rotations in our 6D layout (T * map.size() * 6) from axis-angle
// poses (T rows of `row` values): output joint j takes the three values at
// 3 * map[j] of each row; joint 0's rotation is premultiplied by
// `root_turn` (row-major 3x3, e.g. z up to y up). InputError naming
// `source` and `field` for a non-finite value.
std::vector<float> AxisAngleToSixd(const std::vector<double>& poses, int num_frames, int row,
                                   const std::vector<int>& map, const double* root_turn,
                                   const std::string& source, const std::string& field);
// FK joints of an actor with rotations_6d, root and rest_offsets filled.
void ComputeJoints(const core::Skeleton& skeleton, int num_frames, core::ActorMotion* actor);
// The up axis most of `count` sequences vote for (core::DetectUpAxis of
// skeleton's joints); fill(i, &sequence) gives sequence i's joints, or
// returns false to skip it. InputError naming source and field when none
// votes.
std::string VoteUpAxis(const core::Skeleton& skeleton, size_t count,
                       const std::function<bool(size_t, core::Sequence*)>& fill,
                       const std::string& source, const std::string& field);
// The inputs of a source reading one file or a folder of files: root and
// the paths under it (ListFilesWithSuffix), or the file alone.
void ListInputs(const std::string& in, const std::string& suffix, std::string* root,
                std::vector<std::string>* files);
// Files under `root` (recursively; linked folders followed, each folder
// read once, to a depth of 32) whose names end in `suffix`, as paths relative to root, sorted;
// UsageError when root is not a folder or holds no such file.
std::vector<std::string> ListFilesWithSuffix(const std::string& root, const std::string& suffix);

}  // namespace dsag::prep
