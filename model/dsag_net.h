// The DSAG network (PROTOCOL.md §6) in libtorch, module for module as
// skelemoa/dsag model.py builds its Model: the same parameter and buffer
// names ("encoder1.shortcut.conv.weight", "decoder_attn2_hand.gamma",
// "z_pre", "pi"), shapes and registration order, the layers the release
// registers but never calls included (encoder_attn0, each BasicBlock's bn1
// and bn2, every attention's layer_norm), so a state_dict of the reference
// loads here and ours loads there. docs/MODEL.md draws the shapes.
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

#include "model/dsag_config.h"

namespace dsag::model {

// One batch as the network reads it (B sequences, T steps, P actors).
struct DsagInput {
  torch::Tensor body;       // (B, T, P·Jb·6) local 6D of the body stream's joints
  torch::Tensor hand;       // (B, T, P·Jh·6), undefined without a hand stream
  torch::Tensor label;      // (B, C) one-hot, float
  torch::Tensor viewpoint;  // (B, 6) actor 1's root 6D at step 0
  torch::Tensor root;       // (B, T, 3P) trajectory: actor 1's root, then the others minus it
  torch::Tensor duration;   // (B, T, 1) the duration curve
  torch::Tensor wrist;      // (B, T, P·2·3) root-relative wrists (right, left) per actor
  torch::Tensor noise;      // (B, Z) the posterior sample's noise; undefined: drawn
};

struct DsagOutput {
  torch::Tensor body;      // (B, T, P, Jb, 6)
  torch::Tensor hand;      // (B, T, P, Jh, 6), undefined without a hand stream
  torch::Tensor kl;        // () one-sample Monte Carlo KL, mean over the batch
  torch::Tensor root;      // (B, T, 3P), undefined without trajectory
  torch::Tensor duration;  // (B, T, 1)
  torch::Tensor mean, var; // (B, Z) the posterior (Forward only)
};

class DsagNetImpl : public torch::nn::Module {
 public:
  DsagNetImpl(const DsagConfig& config, const DsagShape& shape);

  // Encode, sample the posterior (libtorch's generator), decode.
  DsagOutput Forward(const DsagInput& in);

  // Decoding from latent codes z (B, Z) with labels (B, C) and viewpoints
  // (B, 6): what generation runs.
  DsagOutput Decode(const torch::Tensor& z, const torch::Tensor& label,
                    const torch::Tensor& viewpoint);

  // Latent codes from the prior for each label index (B,): component
  // `label mod K` ("class") or a uniform one ("uniform"); N(0, I) for the
  // unimodal prior. Draws from libtorch's generator.
  torch::Tensor SamplePrior(const torch::Tensor& labels);

  // sum(p.numel()) over parameters(), as the release counts (pi included).
  int64_t NumParameters() const;

  const DsagConfig& config() const { return config_; }
  const DsagShape& shape() const { return shape_; }

 private:
  struct Stream;  // the modules of one stream (body or hand)
  torch::Tensor Encode(Stream& s, const torch::Tensor& x, int rows);
  torch::Tensor DecodeStream(Stream& s, const torch::Tensor& z, int rows);
  torch::Tensor Attend(const std::shared_ptr<torch::nn::Module>& attention, const torch::Tensor& x);

  DsagConfig config_;
  DsagShape shape_;
  std::shared_ptr<Stream> body_, hand_;
  torch::Tensor z_pre_, pi_;
  std::vector<torch::nn::Conv1d> root_dec_, root_enc_, seq_enc_, seq_dec_, wrist_enc_;
  torch::nn::Linear root5_{nullptr}, r_encoder4_{nullptr}, seq_encoder4_{nullptr},
      seq_decoder1_{nullptr}, wrist_encoder4_{nullptr}, hidden2latent_{nullptr},
      latent2hidden_{nullptr};
};
TORCH_MODULE(DsagNet);

// 6D (…, 6) in the DSAG layout to rotation matrices (…, 3, 3), as the
// release's rot6d_to_rotmat (normalisation with eps 1e-6).
torch::Tensor SixdToMatrices(const torch::Tensor& sixd);

// Batched forward kinematics without translation: local rotations
// (M, J, 3, 3) and rest offsets (M, J, 3) (child minus parent; offsets[0] is
// the root's rest position) -> joint positions (M, J, 3), as the release's
// batch_rigid_transform. parents[j] < j.
torch::Tensor ForwardKinematics(const torch::Tensor& rotations, const torch::Tensor& offsets,
                                const std::vector<int>& parents);

// The stream outputs (B, T, P, Jb, 6) and (B, T, P, Jh, 6) (hand undefined:
// one stream) as (B, T, P, J, 6) in skeleton order.
torch::Tensor StreamsToSkeleton(const torch::Tensor& body, const torch::Tensor& hand,
                                const std::vector<int>& body_index, const std::vector<int>& hand_index);

// Root-relative joints (B, T, P, J, 3) of local 6D rotations (B, T, P, J, 6)
// with each actor's rest offsets (B, P, J, 3).
torch::Tensor JointsFromRotations(const torch::Tensor& sixd, const torch::Tensor& offsets,
                                  const std::vector<int>& parents);

// The training batch's targets beside DsagInput.
struct DsagTarget {
  torch::Tensor joints;  // (B, T, P, J, 3) root-relative (FK without translation)
  torch::Tensor offsets; // (B, P, J, 3) rest offsets per actor
  torch::Tensor mask;    // (B, T) 1 for steps inside the sequence
  torch::Tensor leg;     // (B,) 1 for the leg classes
};

struct DsagLoss {
  torch::Tensor total;
  // Terms, unweighted: "3d", "6d", "leg", "3d_hand", "6d_hand", "kl", "root", "length".
  std::vector<std::pair<std::string, torch::Tensor>> terms;
};

// The release's loss (pose.py loss_function and train): masked L1 terms,
// 3D through FK with each actor's rest offsets; switches of the config drop
// terms. `body_index` / `hand_index`: the skeleton joints of each stream (in
// stream order); `leg_joints`: indices into the body stream.
DsagLoss ComputeLoss(const DsagConfig& config, const DsagInput& in, const DsagOutput& out,
                     const DsagTarget& target, const std::vector<int>& parents,
                     const std::vector<int>& body_index, const std::vector<int>& hand_index,
                     const std::vector<int>& leg_joints);

// The 3D body term (ComputeLoss's "3d") of a motionless prediction: each
// sequence's local 6D averaged over its valid steps, held for every step.
// Per row: (B, 2) float64 of [sum of |error| over the valid steps' body
// joint coordinates, their count], so any set of rows pools as the loss does.
// A generator that reconstructs no better than this has learned poses, not
// motion (the static-pose plateau of docs/BENCHMARKS.md).
torch::Tensor StaticPoseError3d(const DsagInput& in, const DsagTarget& target, const std::vector<int>& parents,
                                const std::vector<int>& body_index, const std::vector<int>& hand_index);

}  // namespace dsag::model
