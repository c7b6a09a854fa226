// VIBE's vibe_output.pkl: tracks, keys, shapes, dtypes and cameras.
#include "synth/vibe_writer.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "core/rotation.h"

namespace dsag::prep {
namespace {

using formats::DType;
using formats::PickleValue;

synth::SynthObservation Observe(synth::SynthMotion motion, int frames, const synth::SynthCorruptionOptions& o) {
  for (const synth::SynthClass& c : synth::MakeSynthClasses(20)) {
    if (c.motion != motion) continue;
    synth::SynthPerformance p;
    p.num_frames = frames;
    const auto actors = synth::PerformSynthClass(c, p);
    synth::SynthCamera cam = synth::MakeSynthCamera(-45.0, 3.2, 1.1, synth::SynthCameraOptions());
    return synth::ObserveSynthSequence(actors, cam, 30.0, o, 60.0, 23);
  }
  throw std::runtime_error("no such class");
}

synth::SynthCorruptionOptions Quiet() {
  synth::SynthCorruptionOptions o;
  o.gap_probability = 0;
  o.spurious_probability = 0;
  o.outlier_rate = 0;
  return o;
}

const formats::NpyArray& ArrayOf(const PickleValue& track, const char* key) {
  const PickleValue* v = track.Find(key);
  if (v == nullptr || v->kind() != PickleValue::Kind::kArray)
    throw std::runtime_error(std::string("no array ") + key);
  return v->array();
}

TEST(VibeWriterTest, TracksHaveVibesKeysInOrderWithTheirShapesAndDtypes) {
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kApproach, 40, Quiet());
  const PickleValue out = synth::VibeOutput(obs, synth::VibeWriterOptions());
  ASSERT_EQ(out.dict_size(), 2u);
  const char* keys[] = {"pred_cam", "orig_cam",           "verts",  "pose",     "betas", "joints3d",
                        "joints2d", "joints2d_img_coord", "bboxes", "frame_ids"};
  for (size_t t = 0; t < out.dict_size(); ++t) {
    EXPECT_EQ(out.dict_key(t).kind(), PickleValue::Kind::kInt);
    EXPECT_EQ(out.dict_key(t).int_value(), static_cast<int64_t>(t) + 1);
    const PickleValue& track = out.dict_value(t);
    ASSERT_EQ(track.dict_size(), 10u);
    for (size_t k = 0; k < 10; ++k) EXPECT_EQ(track.dict_key(k).string_value(), keys[k]);
    EXPECT_EQ(track.Find("joints2d")->kind(), PickleValue::Kind::kNone);
    struct E {
      const char* key;
      DType dtype;
      std::vector<int64_t> shape;
    };
    for (const E& e : std::vector<E>{{"pred_cam", DType::kFloat32, {40, 3}},
                                     {"orig_cam", DType::kFloat64, {40, 4}},
                                     {"verts", DType::kFloat32, {40, 6890, 3}},
                                     {"pose", DType::kFloat32, {40, 72}},
                                     {"betas", DType::kFloat32, {40, 10}},
                                     {"joints3d", DType::kFloat32, {40, 49, 3}},
                                     {"joints2d_img_coord", DType::kFloat32, {40, 49, 2}},
                                     {"bboxes", DType::kFloat64, {40, 4}},
                                     {"frame_ids", DType::kInt64, {40}}}) {
      EXPECT_EQ(ArrayOf(track, e.key).dtype, e.dtype) << e.key;
      EXPECT_EQ(ArrayOf(track, e.key).shape, e.shape) << e.key;
    }
    EXPECT_TRUE(ArrayOf(track, "orig_cam").fortran_order);
    const std::vector<int64_t> frames = ArrayOf(track, "frame_ids").ToInt64();
    for (int i = 0; i < 40; ++i) EXPECT_EQ(frames[i], i);
  }
  synth::VibeWriterOptions small;
  small.write_vertices = false;
  EXPECT_EQ(ArrayOf(synth::VibeOutput(obs, small).dict_value(0), "verts").shape,
            (std::vector<int64_t>{40, 0, 3}));
}

TEST(VibeWriterTest, LongGapsStartNewTracksAndShortTracksAreDropped) {
  synth::SynthCorruptionOptions o = Quiet();
  o.gap_probability = 1.0;
  o.gap_max_count = 1;
  o.gap_min_frames = 12;
  o.gap_max_frames = 12;
  o.spurious_probability = 1.0;
  o.spurious_min_frames = 5;
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kSquat, 120, o);
  int gap_first = -1, spurious_len = 0;
  for (const synth::SynthDefect& d : obs.defects) {
    if (d.kind == "gap") gap_first = d.first_frame;
    if (d.kind == "spurious") spurious_len = d.last_frame - d.first_frame + 1;
  }
  ASSERT_GE(gap_first, 1);
  synth::VibeWriterOptions options;
  options.new_track_after_gap = 10;
  const PickleValue out = synth::VibeOutput(obs, options);
  // The actor's two pieces, each kept only if long enough, plus the bystander if long enough.
  int expected = 0;
  if (gap_first >= options.min_track_frames) ++expected;
  if (120 - (gap_first + 12) >= options.min_track_frames) ++expected;
  if (spurious_len >= options.min_track_frames) ++expected;
  ASSERT_EQ(static_cast<int>(out.dict_size()), expected);
  int64_t previous_first = -1;
  for (size_t t = 0; t < out.dict_size(); ++t) {
    const std::vector<int64_t> frames = ArrayOf(out.dict_value(t), "frame_ids").ToInt64();
    EXPECT_GE(static_cast<int>(frames.size()), options.min_track_frames);
    EXPECT_GE(frames.front(), previous_first);  // Ids in order of first appearance.
    previous_first = frames.front();
    for (size_t i = 1; i < frames.size(); ++i) EXPECT_EQ(frames[i], frames[i - 1] + 1);
  }
  // A gap shorter than new_track_after_gap keeps the id.
  options.new_track_after_gap = 13;
  const PickleValue joined = synth::VibeOutput(obs, options);
  EXPECT_EQ(ArrayOf(joined.dict_value(0), "frame_ids").ToInt64().size(), 108u);
}

TEST(VibeWriterTest, CamerasAndPoseEncodeTheDetection) {
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kWalkForward, 30, Quiet());
  const PickleValue track = synth::VibeOutput(obs, synth::VibeWriterOptions()).dict_value(0);
  const synth::SynthCamera& cam = obs.camera;
  // orig_cam bytes are in Fortran order: column k holds element k of every frame.
  const formats::NpyArray& oc = ArrayOf(track, "orig_cam");
  const std::vector<double> c_order = oc.ToDouble();
  const std::vector<double> pose = [&] {
    const std::vector<float> p = ArrayOf(track, "pose").ToFloat();
    return std::vector<double>(p.begin(), p.end());
  }();
  const std::vector<double> pred = [&] {
    const std::vector<float> p = ArrayOf(track, "pred_cam").ToFloat();
    return std::vector<double>(p.begin(), p.end());
  }();
  const std::vector<double> box = ArrayOf(track, "bboxes").ToDouble();
  for (int i = 0; i < 30; ++i) {
    const synth::SynthDetection& d = obs.detections[i];
    const double sx = c_order[4 * i], sy = c_order[4 * i + 1];
    EXPECT_NEAR(2.0 * cam.focal_px / (sx * cam.image_width), d.transl[2], 1e-9);
    EXPECT_NEAR(sy / sx, static_cast<double>(cam.image_width) / cam.image_height, 1e-12);
    EXPECT_NEAR(c_order[4 * i + 2], d.transl[0], 1e-12);
    // VIBE's convert_crop_cam_to_orig_img applied to pred_cam gives orig_cam back.
    const double cx = box[4 * i], cy = box[4 * i + 1], h = box[4 * i + 2];
    const double hw = 0.5 * cam.image_width, hh = 0.5 * cam.image_height;
    EXPECT_NEAR(pred[3 * i] * h / cam.image_width, sx, 1e-6 * sx);
    EXPECT_NEAR((cx - hw) / hw / sx + pred[3 * i + 1], c_order[4 * i + 2], 1e-5);
    EXPECT_NEAR((cy - hh) / hh / sy + pred[3 * i + 2], c_order[4 * i + 3], 1e-5);
    EXPECT_EQ(box[4 * i + 2], box[4 * i + 3]);  // Square boxes.
    // The SMPL pose is the axis-angle of the body rotations; hands at rest.
    for (int j = 0; j < 22; ++j) {
      Eigen::Matrix3d R;
      for (int k = 0; k < 9; ++k) R(k / 3, k % 3) = d.rotations[9 * j + k];
      const Eigen::Vector3d aa(pose[72 * i + 3 * j], pose[72 * i + 3 * j + 1],
                               pose[72 * i + 3 * j + 2]);
      EXPECT_NEAR((core::AngleAxisToRotationMatrix(aa) - R).norm(), 0.0, 1e-5);
    }
    for (int k = 66; k < 72; ++k) EXPECT_EQ(pose[72 * i + k], 0.0);
  }
}

TEST(VibeWriterTest, SerialisesWithTheChosenJoblibVariant) {
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kFist, 30, Quiet());
  synth::VibeWriterOptions old_variant;
  synth::VibeWriterOptions new_variant;
  new_variant.joblib = formats::JoblibWriteOptions::Joblib12();
  const PickleValue value = synth::VibeOutput(obs, old_variant);
  const std::vector<uint8_t> a = formats::SerializeJoblib(value, old_variant.joblib);
  const std::vector<uint8_t> b = formats::SerializeJoblib(value, new_variant.joblib);
  EXPECT_EQ(a[1], 3);
  EXPECT_EQ(b[1], 4);
  // The verts dominate: 30 x 6890 x 3 floats.
  EXPECT_GT(a.size(), 30u * 6890 * 3 * 4);
}

}  // namespace
}  // namespace dsag::prep
