// formats::MotionSet: every accepted form of a labelled set, written by NumPy
// itself (np.save, np.savez_compressed, float64, Fortran order) and by our
// writer, and the errors each malformed form gets.
#include "formats/motion_set.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/error.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "tests/support/test_files.h"

namespace dsag::formats {
namespace {

using dsag::testing::TempDir;

std::string Python() {
  const char* env = std::getenv("DSAG_PYTHON");
  return env && *env ? env : "/usr/bin/python3";
}

bool PythonHasNumpy() {
  return std::system(("'" + Python() + "' -c 'import numpy' >/dev/null 2>&1").c_str()) == 0;
}

void RunPython(const TempDir& dir, const std::string& code) {
  const std::string script = dir.File("write.py");
  std::ofstream(script) << "import numpy as np, os\nos.chdir('" << dir.path() << "')\n" << code;
  ASSERT_EQ(std::system(("'" + Python() + "' '" + script + "'").c_str()), 0) << code;
}

std::string ErrorOf(const MotionSpec& spec) {
  try {
    MotionSet::Open(spec);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MotionSetTest, ReadsEveryNumpyFormAsNumpyWritesIt) {
  if (!PythonHasNumpy()) GTEST_SKIP() << "no numpy";
  TempDir dir;
  RunPython(dir,
            "j = np.arange(2*5*52*3, dtype=np.float64).reshape(2, 5, 52, 3) * 1e-3\n"
            "np.save('j4.npy', j)\n"
            "np.save('j3.npy', np.asfortranarray(j.reshape(2, 5, 156).astype(np.float32)))\n"
            "np.save('j5.npy', np.stack([j, -j], axis=2))\n"
            "np.save('y.npy', np.array([1, 0]))\n"
            "np.save('len.npy', np.array([5, 3], dtype=np.int32))\n"
            "np.savez_compressed('set.npz', joints=j, labels=np.array([1, 0]), lengths=np.array([5, 3]))\n");
  MotionSpec s;
  s.path = dir.File("j4.npy");
  s.labels = dir.File("y.npy");
  const MotionSet a = MotionSet::Open(s);
  EXPECT_FALSE(a.is_dataset());
  EXPECT_EQ(a.size(), 2);
  EXPECT_EQ(a.max_frames(), 5);
  EXPECT_EQ(a.actors(), 1);
  EXPECT_EQ(a.num_joints(), 52);
  EXPECT_EQ(a.skeleton().Id(), "smplh52");
  EXPECT_EQ(a.label(0), 1);
  EXPECT_EQ(a.num_label_values(), 2);
  EXPECT_FALSE(a.has_class_table());
  std::vector<float> buf;
  const core::JointsView v = a.Joints(1, &buf);
  EXPECT_EQ(v.frames, 5);
  EXPECT_FLOAT_EQ(v.data[0], 0.780f);  // element [1,0,0,0] = 780e-3
  s.path = dir.File("j3.npy");  // Fortran order, float32, (N, T, J*3)
  const MotionSet b = MotionSet::Open(s);
  EXPECT_FLOAT_EQ(b.Joints(1, &buf).data[1], 0.781f);
  EXPECT_EQ(a.ContentChecksum(), b.ContentChecksum());  // same values, same float32 content
  s.path = dir.File("j5.npy");
  const MotionSet c = MotionSet::Open(s);
  EXPECT_EQ(c.actors(), 2);
  EXPECT_FLOAT_EQ(c.Joints(1, &buf).data[52 * 3], -0.780f);  // actor 2 of frame 0
  s.path = dir.File("j4.npy");
  s.lengths = dir.File("len.npy");
  EXPECT_EQ(MotionSet::Open(s).frames(1), 3);
  MotionSpec z;
  z.path = dir.File("set.npz");
  const MotionSet d = MotionSet::Open(z);
  EXPECT_EQ(d.frames(1), 3);
  EXPECT_EQ(d.label(0), 1);
  EXPECT_EQ(DetectMotionFile(z.path), MotionFileKind::kNpz);
}

TEST(MotionSetTest, MalformedFormsNameTheFileAndField) {
  TempDir dir;
  const std::vector<float> j(3 * 4 * 24 * 3, 0.1f);
  WriteNpy(dir.File("j.npy"), NpyArray::FromFloat({3, 4, 24, 3}, j));
  WriteNpy(dir.File("y2.npy"), NpyArray::FromInt64({2}, {0, 1}));
  WriteNpy(dir.File("yneg.npy"), NpyArray::FromInt64({3}, {0, -1, 1}));
  WriteNpy(dir.File("yf.npy"), NpyArray::FromFloat({3}, {0, 1, 2}));
  WriteNpy(dir.File("y.npy"), NpyArray::FromInt64({3}, {0, 1, 2}));
  WriteNpy(dir.File("len9.npy"), NpyArray::FromInt64({3}, {4, 9, 1}));
  WriteNpy(dir.File("bad_shape.npy"), NpyArray::FromFloat({3, 4, 5}, std::vector<float>(60, 0.f)));
  std::vector<float> nan = j;
  nan[100] = std::nanf("");
  WriteNpy(dir.File("nan.npy"), NpyArray::FromFloat({3, 4, 24, 3}, nan));
  NpzArchive no_labels;
  no_labels["joints"] = NpyArray::FromFloat({3, 4, 24, 3}, j);
  WriteNpz(dir.File("nolab.npz"), no_labels, false);
  std::ofstream(dir.File("text.npy")) << "hello";

  auto spec = [&](const std::string& p, const std::string& l = "", const std::string& n = "") {
    MotionSpec s;
    s.path = dir.File(p);
    s.labels = l.empty() ? "" : dir.File(l);
    s.lengths = n.empty() ? "" : dir.File(n);
    s.role = "--generated";
    return s;
  };
  EXPECT_NE(ErrorOf(spec("j.npy")).find("give its labels"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("j.npy", "y2.npy")).find("expected shape (3,)"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("j.npy", "yneg.npy")).find("label -1"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("j.npy", "yf.npy")).find("integers"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("j.npy", "y.npy", "len9.npy")).find("length 9, expected 1..4"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("bad_shape.npy", "y.npy")).find("(N, T, J*3)"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("nan.npy", "y.npy")).find("non-finite value in sequence 0"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("nolab.npz")).find("labels"), std::string::npos);
  EXPECT_NE(ErrorOf(spec("text.npy")).find("neither a dataset"), std::string::npos);
  MotionSpec split = spec("j.npy", "y.npy");
  split.split = ParseSplit("xsub:test");
  EXPECT_NE(ErrorOf(split).find("has no splits"), std::string::npos);
  // smpl24 by joint count; an unknown count has no skeleton but still loads.
  const MotionSet ok = MotionSet::Open(spec("j.npy", "y.npy"));
  EXPECT_EQ(ok.skeleton().Id(), "smpl24");
  WriteNpy(dir.File("j7.npy"), NpyArray::FromFloat({3, 4, 7, 3}, std::vector<float>(252, 0.f)));
  const MotionSet odd = MotionSet::Open(spec("j7.npy", "y.npy"));
  EXPECT_FALSE(odd.has_skeleton());
  EXPECT_THROW(odd.skeleton(), core::InputError);
  // Adopting a class table checks every label against it.
  MotionSet adopt = MotionSet::Open(spec("j.npy", "y.npy"));
  EXPECT_THROW(adopt.AdoptClassTable({"a", "b"}, {1, 2}, "the real set"), core::InputError);
  adopt.AdoptClassTable({"a", "b", "c"}, {1, 2, 3}, "the real set");
  EXPECT_EQ(adopt.class_names()[2], "c");
}

TEST(MotionSetTest, ACanonicalFrameAppliesToEveryRead) {
  TempDir dir;
  NpzArchive a;
  std::vector<float> j(2 * 3 * 24 * 3);
  for (size_t k = 0; k < j.size(); ++k) j[k] = static_cast<float>(k);
  a["joints"] = NpyArray::FromFloat({2, 3, 24, 3}, j);
  a["labels"] = NpyArray::FromInt64({2}, {0, 1});
  WriteNpz(dir.File("s.npz"), a, false);
  MotionSpec spec;
  spec.path = dir.File("s.npz");
  MotionSet m = MotionSet::Open(spec);
  std::vector<float> buffer;
  EXPECT_EQ(m.Joints(1, &buffer).data[0], j[3 * 24 * 3]);  // as stored, in the array
  core::Canonical c;
  c.scale = 0.001;
  c.units = "mm";
  c.up = "z";
  ASSERT_TRUE(core::RotationToYUp("z", c.rotation));
  m.SetCanonical(c);
  const core::JointsView v = m.Joints(1, &buffer);
  EXPECT_EQ(v.data, buffer.data());  // a copy, never the array itself
  const float* p = j.data() + 3 * 24 * 3;
  EXPECT_FLOAT_EQ(v.data[0], 0.001f * p[0]);
  EXPECT_FLOAT_EQ(v.data[1], 0.001f * p[2]);   // z becomes y
  EXPECT_FLOAT_EQ(v.data[2], -0.001f * p[1]);  // y becomes -z
  EXPECT_EQ(m.Joints(1, &buffer).data[0], v.data[0]);  // the arrays are untouched
  EXPECT_EQ(m.canonical().up, "z");
}

TEST(MotionSetTest, AnAllZeroActorSlotOfANumPySetIsAnAbsentActor) {
  testing::TempDir dir;
  // Three sequences of 4 frames, 2 actor slots, 24 joints: slot 2 zero in
  // every frame (one actor), both filled, slot 2 zero in one frame only.
  const size_t per_actor = 24 * 3, frame = 2 * per_actor, seq = 4 * frame;
  std::vector<float> j(3 * seq, 0.0f);
  for (size_t s = 0; s < 3; ++s)
    for (size_t t = 0; t < 4; ++t)
      for (size_t k = 0; k < per_actor; ++k) {
        j[s * seq + t * frame + k] = 0.1f * (s + 1) + 0.001f * (t * per_actor + k);
        if (s == 1 || (s == 2 && t != 2)) j[s * seq + t * frame + per_actor + k] = -1.0f - 0.01f * k;
      }
  std::map<std::string, NpyArray> a;
  a["joints"] = NpyArray::FromFloat({3, 4, 2, 24, 3}, j);
  a["labels"] = NpyArray::FromInt64({3}, {0, 1, 0});
  WriteNpz(dir.File("s.npz"), a, false);
  MotionSpec spec;
  spec.path = dir.File("s.npz");
  MotionSet m = MotionSet::Open(spec);
  EXPECT_EQ(m.actors(), 2);
  std::vector<float> buffer;
  const core::JointsView one = m.Joints(0, &buffer);
  ASSERT_EQ(one.actors, 1);
  ASSERT_EQ(one.frames, 4);
  for (size_t t = 0; t < 4; ++t)  // actor 1 of each frame, packed
    for (size_t k = 0; k < per_actor; ++k) ASSERT_EQ(one.data[t * per_actor + k], j[t * frame + k]);
  EXPECT_EQ(m.Joints(1, &buffer).actors, 2);
  EXPECT_EQ(m.Joints(2, &buffer).actors, 2);  // zero in one frame only: present
  // With a canonical frame the dropped slot stays dropped, the kept one scaled.
  core::Canonical c;
  c.scale = 0.01;
  c.units = "cm";
  m.SetCanonical(c);
  const core::JointsView scaled = m.Joints(0, &buffer);
  ASSERT_EQ(scaled.actors, 1);
  EXPECT_FLOAT_EQ(scaled.data[per_actor + 5], 0.01f * j[frame + 5]);
}

TEST(MotionSetTest, DatasetFormKeepsItsTablesAndRefusesArrays) {
  TempDir dir;
  core::Dataset d;
  d.skeleton = core::MakeSkeleton(core::Topology::kSmpl24);
  d.class_names = {"a", "b"};
  d.class_source_ids = {3, 4};
  for (int i = 0; i < 4; ++i) {
    core::Sequence q;
    q.name = "s" + std::to_string(i);
    q.label = i % 2;
    q.num_frames = 3 + i;
    q.splits["cross_subject"] = static_cast<uint8_t>(i / 2);
    core::ActorMotion a;
    a.joints.assign(static_cast<size_t>(q.num_frames) * 24 * 3, 0.01f * i);
    a.root.assign(static_cast<size_t>(q.num_frames) * 3, 0.f);
    a.valid.assign(q.num_frames, 1);
    a.rest_offsets.assign(24 * 3, 0.1f);
    q.actors.push_back(a);
    d.sequences.push_back(q);
  }
  WriteDataset(dir.File("d.h5"), d);
  MotionSpec s;
  s.path = dir.File("d.h5");
  s.split = ParseSplit("xsub:test");
  const MotionSet m = MotionSet::Open(s);
  EXPECT_TRUE(m.is_dataset());
  EXPECT_EQ(m.size(), 2);
  EXPECT_EQ(m.name(0), "s2");
  EXPECT_EQ(m.frames(1), 6);
  EXPECT_EQ(m.class_source_ids()[1], 4);
  EXPECT_EQ(m.Describe(), s.path + " (cross_subject:test)");
  std::vector<float> buf;
  EXPECT_FLOAT_EQ(m.Joints(0, &buf).data[0], 0.02f);
  s.labels = s.path;
  EXPECT_NE(ErrorOf(s).find("carries its labels"), std::string::npos);
}

}  // namespace
}  // namespace dsag::formats
