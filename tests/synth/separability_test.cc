// Class separability of the default corpus: a nearest-centroid classifier on
// simple joint statistics must tell the clean classes apart on held-out
// sequences (>= 90%), while the estimator-like version keeps it below 100%.
// If the first fails the classes are not distinct enough to train on; if the
// second fails the task is trivial and would not show a method's quality.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "synth/corpus.h"

namespace dsag::prep {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;

// Joints of one actor in one frame, in the pelvis's frame (so the camera, the
// facing and the position on the stage drop out), and the pelvis itself.
struct Frame {
  Matrix3d pelvis;  // Global rotation of the pelvis.
  Vector3d root;
  std::vector<Vector3d> joints;  // 52 joints, world axes, any origin.
};

// Features of a track of frames: per joint the mean and spread of its
// position in the pelvis frame and its mean speed, plus the root's
// displacement and the pelvis's turn over the track, in the first frame's
// pelvis frame.
VectorXd Features(const std::vector<Frame>& frames, double fps) {
  const int J = 52;
  VectorXd f = VectorXd::Zero(J * 7 + 4);
  if (frames.size() < 2) return VectorXd::Zero(J * 7 + 16);
  const double n = static_cast<double>(frames.size());
  std::vector<Vector3d> mean(J, Vector3d::Zero()), sq(J, Vector3d::Zero());
  std::vector<double> speed(J, 0.0);
  for (size_t t = 0; t < frames.size(); ++t) {
    for (int j = 0; j < J; ++j) {
      const Vector3d local = frames[t].pelvis.transpose() * (frames[t].joints[j] - frames[t].root);
      mean[j] += local / n;
      sq[j] += local.cwiseProduct(local) / n;
      if (t > 0) {
        const Vector3d prev =
            frames[t - 1].pelvis.transpose() * (frames[t - 1].joints[j] - frames[t - 1].root);
        speed[j] += (local - prev).norm() * fps / (n - 1);
      }
    }
  }
  for (int j = 0; j < J; ++j) {
    f.segment<3>(7 * j) = mean[j];
    f.segment<3>(7 * j + 3) = (sq[j] - mean[j].cwiseProduct(mean[j])).cwiseMax(0.0).cwiseSqrt();
    f[7 * j + 6] = speed[j];
  }
  const Matrix3d P0 = frames.front().pelvis;
  const Vector3d travel = P0.transpose() * (frames.back().root - frames.front().root);
  f.segment<3>(7 * J) = travel;
  const Vector3d z0 = P0.col(2), z1 = frames.back().pelvis.col(2);
  f[7 * J + 3] = std::acos(std::clamp(z0.dot(z1), -1.0, 1.0));
  // The trend over time: the root at each quarter of the track, in the first
  // frame's pelvis frame (tells walking towards from walking apart).
  VectorXd trend(12);
  for (int q = 0; q < 4; ++q) {
    const size_t t = (frames.size() - 1) * (q + 1) / 4;
    trend.segment<3>(3 * q) = P0.transpose() * (frames[t].root - frames.front().root);
  }
  VectorXd out(f.size() + trend.size());
  out << f, trend;
  return out;
}

// Features of a two-person sequence add actor 2's and the actors' distance.
VectorXd SequenceFeatures(const std::vector<std::vector<Frame>>& actors, double fps) {
  VectorXd a = Features(actors[0], fps);
  VectorXd b = actors.size() > 1 ? Features(actors[1], fps) : VectorXd::Zero(a.size());
  double d0 = 0, d1 = 0;
  if (actors.size() > 1 && !actors[1].empty() && !actors[0].empty()) {
    d0 = (actors[0].front().root - actors[1].front().root).norm();
    d1 = (actors[0].back().root - actors[1].back().root).norm();
  }
  VectorXd out(a.size() * 2 + 3);
  out << a, b, d0, d1, actors.size() > 1 ? 1.0 : 0.0;
  return out;
}

Matrix3d FromSixd(const float* d) {
  Matrix3d R;
  Vector3d b1(d[0], d[2], d[4]), a2(d[1], d[3], d[5]);
  b1.normalize();
  Vector3d b2 = (a2 - b1.dot(a2) * b1).normalized();
  R.col(0) = b1;
  R.col(1) = b2;
  R.col(2) = b1.cross(b2);
  return R;
}

std::vector<std::vector<Frame>> CleanFrames(const core::Sequence& q) {
  std::vector<std::vector<Frame>> out;
  for (const core::ActorMotion& a : q.actors) {
    std::vector<Frame> frames(q.num_frames);
    for (int t = 0; t < q.num_frames; ++t) {
      frames[t].pelvis = FromSixd(&a.rotations_6d[static_cast<size_t>(t) * 52 * 6]);
      frames[t].root = Vector3d(a.root[3 * t], a.root[3 * t + 1], a.root[3 * t + 2]);
      for (int j = 0; j < 52; ++j) {
        const size_t i = (static_cast<size_t>(t) * 52 + j) * 3;
        frames[t].joints.emplace_back(a.joints[i], a.joints[i + 1], a.joints[i + 2]);
      }
    }
    out.push_back(std::move(frames));
  }
  return out;
}

// What a naive reader of the estimator output gets: per actor the frames it
// was detected in, pelvis and joints in camera axes (smplh52 rows of the
// SMPL-X joints), outliers, swaps and twists included.
std::vector<std::vector<Frame>> NoisyFrames(const synth::SynthObservation& obs, int actors) {
  std::vector<std::vector<Frame>> out(actors);
  for (const synth::SynthDetection& d : obs.detections) {
    if (d.person >= actors) continue;
    Frame f;
    for (int k = 0; k < 9; ++k) f.pelvis(k / 3, k % 3) = d.global_rotations[k];
    f.root = Vector3d(d.transl[0], d.transl[1], d.transl[2]);
    for (int j = 0; j < 52; ++j) {
      const int x = synth::SmplxFromSmplh52(j);
      f.joints.push_back(f.root +
                         Vector3d(d.joints[3 * x], d.joints[3 * x + 1], d.joints[3 * x + 2]));
    }
    out[d.person].push_back(std::move(f));
  }
  return out;
}

// Trains centroids on the cross-subject training part and returns the
// accuracy on the test part. Features are standardised with the training
// statistics.
double NearestCentroidAccuracy(const std::vector<VectorXd>& x, const std::vector<int>& label,
                               const std::vector<bool>& train, int classes) {
  const int d = static_cast<int>(x[0].size());
  VectorXd mu = VectorXd::Zero(d), var = VectorXd::Zero(d);
  int n = 0;
  for (size_t i = 0; i < x.size(); ++i)
    if (train[i]) mu += x[i], ++n;
  mu /= n;
  for (size_t i = 0; i < x.size(); ++i)
    if (train[i]) var += (x[i] - mu).cwiseAbs2();
  const VectorXd sd = (var / n).cwiseSqrt().cwiseMax(1e-6);
  std::vector<VectorXd> centroid(classes, VectorXd::Zero(d));
  std::vector<int> count(classes, 0);
  for (size_t i = 0; i < x.size(); ++i)
    if (train[i]) {
      centroid[label[i]] += (x[i] - mu).cwiseQuotient(sd);
      ++count[label[i]];
    }
  for (int c = 0; c < classes; ++c) centroid[c] /= std::max(1, count[c]);
  int right = 0, total = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (train[i]) continue;
    const VectorXd z = (x[i] - mu).cwiseQuotient(sd);
    int best = 0;
    for (int c = 1; c < classes; ++c)
      if ((z - centroid[c]).squaredNorm() < (z - centroid[best]).squaredNorm()) best = c;
    right += best == label[i];
    ++total;
  }
  return static_cast<double>(right) / std::max(1, total);
}

TEST(SynthSeparabilityTest, CleanClassesSeparateAndNoisyOnesNotPerfectly) {
  for (int seed : {0, 1}) {
    synth::SynthOptions options;  // The default 20 x 12 corpus.
    options.corpus.seed = seed;
    const auto classes = synth::MakeSynthClasses(options.corpus.classes);
    const auto plans = synth::PlanSynthCorpus(options, classes);
    std::vector<VectorXd> clean(plans.size()), noisy(plans.size());
    std::vector<int> label(plans.size());
    std::vector<bool> train(plans.size());
    for (size_t i = 0; i < plans.size(); ++i) {
      const synth::SynthSequence s = synth::MakeSynthSequence(options, classes, plans[i]);
      clean[i] = SequenceFeatures(CleanFrames(s.truth), options.corpus.fps);
      noisy[i] = SequenceFeatures(
          NoisyFrames(s.observation, static_cast<int>(s.truth.actors.size())), options.corpus.fps);
      label[i] = plans[i].label;
      train[i] = s.truth.splits.at("cross_subject") == 0;
    }
    int test_count = 0;
    for (bool t : train) test_count += !t;
    ASSERT_GT(test_count, 40);
    const double clean_accuracy =
        NearestCentroidAccuracy(clean, label, train, options.corpus.classes);
    const double noisy_accuracy =
        NearestCentroidAccuracy(noisy, label, train, options.corpus.classes);
    std::printf("seed %d, nearest centroid, cross-subject: clean %.3f, noisy %.3f (%d test)\n",
                seed, clean_accuracy, noisy_accuracy, test_count);
    EXPECT_GE(clean_accuracy, 0.90) << "seed " << seed;
    EXPECT_LT(noisy_accuracy, 1.0) << "seed " << seed;
  }
}

}  // namespace
}  // namespace dsag::prep
