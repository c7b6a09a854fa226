// Data-parallel training on libtorch's own distributed engine (c10d): one
// process per rank, a TCPStore at MASTER_ADDR:MASTER_PORT for the
// rendezvous, ProcessGroupGloo for the collectives (CPU tensors; Debian's
// libtorch ships it). Gradients are averaged over ranks after every
// backward pass, so every rank applies the same update and keeps the same
// weights. The generator's and the classifier's training both run on it
// (docs/MODEL.md, "Data-parallel training").
#pragma once

#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <vector>

#include "core/launcher.h"

namespace dsag::classifier {

class ProcessGroup {
 public:
  // Joins the job `info` describes (all ranks must call it; it waits up to
  // info.rendezvous_timeout_s for the others, and as long for each
  // collective). World size 1: a group of one that does nothing.
  // PeerError naming the address and the launcher's variables when the
  // rendezvous fails or times out.
  static std::shared_ptr<ProcessGroup> Join(const core::LaunchInfo& info);
  ~ProcessGroup();

  int rank() const { return info_.rank; }
  int world_size() const { return info_.world_size; }
  bool is_main() const { return info_.rank == 0; }
  const core::LaunchInfo& info() const { return info_; }

  // Every defined gradient of `parameters` becomes its mean over the ranks
  // (one coalesced all-reduce). `extra` (e.g. the step's loss) rides along
  // and comes back as its mean too. Undefined gradients stay undefined.
  void AverageGradients(const std::vector<torch::Tensor>& parameters, std::vector<double>* extra = nullptr);
  // Sums over the ranks, element by element.
  std::vector<double> Sum(const std::vector<double>& values);
  // Rank 0's values into every rank's tensors, in place.
  void Broadcast(const std::vector<torch::Tensor>& tensors);
  void Barrier();

 private:
  ProcessGroup() = default;
  struct Impl;
  core::LaunchInfo info_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dsag::classifier
