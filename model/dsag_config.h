// The DSAG generator's configuration (configs/dsag_*.yaml bind onto it):
// the network's shape and switches, the loss weights and the training
// schedule. Plain C++: commands read and print it without libtorch.
//
// Every dimension of the network follows from frames (T), actors (P), the
// joints of each stream and latent (PROTOCOL.md §6, docs/MODEL.md): with
// T = 64, P = 2, 22 body and 30 finger joints and latent 768 it is the
// reference's Model(num_class, 768, components) layer for layer.
#pragma once

#include <string>
#include <vector>

namespace dsag::formats {
class ConfigBinder;
}

namespace dsag::model {

struct DsagConfig {
  // --- network -------------------------------------------------------
  int frames = 64;      // T: time steps the network sees (a multiple of 16, >= 32)
  int stride = 4;       // dataset frames per step (the paper subsamples NTU x4)
  int actors = 2;       // P: actor slots; one-actor sequences fill slot 2 with actor 1
  int latent = 768;     // Z: the latent code's width
  int components = 0;   // K: mixture components; 0 = the number of classes
  int heads = 3;        // attention heads
  // Switches of the paper's Table 3 (the ablations).
  bool hand_stream = true;    // false: one stream over every joint ("no hand module")
  bool attention = true;      // false: "no attention" (the attention layers are left out)
  bool wrist_encoder = true;  // false: "no wrist encoder"
  bool trajectory = true;     // false: in-place datasets (no root encoder, decoder, loss)
  std::string prior = "mixture";  // mixture | unimodal (N(0, I))
  // Shape-changing ablations (docs/MODEL.md draws each): ST levels per
  // stream (1 | 2; the release's 2), the order inside a level
  // (spatial_first: the release's | temporal_first, the decoder mirrored),
  // and where the attention sits (after each encoder level: the release's |
  // before it, the decoder mirrored).
  int st_blocks = 2;
  std::string st_order = "spatial_first";
  std::string attention_position = "after";
  // Where the paper and the release differ (docs/MODEL.md). Neither changes
  // the parameter set.
  std::string duration = "cumulative";  // cumulative (paper: monotone) | sigmoid (release)
  std::string component_choice = "class";  // class (paper: k = class mod K) | uniform (release)
  double duration_threshold = 0.975;       // θ_s: length = steps whose curve value is below it
  // The duration decoder's first activation, after Linear(E, T/16): relu
  // (the release) | leaky (slope 0.01; a unit negative for every input
  // still learns, where a ReLU's stays dead: docs/MODEL.md). Not a paper
  // difference: the paper does not give this layer.
  std::string duration_hidden = "relu";
  // --- loss ------------------------------------------------------------
  // 10·(L3d + 10·L6d + 10·Lleg + L3d_hand + L6d_hand) + 0.1·KL + Lroot + 2·Lseq
  double weight_pose = 10, weight_6d = 10, weight_leg = 10, weight_kl = 0.1, weight_root = 1,
         weight_length = 2;
  bool loss_3d = true, loss_rotation = true, loss_trajectory = true, loss_length = true;
  // Classes whose leg rotations get the extra term Lleg, by source id. The
  // release's leg_cls, [23, 25, 87, 88, 90] 0-based: NTU A024 kicking
  // something, A026 hopping, and A088 take off bag, A089 put object into
  // bag, A091 open a box (the last three look like an indexing slip in the
  // release; kept for parity, docs/MODEL.md).
  std::vector<int> leg_classes = {24, 26, 88, 89, 91};
  // --- training ----------------------------------------------------------
  int epochs = 400;
  int batch_size = 100;
  double learning_rate = 1.5e-2;
  double weight_decay = 1e-3;
  int lr_step = 20;          // StepLR step_size
  double lr_gamma = 0.5;     // StepLR gamma
  int lr_step_until = 170;   // the release steps the scheduler only before this epoch
  int noise_warmup = 0;      // epochs over which the posterior noise grows linearly to 1 (0: none)
  // Random restarts (TrainGenerator): train `restarts` runs with seeds seed,
  // seed+1, ... for restart_epochs epochs each, keep the one with the lowest
  // mean training loss over its last 10 of them and train it on to `epochs`
  // (the same weights as that seed's uninterrupted run); restart_epochs >=
  // epochs keeps the best of full runs. 1: no restarts.
  int restarts = 1;
  int restart_epochs = 150;
  // When none of the `restarts` candidates has left the static-pose plateau
  // (its 3D term over its last 10 epochs at or above restart_escape times
  // the error of holding each sequence's mean pose), up to `restart_more`
  // further candidates are tried, one at a time, until one has. On the demo
  // corpus the plateau sits at 2.26-2.28 times that error, and candidates
  // that have left it at 1.4-1.7 times by epoch 150 (docs/BENCHMARKS.md).
  int restart_more = 0;
  double restart_escape = 2.0;
  int seed = 0;

  void Bind(formats::ConfigBinder* binder);
  // "" when usable, else the reason.
  std::string Check() const;
};

// The learning rate of epoch `epoch0` (0-based): StepLR as the release runs it.
double LearningRateAt(const DsagConfig& config, int epoch0);

// The factor on the posterior sample's noise in epoch `epoch0` (0-based):
// epoch0 / noise_warmup during the warm-up (0 in the first epoch: an
// autoencoder's step), then 1.
double PosteriorNoiseScale(const DsagConfig& config, int epoch0);

// The network's dimensions for a config and a skeleton split into streams.
struct DsagShape {
  int frames = 0, actors = 0;
  int body_joints = 0, hand_joints = 0;  // hand_joints 0: one stream
  int classes = 0, components = 0, latent = 0, heads = 0;
  int body_feature = 0, hand_feature = 0;  // encoder widths E_b, E_h
  int feature() const { return body_feature + hand_feature; }
};
// `stream_body` joints go to the body stream, the rest (fingers) to the hand
// stream when config.hand_stream; else all to one stream.
DsagShape ShapeFor(const DsagConfig& config, int body_joints, int hand_joints, int classes);

}  // namespace dsag::model
