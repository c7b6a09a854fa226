// A feature extractor brought from another paper or framework: a
// TorchScript module (torch.jit.trace or torch.jit.script, then .save) whose
// forward(x) returns (logits (N, C), features (N, F)), with `model.json`
// beside `model.pt` naming what it reads (docs/CLASSIFIER.md, "Other
// evaluators"):
//
//   {"format": "dsag-extractor", "topology": "smpl24",
//    "classes": ["warm_up", ...], "class_source_ids": [1, ...],  (ids optional)
//    "input": {"layout": "ntc", "frames": 60, "persons": 1,
//              "center_joint": "pelvis", "crop": 1.0},
//    "features": 30}                                             (optional)
//
// layout "nctvm": CTR-GCN's (N, 3, T, V, M); "ntc": (N, T, M·V·3), every
// frame's joints flattened actor by actor (action2motion's, ACTOR's GRU).
// The input is built by the built-in classifier's transform (classifier/
// input.h): the centred crop `crop` of the frames resized linearly to T,
// centred on actor 1's `center_joint` at its first frame (null: as they are).
#pragma once

#include <memory>
#include <string>

#include "classifier/checkpoint.h"
#include "classifier/train.h"

namespace dsag::classifier {

class ScriptExtractor {
 public:
  // Reads `path` (torch::jit::load) and its sidecar (SidecarPath); InputError
  // naming the file and field for a sidecar that is incomplete or names an
  // unknown topology, joint or layout, and for a module that cannot be loaded.
  static ScriptExtractor Load(const std::string& path);
  ScriptExtractor(ScriptExtractor&&) noexcept;
  ScriptExtractor& operator=(ScriptExtractor&&) noexcept;
  ~ScriptExtractor();

  // The classes, skeleton and transform in the built-in classifier's terms
  // (spec.arch "torchscript", spec.channels {F} once known).
  const ClassifierInfo& info() const { return info_; }
  const std::string& layout() const { return layout_; }
  const std::string& path() const { return path_; }
  nlohmann::ordered_json Json() const;

  // Eval-mode forward over `set` in batches. InputError naming the module
  // when forward does not return two tensors (N, C) and (N, F) with C the
  // sidecar's class count (and F its "features" where given), F differing
  // between batches, or a non-finite value.
  Inference Run(const MotionSet& set, int batch_size = 32);

 private:
  ScriptExtractor();
  struct Module;
  std::unique_ptr<Module> module_;
  ClassifierInfo info_;
  std::string layout_, path_;
  int features_ = 0;  // 0: not given, learnt from the first batch
  nlohmann::ordered_json sidecar_;
};

}  // namespace dsag::classifier
