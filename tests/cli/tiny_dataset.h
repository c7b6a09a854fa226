// A small dataset built from the rest template and FK, for command tests.
#pragma once

#include <Eigen/Geometry>
#include <cmath>

#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/sequence.h"

namespace dsag::testing {

// `per_class` sequences of each of 3 classes; class 2 has two actors. Each
// class bends a different joint at a different frequency.
inline core::Dataset TinyDataset(int per_class = 2, int frames = 24) {
  core::Dataset d;
  d.skeleton = core::MakeSkeleton(core::Topology::kSmplh52);
  d.class_names = {"wave left arm", "bend right knee", "shake hands"};
  d.class_source_ids = {1, 2, 58};
  d.provenance.source = "synth";
  const int J = d.skeleton.num_joints();
  const auto off_d = core::RestOffsets(d.skeleton);
  const std::vector<float> offsets(off_d.begin(), off_d.end());
  const int joint_of_class[3] = {16, 5, 17};
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < per_class; ++k) {
      core::Sequence q;
      char name[64];
      std::snprintf(name, sizeof(name), "S%03dC001P%03dR001A%03d", 1 + k, 1 + k,
                    d.class_source_ids[c]);
      q.name = name;
      q.label = c;
      q.num_frames = frames + k;
      q.setup = 1 + k, q.camera = 1, q.performer = 1 + k, q.replication = 1;
      q.splits["xsub"] = k % 2;
      q.columns["filter_facing_deg"] = 10.0 * k;
      for (int p = 0; p < (c == 2 ? 2 : 1); ++p) {
        core::ActorMotion a;
        std::vector<float> sixd(static_cast<size_t>(q.num_frames) * J * 6), root(q.num_frames * 3);
        for (int t = 0; t < q.num_frames; ++t) {
          for (int j = 0; j < J; ++j) {
            Eigen::Vector3d aa = Eigen::Vector3d::Zero();
            if (j == joint_of_class[c]) aa.z() = 0.8 * std::sin(0.3 * (c + 1) * t + k);
            const auto s6 = core::RotationMatrixToSixd(core::AngleAxisToRotationMatrix(aa));
            for (int i = 0; i < 6; ++i) sixd[(static_cast<size_t>(t) * J + j) * 6 + i] = s6[i];
          }
          root[3 * t] = p * 0.8f;
          root[3 * t + 1] = 0.95f;
          root[3 * t + 2] = 0.01f * t;
        }
        a.joints.resize(static_cast<size_t>(q.num_frames) * J * 3);
        core::ForwardKinematicsSixd(d.skeleton.parents, q.num_frames, sixd.data(), offsets.data(),
                                    root.data(), a.joints.data());
        a.rotations_6d = std::move(sixd);
        a.root = std::move(root);
        a.valid.assign(q.num_frames, 1);
        a.rest_offsets = offsets;
        q.actors.push_back(std::move(a));
      }
      d.sequences.push_back(std::move(q));
    }
  d.rejects.push_back({"S009C001P009R001A001", "too_short", "12 frames < 20"});
  return d;
}

}  // namespace dsag::testing
