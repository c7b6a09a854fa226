#include "prep/compare.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "formats/dataset.h"
#include "synth/corpus.h"
#include "tests/support/test_files.h"

namespace dsag::prep {
namespace {

core::Dataset Truth() {
  synth::SynthOptions o;
  o.corpus.classes = 20;
  o.corpus.per_class = 1;
  o.corpus.max_frames = 60;
  core::Dataset d = synth::MakeSynthTruth(o);
  d.provenance.source = "synth";
  return d;
}

// Moves every actor of every sequence by x -> R x + t.
void Move(core::Dataset* d, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  for (auto& s : d->sequences)
    for (auto& a : s.actors) {
      for (std::vector<float>* v : {&a.joints, &a.root})
        for (size_t i = 0; i + 2 < v->size(); i += 3) {
          const Eigen::Vector3d x((*v)[i], (*v)[i + 1], (*v)[i + 2]);
          const Eigen::Vector3d y = R * x + t;
          for (int k = 0; k < 3; ++k) (*v)[i + k] = static_cast<float>(y[k]);
        }
    }
}

int TwoActorSequences(const core::Dataset& d) {
  int n = 0;
  for (const auto& s : d.sequences) n += s.actors.size() == 2;
  return n;
}

class CompareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    truth_ = Truth();
    reference_ = dir_.File("truth.h5");
    formats::WriteDataset(reference_, truth_);
  }
  testing::TempDir dir_;
  core::Dataset truth_;
  std::string reference_;
};

TEST_F(CompareTest, TheTruthAgainstItselfHasNoError) {
  const CompareReport r = CompareDatasets(reference_, reference_);
  EXPECT_EQ(r.matched, 20);
  EXPECT_EQ(r.missing, 0);
  EXPECT_EQ(r.extra, 0);
  EXPECT_NEAR(r.errors.mpjpe_mm, 0.0, 1e-3);
  EXPECT_NEAR(r.errors.hand_mpjpe_mm, 0.0, 1e-3);
  EXPECT_NEAR(r.errors.accel_error_mm, 0.0, 1e-3);
  EXPECT_NEAR(r.errors.axis_error_deg, 0.0, 1e-3);
  EXPECT_DOUBLE_EQ(r.actor_assignment_accuracy, 1.0);
  EXPECT_EQ(r.two_actor_sequences, TwoActorSequences(truth_));
  EXPECT_DOUBLE_EQ(r.actor_order_accuracy, 1.0);
}

TEST_F(CompareTest, RigidAlignmentUndoesAnotherFrameOfAxes) {
  core::Dataset moved = truth_;
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(2.0, Eigen::Vector3d(0.3, 1, -0.2).normalized())).toRotationMatrix();
  Move(&moved, R, Eigen::Vector3d(1.0, -2.0, 4.0));
  const std::string candidate = dir_.File("moved.h5");
  formats::WriteDataset(candidate, moved);
  const CompareReport r = CompareDatasets(reference_, candidate);
  EXPECT_NEAR(r.errors.mpjpe_mm, 0.0, 0.05);
  EXPECT_DOUBLE_EQ(r.actor_assignment_accuracy, 1.0);
  for (const auto& s : r.sequences) EXPECT_LT(s.alignment_rms_mm, 0.05) << s.name;
  CompareOptions none;
  none.align = "none";
  const CompareReport raw = CompareDatasets(reference_, candidate, none);
  EXPECT_GT(raw.errors.mpjpe_mm, 50.0);  // Root alignment alone cannot undo a rotation.
}

TEST_F(CompareTest, SwappedActorsAreFoundAndCountedAsOrderErrors) {
  core::Dataset swapped = truth_;
  for (auto& s : swapped.sequences)
    if (s.actors.size() == 2) std::swap(s.actors[0], s.actors[1]);
  const std::string candidate = dir_.File("swapped.h5");
  formats::WriteDataset(candidate, swapped);
  const CompareReport r = CompareDatasets(reference_, candidate);
  ASSERT_GT(r.two_actor_sequences, 0);
  EXPECT_DOUBLE_EQ(r.actor_order_accuracy, 0.0);
  EXPECT_DOUBLE_EQ(r.actor_assignment_accuracy, 1.0);  // Consistent tracks, other order.
  EXPECT_NEAR(r.errors.mpjpe_mm, 0.0, 0.05);
}

TEST_F(CompareTest, AWrongPersonIsAnAssignmentError) {
  // In one single-actor sequence, the actor is replaced from frame 20 on by
  // a person 2 m away (a bystander tracked instead).
  core::Dataset wrong = truth_;
  core::Sequence* s = nullptr;
  for (auto& q : wrong.sequences)
    if (q.actors.size() == 1) s = &q;
  ASSERT_NE(s, nullptr);
  const int J = wrong.skeleton.num_joints();
  for (int t = 20; t < s->num_frames; ++t) {
    s->actors[0].root[3 * t + 2] += 2.0f;
    for (int j = 0; j < J; ++j) s->actors[0].joints[(t * J + j) * 3 + 2] += 2.0f;
  }
  const std::string candidate = dir_.File("wrong.h5");
  formats::WriteDataset(candidate, wrong);
  CompareOptions none;
  none.align = "none";
  const CompareReport r = CompareDatasets(reference_, candidate, none);
  int64_t total = 0;
  for (const auto& q : truth_.sequences)
    total += q.num_frames * static_cast<int64_t>(q.actors.size());
  EXPECT_EQ(r.actor_frames, total);
  EXPECT_EQ(r.actor_frames - r.assigned_frames, s->num_frames - 20);
}

TEST_F(CompareTest, AWrongPersonMovingOtherwiseIsFoundAfterRigidAlignment) {
  // A whole single-actor track replaced by another performance two metres
  // further back: the rigid fit absorbs the offset, the pose does not match.
  core::Dataset wrong = truth_;
  std::vector<core::Sequence*> single;
  for (auto& q : wrong.sequences)
    if (q.actors.size() == 1) single.push_back(&q);
  ASSERT_GE(single.size(), 2u);
  core::Sequence* s = single[0];
  const core::Sequence* other = single[1];
  const int J = wrong.skeleton.num_joints();
  const int T = std::min(s->num_frames, other->num_frames);
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < J; ++j)
      for (int k = 0; k < 3; ++k)
        s->actors[0].joints[(t * J + j) * 3 + k] =
            other->actors[0].joints[(t * J + j) * 3 + k] + (k == 2 ? 2.0f : 0.0f);
  const std::string candidate = dir_.File("other_person.h5");
  formats::WriteDataset(candidate, wrong);
  const CompareReport r = CompareDatasets(reference_, candidate);
  int64_t wrong_frames = 0;
  for (const auto& q : r.sequences)
    if (q.name == s->name) wrong_frames = q.actor_frames - q.assigned_frames;
  // Frames where both stand near the rest pose can pass; most do not.
  EXPECT_GE(wrong_frames, T / 2);
}

TEST_F(CompareTest, TrimmedCandidateIsAlignedByItsStartFrame) {
  core::Dataset trimmed = truth_;
  trimmed.sequences.resize(3);
  const int J = trimmed.skeleton.num_joints();
  for (auto& s : trimmed.sequences) {
    const int skip = 5;
    for (auto& a : s.actors) {
      a.rotations_6d.erase(a.rotations_6d.begin(), a.rotations_6d.begin() + skip * J * 6);
      a.joints.erase(a.joints.begin(), a.joints.begin() + skip * J * 3);
      a.root.erase(a.root.begin(), a.root.begin() + skip * 3);
      a.valid.erase(a.valid.begin(), a.valid.begin() + skip);
    }
    s.num_frames -= skip;
    s.columns["filter_start_frame"] = skip;
  }
  const std::string candidate = dir_.File("trimmed.h5");
  formats::WriteDataset(candidate, trimmed);
  const CompareReport r = CompareDatasets(reference_, candidate);
  EXPECT_EQ(r.matched, 3);
  EXPECT_EQ(r.missing, 17);
  EXPECT_NEAR(r.errors.mpjpe_mm, 0.0, 0.05);
  for (const auto& s : r.sequences) EXPECT_EQ(s.offset, 5);
}

TEST_F(CompareTest, DifferentSkeletonsAreRefused) {
  core::Dataset other = truth_;
  other.skeleton = core::MakeSkeleton(core::Topology::kSmpl24);
  const int J = other.skeleton.num_joints();
  for (auto& s : other.sequences)
    for (auto& a : s.actors) {
      a.rotations_6d.assign(static_cast<size_t>(s.num_frames) * J * 6, 0.0f);
      for (int64_t i = 0; i < s.num_frames * J; ++i) {
        a.rotations_6d[i * 6 + 0] = 1.0f;
        a.rotations_6d[i * 6 + 3] = 1.0f;
      }
      a.joints.assign(static_cast<size_t>(s.num_frames) * J * 3, 0.0f);
      a.rest_offsets.assign(J * 3, 0.0f);
    }
  const std::string candidate = dir_.File("smpl.h5");
  formats::WriteDataset(candidate, other);
  EXPECT_THROW(CompareDatasets(reference_, candidate), core::InputError);
}

}  // namespace
}  // namespace dsag::prep
