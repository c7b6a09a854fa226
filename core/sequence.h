// The in-memory data model: sequences of one or more actors, and a dataset of
// sequences with its provenance. Layouts match the dataset file (FORMAT.md):
// per-frame arrays are frame-major and row-major.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/skeleton.h"

namespace dsag::core {

// One actor over T frames of a sequence (J = skeleton joints).
struct ActorMotion {
  std::vector<float> rotations_6d;  // T*J*6: local rotations, 6D layout of rotation.h.
  std::vector<float> root;          // T*3: root (pelvis) translation, metres.
  std::vector<float> joints;        // T*J*3: joint positions from FK, metres.
  std::vector<uint8_t> valid;       // T: 1 where the actor was observed in that frame.
  std::vector<float> rest_offsets;  // J*3: child minus parent in the parent's rest frame.
};

struct Sequence {
  std::string name;  // e.g. "S001C002P003R002A013".
  int label = -1;    // Contiguous class index into Dataset::class_names.
  int num_frames = 0;
  double fps = 30.0;
  int setup = -1, camera = -1, performer = -1, replication = -1;  // -1: unknown.
  std::vector<ActorMotion> actors;                                // 1..P actors.
  std::map<std::string, uint8_t> splits;                          // Split name -> 0 train, 1 test.
  std::map<std::string, double> columns;  // "refine_*" / "filter_*" measurements.
};

// An input that prep (or any batch command) left out, and why.
struct Reject {
  std::string name;
  std::string reason;  // Short machine-readable word, e.g. "not_front_facing".
  std::string detail;  // Human-readable explanation with the measured value.
};

struct Provenance {
  std::string source = "synth";  // "expose" | "vibe" | "synth" | "generated".
  std::string dsag_version;
  std::string git_sha;
  std::string command_line;
  std::string config_yaml;
  std::string created_utc;  // ISO 8601, e.g. "2026-12-12T05:00:00Z".
};

struct Dataset {
  Skeleton skeleton;
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;  // e.g. the NTU action id of each class.
  std::vector<Sequence> sequences;
  std::vector<Reject> rejects;
  Provenance provenance;

  // Largest number of actors in any sequence (P of the file; at least 1).
  int MaxActors() const;
  // Sum of num_frames over sequences.
  int64_t TotalFrames() const;
};

// Checks that a sequence's arrays have the sizes its num_frames, actor count
// and the skeleton imply, its label indexes `num_classes` classes, and values
// are finite. With `metadata_only`, the per-frame arrays are not looked at
// (a sequence of DatasetReader::metadata(), or one about to be streamed).
// Returns "" when sound, else the first problem, naming the sequence and the
// field.
std::string CheckSequence(const Skeleton& skeleton, size_t num_classes, const Sequence& sequence,
                          bool metadata_only = false);

// One sequence's joints: frames × actors × joints × 3, C order.
struct JointsView {
  const float* data = nullptr;
  int frames = 0;
  int actors = 0;
  int joints = 0;
};

// CheckSequence for every sequence, plus the class table.
std::string CheckDataset(const Dataset& dataset, bool metadata_only = false);

}  // namespace dsag::core
