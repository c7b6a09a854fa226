// Test support: the synth corpus's detections as the estimator adapters
// report them (prep::Detection, prep::VideoObservations), without writing
// files, and one synth person's detections as a core::ActorMotion. Kept with
// the ground truth of each detection, so tracking and filters can be scored.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/rotation.h"
#include "core/sequence.h"
#include "prep/observation.h"
#include "synth/corpus.h"
#include "synth/corruption.h"

namespace dsag::prep {

inline constexpr int kSynthSmplh52Joints = 52;

// One synth detection as an adapter reports it: the smplh52 subset of the
// rotations and pelvis-relative joints, root = transl, box = bounding box of
// the 52 joints projected into the camera.
inline Detection DetectionFromSynth(const synth::SynthObservation& obs, const synth::SynthDetection& d,
                                    const std::string& source) {
  Detection out;
  out.frame = d.frame;
  out.rotations.resize(kSynthSmplh52Joints * 9);
  out.joints.resize(kSynthSmplh52Joints * 3);
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (int j = 0; j < kSynthSmplh52Joints; ++j) {
    const int x = synth::SmplxFromSmplh52(j);
    for (int k = 0; k < 9; ++k) out.rotations[9 * j + k] = d.rotations[9 * x + k];
    double p[3];
    for (int k = 0; k < 3; ++k) {
      out.joints[3 * j + k] = d.joints[3 * x + k];
      p[k] = d.joints[3 * x + k] + d.transl[k];
    }
    const std::array<double, 2> px = ProjectToImage(obs.camera, p);
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], px[k]);
      hi[k] = std::max(hi[k], px[k]);
    }
  }
  out.box = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[0] - lo[0], hi[1] - lo[1]};
  out.root = d.transl;
  out.has_fingers = true;
  const synth::SynthPerson& person = obs.people.at(d.person);
  for (int k = 0; k < 10; ++k) out.betas[k] = person.betas[k];
  out.height_m = person.height_m;
  out.source = source;
  return out;
}

// A whole synth sequence's observation as one video, with who each
// detection is.
struct SynthVideo {
  VideoObservations video;
  std::vector<int> person;       // Per detection: index into synth::SynthObservation::people.
  std::vector<uint8_t> outlier;  // Per detection: a planted outlier estimate.
};

inline SynthVideo VideoFromSynth(const synth::SynthObservation& obs, const std::string& name) {
  SynthVideo out;
  out.video.video = name;
  out.video.source = name;
  int last = -1;
  for (const synth::SynthDetection& d : obs.detections) {
    out.video.detections.push_back(DetectionFromSynth(obs, d, name));
    out.person.push_back(d.person);
    out.outlier.push_back(d.outlier ? 1 : 0);
    last = std::max(last, d.frame);
  }
  out.video.num_frames = last + 1;
  return out;
}

// The detections `indices` (increasing frame) of a video as one actor over
// num_frames frames, camera frame: rotations to 6D, root, joints = the
// detection's joints + root, valid where a detection exists. rest_offsets
// (52*3) are copied when given.
inline core::ActorMotion ActorMotionFromDetections(const VideoObservations& video,
                                                   const std::vector<int>& indices, int num_frames,
                                                   const std::vector<double>& rest_offsets = {}) {
  const int J = kSynthSmplh52Joints;
  core::ActorMotion m;
  m.rotations_6d.assign(static_cast<size_t>(num_frames) * J * 6, 0.0f);
  m.root.assign(static_cast<size_t>(num_frames) * 3, 0.0f);
  m.joints.assign(static_cast<size_t>(num_frames) * J * 3, 0.0f);
  m.valid.assign(num_frames, 0);
  for (double v : rest_offsets) m.rest_offsets.push_back(static_cast<float>(v));
  for (int i : indices) {
    const Detection& d = video.detections[i];
    const size_t t = d.frame;
    m.valid[t] = 1;
    for (int j = 0; j < J; ++j) {
      double s[6];
      core::RotationMatrixToSixd(&d.rotations[9 * j], s);
      for (int k = 0; k < 6; ++k) m.rotations_6d[(t * J + j) * 6 + k] = static_cast<float>(s[k]);
      for (int k = 0; k < 3; ++k)
        m.joints[(t * J + j) * 3 + k] = static_cast<float>(d.joints[3 * j + k] + d.root[k]);
    }
    for (int k = 0; k < 3; ++k) m.root[t * 3 + k] = static_cast<float>(d.root[k]);
  }
  return m;
}

// The detections of synth person `person` as an ActorMotion (camera frame),
// with the person's smplh52 rest offsets.
inline core::ActorMotion ActorMotionFromSynth(const synth::SynthObservation& obs, const SynthVideo& video,
                                              int person) {
  std::vector<int> indices;
  for (size_t i = 0; i < video.person.size(); ++i)
    if (video.person[i] == person) indices.push_back(static_cast<int>(i));
  std::vector<double> offsets;
  const std::vector<double>& x = obs.people.at(person).rest_offsets;
  for (int j = 0; j < kSynthSmplh52Joints; ++j)
    for (int k = 0; k < 3; ++k) offsets.push_back(x[3 * synth::SmplxFromSmplh52(j) + k]);
  return ActorMotionFromDetections(video.video, indices, obs.num_frames, offsets);
}

// The first two-actor sequence of a small synth corpus in which every
// sequence has a bystander (the reader tests' round trips).
inline synth::SynthSequence TwoPersonSequence() {
  synth::SynthOptions options;
  options.corpus.classes = 20;
  options.corpus.per_class = 1;
  options.corpus.max_frames = 40;
  options.corpus.min_frames = 30;
  options.corruption.spurious_probability = 1.0;
  const auto classes = synth::MakeSynthClasses(options.corpus.classes);
  const auto plans = synth::PlanSynthCorpus(options, classes);
  for (const synth::SynthSequencePlan& plan : plans) {
    if (classes[plan.label].num_actors == 2) return synth::MakeSynthSequence(options, classes, plan);
  }
  return synth::MakeSynthSequence(options, classes, plans[0]);
}

}  // namespace dsag::prep
