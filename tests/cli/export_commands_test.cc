// dsag export as a user runs it, read back by NumPy (Debian's python3-numpy).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/kinematics.h"
#include "core/rotation.h"

#include "formats/dataset.h"
#include "formats/npy.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

class ExportCommandsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    core::Dataset d = TinyDataset(2, 10);  // 6 sequences, class 2 with two actors
    for (auto& q : d.sequences) q.splits = {{"cross_subject", q.splits.at("xsub")}};
    data_ = dir_.File("tiny.h5");
    formats::WriteDataset(data_, d);
    dataset_ = d;
  }
  TempDir dir_;
  std::string data_;
  core::Dataset dataset_;
};

TEST_F(ExportCommandsTest, NpzHoldsTheDatasetAndNumpyLoadsIt) {
  const std::string out = dir_.File("all.npz");
  const auto r = RunDsag({"export", "--in", data_, "--to", "npz", "--out", out, "--json", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["sequences"], 6);
  const auto z = formats::ReadNpz(out);
  ASSERT_EQ(z.at("joints").shape, (std::vector<int64_t>{6, 11, 2, 52, 3}));
  // Sequence 5 (class 2, k = 1: 11 frames, two actors), actor 2, frame 7, joint 16.
  const auto& q = dataset_.sequences[5];
  const std::vector<float> joints = z.at("joints").ToFloat();
  const int64_t at = (((5 * 11 + 7) * 2 + 1) * 52 + 16) * 3;
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(joints[at + c], q.actors[1].joints[(7 * 52 + 16) * 3 + c]);
  // Padding past a length is zero and not valid.
  EXPECT_EQ(z.at("lengths").ToInt64()[0], 10);
  EXPECT_EQ(joints[(((0 * 11 + 10) * 2 + 0) * 52 + 0) * 3], 0.0f);
  EXPECT_EQ(z.at("valid").ToInt64()[(0 * 11 + 10) * 2], 0);
  // The real producer's reader.
  std::string py;
  const int rc = RunShell(
      "'" DSAG_PYTHON "' -c \"import numpy as np; z = np.load('" + out +
          "'); assert z['joints'].dtype == np.float32 and z['joints'].shape == (6, 11, 2, 52, 3); "
          "assert list(z['class_names']) == ['wave left arm', 'bend right knee', 'shake hands']; "
          "assert list(z['labels']) == [0, 0, 1, 1, 2, 2] and z['split_cross_subject'].tolist() == "
          "[0, 1, 0, 1, 0, 1]; assert str(z['topology']) == 'smplh52' and z['joint_parents'][1] == 0; "
          "assert z['valid'][4, :, 1].sum() == 10 and z['valid'][0, :, 1].sum() == 0; "
          "print('ok', z['names'][0])\"",
      &py);
  EXPECT_EQ(rc, 0) << py;
  EXPECT_NE(py.find("ok S001C001P001R001A001"), std::string::npos) << py;

  // A split part, and names.
  const auto test = RunDsag({"export", "--in", data_, "--to", "npz", "--out", dir_.File("t.npz"),
                             "--split", "xsub:test", "--json", "-q"});
  ASSERT_EQ(test.exit_code, 0) << test.err;
  EXPECT_EQ(nlohmann::json::parse(test.out)["sequences"], 3);
  const auto named = RunDsag({"export", "--in", data_, "--to", "npz", "--out", dir_.File("n.npz"),
                              "--names", q.name + ",nope", "-q"});
  EXPECT_EQ(named.exit_code, 1);
  EXPECT_NE(named.err.find("no sequence named nope"), std::string::npos) << named.err;
  EXPECT_FALSE(fs::exists(dir_.File("n.npz")));
}

TEST_F(ExportCommandsTest, HumanMl3dWritesTwentyTwoBodyJointsPerActorAndAnIndex) {
  const std::string out = dir_.File("hml");
  const auto r = RunDsag({"export", "--in", data_, "--to", "humanml3d", "--out", out, "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // 6 sequences, 2 of them with two actors: 8 arrays and the index.
  int npy = 0;
  for (const auto& e : fs::directory_iterator(out)) npy += e.path().extension() == ".npy";
  EXPECT_EQ(npy, 8);
  const auto& q = dataset_.sequences[4];
  const auto a = formats::ReadNpy(out + "/" + q.name + "_actor2.npy");
  ASSERT_EQ(a.shape, (std::vector<int64_t>{q.num_frames, 22, 3}));
  EXPECT_EQ(a.ToFloat()[(3 * 22 + 21) * 3 + 1], q.actors[1].joints[(3 * 52 + 21) * 3 + 1]);
  std::ifstream index(out + "/index.csv");
  std::string header, first;
  std::getline(index, header);
  std::getline(index, first);
  EXPECT_EQ(header, "file,name,actor,label,class_name,source_id,frames,fps");
  EXPECT_EQ(first.rfind(dataset_.sequences[0].name + ".npy," + dataset_.sequences[0].name + ",1,0,wave left arm,1,10,", 0), 0u) << first;
  // Not into a folder that holds something.
  const auto again = RunDsag({"export", "--in", data_, "--to", "humanml3d", "--out", out, "-q"});
  EXPECT_EQ(again.exit_code, 1);
}

// pyskl's annotation pickle, loaded by Python's own pickle (a plain pickle:
// no joblib wrapper), with the field types mmaction2's pipelines expect.
TEST_F(ExportCommandsTest, PysklPickleLoadsWithPythonsPickle) {
  const std::string out = dir_.File("ntu.pkl");
  const auto r = RunDsag({"export", "--in", data_, "--to", "pyskl", "--out", out, "--joints", "ntu25", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto& q = dataset_.sequences[4];  // two actors
  const int head = dataset_.skeleton.Find("head");
  const float* h = q.actors[1].joints.data() + (5 * 52 + head) * 3;
  std::string py;
  const int rc = RunShell(
      "'" DSAG_PYTHON "' -c \"import pickle, numpy as np; d = pickle.load(open('" + out +
          "', 'rb')); s = d['split']; a = d['annotations']; "
          "assert sorted(s) == ['xsub_train', 'xsub_val'] and len(s['xsub_train']) == 3; "
          "assert len(a) == 6 and all(type(x['label']) is int and type(x['total_frames']) is int "
          "and x['keypoint'].dtype == np.float32 for x in a); k = a[4]['keypoint']; "
          "assert k.shape == (2, " + std::to_string(q.num_frames) + ", 25, 3) and a[4]['frame_dir'] == '" +
          q.name + "'; print([round(float(v), 6) for v in k[1, 5, 3]])\"",
      &py);
  ASSERT_EQ(rc, 0) << py;
  // NTU's head (joint 3) is SMPL's head.
  double got[3];
  ASSERT_EQ(std::sscanf(py.c_str(), "[%lf, %lf, %lf]", &got[0], &got[1], &got[2]), 3) << py;
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], h[c], 1e-6);
}

// A BVH read back the way Blender's importer reads it: the hierarchy's
// offsets, the root's position channels plus its offset, each joint's
// rotation composed from its channels in their order (degrees).
struct Bvh {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<Eigen::Vector3d> offsets;
  std::vector<std::vector<std::string>> channels;
  int frames = 0;
  double frame_time = 0;
  std::vector<std::vector<double>> motion;

  static Bvh Parse(const std::string& path) {
    Bvh b;
    std::ifstream in(path);
    std::string word;
    std::vector<int> stack;
    bool end_site = false;
    while (in >> word) {
      if (word == "ROOT" || word == "JOINT") {
        std::string name;
        in >> name;
        b.parents.push_back(stack.empty() ? -1 : stack.back());
        b.names.push_back(name);
        b.offsets.emplace_back();
        b.channels.emplace_back();
      } else if (word == "End") {
        in >> word;  // Site
        end_site = true;
      } else if (word == "{") {
        stack.push_back(end_site ? -2 : static_cast<int>(b.names.size()) - 1);
        end_site = false;
      } else if (word == "}") {
        stack.pop_back();
      } else if (word == "OFFSET") {
        Eigen::Vector3d o;
        in >> o.x() >> o.y() >> o.z();
        if (stack.back() >= 0) b.offsets[stack.back()] = o;
      } else if (word == "CHANNELS") {
        int n = 0;
        in >> n;
        for (int k = 0; k < n; ++k) {
          in >> word;
          b.channels[stack.back()].push_back(word);
        }
      } else if (word == "Frames:") {
        in >> b.frames;
      } else if (word == "Time:") {
        in >> b.frame_time;
        int values = 0;
        for (const auto& c : b.channels) values += static_cast<int>(c.size());
        for (int t = 0; t < b.frames; ++t) {
          b.motion.emplace_back(values);
          for (double& v : b.motion.back()) in >> v;
        }
      }
    }
    return b;
  }

  // Joint positions of frame t, in the order of `names`.
  std::vector<Eigen::Vector3d> Positions(int t) const {
    std::vector<Eigen::Vector3d> x(names.size());
    std::vector<Eigen::Matrix3d> g(names.size());
    size_t at = 0;
    for (size_t j = 0; j < names.size(); ++j) {
      Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
      Eigen::Vector3d translation = Eigen::Vector3d::Zero();
      for (const std::string& c : channels[j]) {
        const double v = motion[t][at++];
        const double r = v / 57.29577951308232;
        if (c == "Xposition") translation.x() = v;
        if (c == "Yposition") translation.y() = v;
        if (c == "Zposition") translation.z() = v;
        if (c == "Xrotation") local = local * Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()).matrix();
        if (c == "Yrotation") local = local * Eigen::AngleAxisd(r, Eigen::Vector3d::UnitY()).matrix();
        if (c == "Zrotation") local = local * Eigen::AngleAxisd(r, Eigen::Vector3d::UnitZ()).matrix();
      }
      if (parents[j] < 0) {
        g[j] = local;
        x[j] = translation + offsets[j];
      } else {
        g[j] = g[parents[j]] * local;
        x[j] = x[parents[j]] + g[parents[j]] * offsets[j];
      }
    }
    return x;
  }
};

TEST_F(ExportCommandsTest, BvhParsesBackToTheDatasetsJoints) {
  const std::string out = dir_.File("bvh");
  const auto r = RunDsag({"export", "--in", data_, "--to", "bvh", "--out", out, "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (int i : {0, 3, 4}) {
    const auto& q = dataset_.sequences[i];
    for (size_t p = 0; p < q.actors.size(); ++p) {
      const Bvh b = Bvh::Parse(out + "/" + q.name + (p == 0 ? "" : "_actor2") + ".bvh");
      ASSERT_EQ(b.names.size(), 52u);
      ASSERT_EQ(b.frames, q.num_frames);
      EXPECT_NEAR(b.frame_time, 1.0 / 30, 1e-8);
      double worst = 0;
      for (int t = 0; t < q.num_frames; ++t) {
        const auto x = b.Positions(t);
        for (size_t k = 0; k < x.size(); ++k) {
          const int j = dataset_.skeleton.Find(b.names[k]);
          ASSERT_GE(j, 0) << b.names[k];
          const float* want = q.actors[p].joints.data() + (static_cast<size_t>(t) * 52 + j) * 3;
          worst = std::max(worst, (x[k] - Eigen::Vector3d(want[0], want[1], want[2])).norm());
        }
      }
      EXPECT_LT(worst, 1e-4) << q.name << " actor " << p + 1;  // 0.1 mm
    }
  }
  // Every joint turning about every axis, near gimbal lock too: the ZXY
  // angles still give the joints back.
  core::Dataset wild = dataset_;
  core::Sequence& q = wild.sequences[0];
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.1, 3.1);
  auto& a = q.actors[0];
  for (int t = 0; t < q.num_frames; ++t)
    for (int j = 0; j < 52; ++j) {
      Eigen::Matrix3d R = (Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitZ()) *
                           Eigen::AngleAxisd(t == 3 ? 1.5707963 : u(rng), Eigen::Vector3d::UnitX()) *
                           Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitY()))
                              .matrix();
      const core::Sixd d = core::RotationMatrixToSixd(R);
      for (int k = 0; k < 6; ++k) a.rotations_6d[(static_cast<size_t>(t) * 52 + j) * 6 + k] = d[k];
    }
  core::ForwardKinematicsSixd(wild.skeleton.parents, q.num_frames, a.rotations_6d.data(),
                              a.rest_offsets.data(), a.root.data(), a.joints.data());
  formats::WriteDataset(dir_.File("wild.h5"), wild);
  ASSERT_EQ(RunDsag({"export", "--in", dir_.File("wild.h5"), "--to", "bvh", "--out", dir_.File("wild"),
                     "--names", q.name, "-q"})
                .exit_code,
            0);
  const Bvh w = Bvh::Parse(dir_.File("wild") + "/" + q.name + ".bvh");
  double worst = 0;
  for (int t = 0; t < q.num_frames; ++t) {
    const auto x = w.Positions(t);
    for (size_t k = 0; k < x.size(); ++k) {
      const float* want = a.joints.data() + (static_cast<size_t>(t) * 52 + wild.skeleton.Find(w.names[k])) * 3;
      worst = std::max(worst, (x[k] - Eigen::Vector3d(want[0], want[1], want[2])).norm());
    }
  }
  EXPECT_LT(worst, 1e-4);

  // A joints-only set is refused, naming what is missing.
  core::Dataset joints_only = dataset_;
  for (auto& q : joints_only.sequences)
    for (auto& a : q.actors) a.rotations_6d.clear();
  formats::WriteDataset(dir_.File("joints.h5"), joints_only);
  const auto refused =
      RunDsag({"export", "--in", dir_.File("joints.h5"), "--to", "bvh", "--out", dir_.File("b2"), "-q"});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("rotations"), std::string::npos) << refused.err;
}

}  // namespace
}  // namespace dsag::testing
