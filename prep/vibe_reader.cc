#include "prep/vibe_reader.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/skeleton.h"
#include "formats/pickle_reader.h"

namespace dsag::prep {
namespace {

using core::InputError;
using formats::DType;
using formats::NpyArray;
using formats::UnpickledRef;

constexpr int kSpinRows = 49;
constexpr int kJoints = 52;

// A problem of one track: reason + text.
struct TrackError {
  std::string reason;
  std::string detail;
};

// The limb bones as (SPIN parent row, SPIN child row, smplh52 child joint):
// right upper arm, forearm, left upper arm, forearm, right thigh, shin, left
// thigh, shin.
struct Limb {
  int parent_row, child_row, smplh52_child;
};
constexpr Limb kLimbs[8] = {{2, 3, 19}, {3, 4, 21},  {5, 6, 18},  {6, 7, 20},
                            {9, 10, 5}, {10, 11, 8}, {12, 13, 4}, {13, 14, 7}};

double TemplateLimbSum() {
  static const double kSum = [] {
    const std::vector<double> off =
        core::RestOffsets(core::MakeSkeleton(core::Topology::kSmplh52), core::kDefaultHeightM);
    double s = 0;
    for (const Limb& l : kLimbs)
      s += Eigen::Vector3d(off[3 * l.smplh52_child], off[3 * l.smplh52_child + 1],
                           off[3 * l.smplh52_child + 2])
               .norm();
    return s;
  }();
  return kSum;
}

// One array of a track, checked; `rows` is N (the first dimension), -1 when
// not known yet.
const NpyArray& TrackArray(const UnpickledRef& track, const std::string& key,
                           std::vector<int64_t> shape, const std::string& where) {
  if (!track.Has(key)) {
    throw TrackError{"missing_key", where + ": missing key '" + key +
                                        "' (expected an array of "
                                        "shape " +
                                        formats::ShapeRepr(shape) + ")"};
  }
  const UnpickledRef ref = track.Key(key);
  if (ref.kind() != formats::UnpickledValue::Kind::kArray) {
    throw TrackError{"bad_shape", where + "['" + key + "']: expected an ndarray of shape " +
                                      formats::ShapeRepr(shape) + ", found " +
                                      ref.value().Describe()};
  }
  const NpyArray& a = ref.Array();
  bool ok = a.shape.size() == shape.size() && formats::IsNumericDType(a.dtype);
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape[i] == shape[i];
  if (!ok) {
    throw TrackError{"bad_shape", where + "['" + key + "']: expected a numeric array of shape " +
                                      formats::ShapeRepr(shape) + " (N = any), found " +
                                      ref.value().Describe()};
  }
  return a;
}

void CheckFinite(const std::vector<double>& v, const std::string& where, const std::string& key,
                 const char* reason) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      throw TrackError{reason, where + "['" + key + "']: expected finite values, found " +
                                   std::to_string(v[i]) + " at flat index " + std::to_string(i)};
    }
  }
}

std::vector<Detection> ReadTrack(const UnpickledRef& track, int64_t id, const std::string& path,
                                 const VibeReadOptions& options) {
  const std::string where = path + ": track " + std::to_string(id);
  const NpyArray& pose_a = TrackArray(track, "pose", {-1, 72}, where);
  const int64_t n = pose_a.shape[0];
  struct Want {
    const char* key;
    std::vector<int64_t> shape;
  };
  // Check every shape (and N) before converting anything.
  for (const Want& w : {Want{"betas", {n, 10}}, Want{"joints3d", {n, kSpinRows, 3}},
                        Want{"orig_cam", {n, 4}}, Want{"bboxes", {n, 4}}, Want{"frame_ids", {n}}}) {
    const NpyArray& a = TrackArray(track, w.key, std::vector<int64_t>(w.shape.size(), -1), where);
    for (size_t i = 0; i < w.shape.size(); ++i) {
      if (a.shape[i] != w.shape[i]) {
        throw TrackError{"bad_shape",
                         where + "['" + w.key + "']: expected shape " +
                             formats::ShapeRepr(w.shape) +
                             (i == 0 ? " (N = " + std::to_string(n) + " rows, as in 'pose')" : "") +
                             ", found " + formats::ShapeRepr(a.shape)};
      }
    }
  }
  const std::vector<double> pose = pose_a.ToDouble();
  const std::vector<double> betas = track.Key("betas").Array().ToDouble();
  const std::vector<double> joints3d = track.Key("joints3d").Array().ToDouble();
  const std::vector<double> cam = track.Key("orig_cam").Array().ToDouble();  // C order.
  const std::vector<double> boxes = track.Key("bboxes").Array().ToDouble();
  const NpyArray& frames_a = track.Key("frame_ids").Array();
  if (frames_a.dtype != DType::kInt64 && frames_a.dtype != DType::kInt32 &&
      frames_a.dtype != DType::kUInt8) {
    throw TrackError{"bad_shape", where + "['frame_ids']: expected integers, found " +
                                      track.Key("frame_ids").value().Describe()};
  }
  const std::vector<int64_t> frames = frames_a.ToInt64();
  CheckFinite(pose, where, "pose", "bad_rotation");
  CheckFinite(betas, where, "betas", "bad_value");
  CheckFinite(joints3d, where, "joints3d", "bad_value");
  CheckFinite(cam, where, "orig_cam", "bad_value");
  CheckFinite(boxes, where, "bboxes", "bad_value");
  std::set<int64_t> seen;
  for (int64_t i = 0; i < n; ++i) {
    if (frames[i] < 0 || frames[i] > options.max_frame_index) {
      throw TrackError{"bad_value", where + "['frame_ids'][" + std::to_string(i) +
                                        "]: expected a frame id in [0, " +
                                        std::to_string(options.max_frame_index) + "], found " +
                                        std::to_string(frames[i])};
    }
    if (!seen.insert(frames[i]).second) {
      throw TrackError{"duplicate_frame", where + "['frame_ids']: frame " +
                                              std::to_string(frames[i]) +
                                              " appears more than once in the track"};
    }
    if (!(cam[4 * i] > 0)) {
      throw TrackError{"bad_value", where + "['orig_cam'][" + std::to_string(i) +
                                        "]: expected a positive scale sx, found " +
                                        std::to_string(cam[4 * i])};
    }
  }

  const double W = options.camera.image_width, F = options.camera.focal_px;
  std::vector<Detection> out(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    Detection& d = out[i];
    d.frame = static_cast<int>(frames[i]);
    d.source = path;
    d.source_track = static_cast<int>(id);
    d.has_fingers = false;
    d.rotations.assign(kJoints * 9, 0.0);
    for (int j = 0; j < kJoints; ++j) {
      double* R = &d.rotations[9 * j];
      if (j < 22) {
        core::AngleAxisToRotationMatrix(&pose[72 * i + 3 * j], R);
      } else {
        R[0] = R[4] = R[8] = 1.0;  // Fingers at rest.
      }
    }
    const double* spin = &joints3d[i * kSpinRows * 3];
    const double* pelvis = spin + 3 * options.pelvis_row;
    const double sx = cam[4 * i], tx = cam[4 * i + 2], ty = cam[4 * i + 3];
    d.root = {pelvis[0] + tx, pelvis[1] + ty, 2.0 * F / (sx * W)};
    for (int k = 0; k < 4; ++k) d.box[k] = boxes[4 * i + k];
    for (int k = 0; k < 10; ++k) d.betas[k] = betas[10 * i + k];
    d.height_m = HeightFromSpinJoints(spin);
  }
  return out;
}

}  // namespace

std::string VibeReadOptions::Check() const {
  const std::string camera_problem = camera.Check();
  if (!camera_problem.empty()) return camera_problem;
  if (pelvis_row < 0 || pelvis_row >= kSpinRows) return "vibe.pelvis_row must be in [0, 48]";
  if (max_frame_index < 0) return "vibe.max_frame_index must be >= 0";
  return "";
}

double HeightFromSpinJoints(const double* spin) {
  double sum = 0;
  for (const Limb& l : kLimbs) {
    const Eigen::Vector3d a(spin[3 * l.parent_row], spin[3 * l.parent_row + 1],
                            spin[3 * l.parent_row + 2]);
    const Eigen::Vector3d b(spin[3 * l.child_row], spin[3 * l.child_row + 1],
                            spin[3 * l.child_row + 2]);
    const double len = (b - a).norm();
    if (!std::isfinite(len)) return std::numeric_limits<double>::quiet_NaN();
    sum += len;
  }
  return core::kDefaultHeightM * sum / TemplateLimbSum();
}

VideoObservations ReadVibeVideo(const std::string& pkl_path, const std::string& video_name,
                                const VibeReadOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("vibe reader: " + problem);
  VideoObservations out;
  out.video = video_name;
  out.source = pkl_path;
  out.files = 1;
  const UnpickledRef root(formats::ReadJoblib(pkl_path), pkl_path);
  if (root.kind() != formats::UnpickledValue::Kind::kDict) {
    throw InputError(
        pkl_path, "",
        "expected VIBE's dict {track id: dict of arrays}, found " + root.value().Describe());
  }
  const std::vector<int64_t> ids = root.IntKeys();  // InputError unless all keys are ints.
  for (int64_t id : ids) {
    const UnpickledRef track = root.Key(id);
    if (track.kind() != formats::UnpickledValue::Kind::kDict) {
      throw InputError(pkl_path, "[" + std::to_string(id) + "]",
                       "expected a track dict of arrays, found " + track.value().Describe());
    }
  }
  for (int64_t id : ids) {
    if (id < std::numeric_limits<int>::min() || id > std::numeric_limits<int>::max()) {
      out.problems.push_back(
          {"track " + std::to_string(id), "bad_value",
           pkl_path + ": track id " + std::to_string(id) + " does not fit a 32-bit int"});
      continue;
    }
    try {
      std::vector<Detection> dets = ReadTrack(root.Key(id), id, pkl_path, options);
      for (Detection& d : dets) out.detections.push_back(std::move(d));
    } catch (const TrackError& e) {
      out.problems.push_back({"track " + std::to_string(id), e.reason, e.detail});
    } catch (const InputError& e) {
      out.problems.push_back({"track " + std::to_string(id), "bad_value", e.what()});
    }
  }
  std::stable_sort(out.detections.begin(), out.detections.end(),
                   [](const Detection& a, const Detection& b) {
                     if (a.frame != b.frame) return a.frame < b.frame;
                     return a.source_track < b.source_track;
                   });
  for (const Detection& d : out.detections) out.num_frames = std::max(out.num_frames, d.frame + 1);
  return out;
}

}  // namespace dsag::prep
