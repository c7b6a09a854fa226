// A trained classifier on disk: `clf.pt`, the network's state_dict in
// PyTorch's own torch.save format (formats/torch_state_dict.h: torch.load
// reads it, load_state_dict(strict=True) accepts it into the reference
// model), and `clf.json` beside it, the sidecar that says what the weights
// mean: architecture, skeleton, classes, input transform, training and
// results. Neither is usable without the other; both are written atomically.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "classifier/arch.h"
#include "classifier/network.h"
#include "classifier/input.h"
#include "core/skeleton.h"
#include "formats/torch_state_dict.h"

namespace dsag::classifier {

struct ClassifierInfo {
  ArchSpec spec;
  InputTransform transform;
  core::Skeleton skeleton;
  // The output layer's classes: names and the source ids (e.g. NTU action
  // ids) they are matched by.
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;
  nlohmann::ordered_json training = nlohmann::ordered_json::object();  // config, data, epochs
  nlohmann::ordered_json results = nlohmann::ordered_json::object();   // best/last accuracy
  std::string dataset_checksum;
  std::string dsag_version;
};

// "clf.json" for "clf.pt" (the extension replaced), "clf.json" for "clf".
std::string SidecarPath(const std::string& weights_path);

// torch::save of an optimiser's state through formats::WriteFileAtomic, so a
// full disk is an EnvironmentError and never leaves a half file.
void SaveOptimizerAtomic(const torch::optim::Optimizer& optimizer, const std::string& path);

// "run/clf" for "run/clf.pt": the prefix of a training run's other files
// (clf.last.pt, clf.log.csv, clf.curves.png).
std::string RunStem(const std::string& weights_path);

nlohmann::ordered_json ToJson(const ClassifierInfo& info);
// InputError naming `source` and the field for a sidecar that is incomplete
// or inconsistent.
ClassifierInfo InfoFromJson(const nlohmann::json& j, const std::string& source);

// A fresh network for `info`, of its spec's architecture (the reference's
// initialisation from libtorch's generator: seed it first).
Network MakeNetwork(const ClassifierInfo& info);

// The module's parameters and buffers as state_dict tensors (contiguous copies).
std::vector<formats::TorchTensor> ExportState(torch::nn::Module& module);
// Copies `tensors` into the module's parameters and buffers by name, strictly:
// InputError naming `source` and every missing, unexpected or misshapen
// tensor (up to 10 of each).
void ImportState(torch::nn::Module& module, const std::vector<formats::TorchTensor>& tensors,
                 const std::string& source);

struct LoadedClassifier {
  ClassifierInfo info;
  Network model;
};

// Writes the weights and the sidecar, each atomically (weights first).
void SaveClassifier(const std::string& path, NetworkImpl& model, const ClassifierInfo& info);
// Reads both and checks them against each other; the model is in eval mode.
LoadedClassifier LoadClassifier(const std::string& path);

}  // namespace dsag::classifier
