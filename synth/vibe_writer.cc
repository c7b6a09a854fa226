#include "synth/vibe_writer.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"
#include "formats/npy.h"
#include "prep/file_output.h"
#include "synth/landmarks.h"

namespace dsag::synth {
namespace {

using formats::DType;
using formats::NpyArray;
using formats::PickleValue;

constexpr int kSmplVertices = 6890;

struct Track {
  int person = 0;
  std::vector<const SynthDetection*> detections;  // In frame order.
};

// Splits each person's detections into tracks at long gaps.
std::vector<Track> MakeTracks(const SynthObservation& obs, const VibeWriterOptions& options) {
  std::map<int, std::vector<const SynthDetection*>> by_person;
  for (const SynthDetection& d : obs.detections) by_person[d.person].push_back(&d);
  std::vector<Track> tracks;
  for (auto& [person, dets] : by_person) {
    std::stable_sort(
        dets.begin(), dets.end(),
        [](const SynthDetection* a, const SynthDetection* b) { return a->frame < b->frame; });
    Track current{person, {}};
    for (const SynthDetection* d : dets) {
      if (!current.detections.empty() &&
          d->frame - current.detections.back()->frame - 1 >= options.new_track_after_gap) {
        tracks.push_back(std::move(current));
        current = Track{person, {}};
      }
      current.detections.push_back(d);
    }
    if (!current.detections.empty()) tracks.push_back(std::move(current));
  }
  tracks.erase(std::remove_if(tracks.begin(), tracks.end(),
                              [&](const Track& t) {
                                return static_cast<int>(t.detections.size()) <
                                       options.min_track_frames;
                              }),
               tracks.end());
  std::stable_sort(tracks.begin(), tracks.end(), [](const Track& a, const Track& b) {
    if (a.detections.front()->frame != b.detections.front()->frame)
      return a.detections.front()->frame < b.detections.front()->frame;
    return a.person < b.person;
  });
  return tracks;
}

// NumPy's F-order bytes of a row-major (rows, cols) double array.
NpyArray FortranDoubles(int64_t rows, int64_t cols, const std::vector<double>& c_order) {
  std::vector<double> f(c_order.size());
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t c = 0; c < cols; ++c) f[c * rows + r] = c_order[r * cols + c];
  NpyArray a = NpyArray::FromDouble({cols, rows}, f);  // Same bytes, shape fixed below.
  a.shape = {rows, cols};
  a.fortran_order = true;
  return a;
}

PickleValue TrackDict(const SynthObservation& obs, const Track& track,
                      const VibeWriterOptions& options) {
  const SynthCamera& cam = obs.camera;
  const SynthPerson& person = obs.people.at(track.person);
  const int64_t n = static_cast<int64_t>(track.detections.size());
  const double W = cam.image_width, H = cam.image_height, F = cam.focal_px;
  std::vector<float> pred_cam, pose, betas, joints3d, joints2d;
  std::vector<double> orig_cam, bboxes;
  std::vector<int64_t> frames;
  for (const SynthDetection* d : track.detections) {
    const std::vector<float> spin = SpinJoints({d->joints.data(), d->global_rotations.data(),
                                                person.rest_offsets.data(), person.height_m});
    const double Tx = d->transl[0], Ty = d->transl[1], Tz = std::max(d->transl[2], 0.1);
    double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
    for (int j = 0; j < kSpinJoints; ++j) {
      const double p[3] = {spin[3 * j] + Tx, spin[3 * j + 1] + Ty, spin[3 * j + 2] + Tz};
      const auto px = ProjectToImage(cam, p);
      for (int k = 0; k < 2; ++k) {
        lo[k] = std::min(lo[k], px[k]);
        hi[k] = std::max(hi[k], px[k]);
      }
    }
    const double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
    const double h = std::max(1.0, options.bbox_scale * std::max(hi[0] - lo[0], hi[1] - lo[1]));
    // Weak perspective at the pelvis depth, in normalised image coordinates.
    const double sx = 2.0 * F / (Tz * W), sy = 2.0 * F / (Tz * H);
    orig_cam.insert(orig_cam.end(), {sx, sy, Tx, Ty});
    // convert_crop_cam_to_orig_img inverted.
    const double s = sx * W / h;
    const double tcx = Tx - (cx - 0.5 * W) / (0.5 * W) / sx;
    const double tcy = Ty - (cy - 0.5 * H) / (0.5 * H) / sy;
    pred_cam.insert(pred_cam.end(),
                    {static_cast<float>(s), static_cast<float>(tcx), static_cast<float>(tcy)});
    // SMPL pose: the 22 body joints of SMPL-X, then the two hand joints at rest.
    for (int j = 0; j < 24; ++j) {
      Eigen::Vector3d aa = Eigen::Vector3d::Zero();
      if (j < 22) {
        Eigen::Matrix3d R;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) R(r, c) = d->rotations[9 * j + 3 * r + c];
        aa = core::RotationMatrixToAngleAxis(R);
      }
      for (int k = 0; k < 3; ++k) pose.push_back(static_cast<float>(aa[k]));
    }
    betas.insert(betas.end(), person.betas.begin(), person.betas.end());
    joints3d.insert(joints3d.end(), spin.begin(), spin.end());
    // VIBE's kp_2d is the crop camera's projection; convert_crop_coords_to_orig_img
    // maps crop [-1, 1] to pixels: x = kp * h / 2 + cx.
    for (int j = 0; j < kSpinJoints; ++j) {
      joints2d.push_back(static_cast<float>(s * (spin[3 * j] + tcx) * h / 2 + cx));
      joints2d.push_back(static_cast<float>(s * (spin[3 * j + 1] + tcy) * h / 2 + cy));
    }
    bboxes.insert(bboxes.end(), {cx, cy, h, h});
    frames.push_back(d->frame);
  }
  PickleValue out = PickleValue::Dict();
  auto str = [](const char* s) { return PickleValue::String(s); };
  out.Set(str("pred_cam"), PickleValue::Array(NpyArray::FromFloat({n, 3}, pred_cam)));
  out.Set(str("orig_cam"), PickleValue::Array(FortranDoubles(n, 4, orig_cam)));
  // Zeros made in place: the verts are most of the file.
  NpyArray verts;
  verts.dtype = DType::kFloat32;
  verts.itemsize = 4;
  verts.shape = {n, options.write_vertices ? kSmplVertices : 0, 3};
  verts.data.assign(static_cast<size_t>(verts.shape[0] * verts.shape[1] * 3 * 4), 0);
  out.Set(str("verts"), PickleValue::Array(std::move(verts)));
  out.Set(str("pose"), PickleValue::Array(NpyArray::FromFloat({n, 72}, pose)));
  out.Set(str("betas"), PickleValue::Array(NpyArray::FromFloat({n, 10}, betas)));
  out.Set(str("joints3d"), PickleValue::Array(NpyArray::FromFloat({n, kSpinJoints, 3}, joints3d)));
  out.Set(str("joints2d"), PickleValue::None());
  out.Set(str("joints2d_img_coord"),
          PickleValue::Array(NpyArray::FromFloat({n, kSpinJoints, 2}, joints2d)));
  out.Set(str("bboxes"), PickleValue::Array(NpyArray::FromDouble({n, 4}, bboxes)));
  out.Set(str("frame_ids"), PickleValue::Array(NpyArray::FromInt64({n}, frames)));
  return out;
}

}  // namespace

std::string VibeWriterOptions::Check() const {
  const std::string joblib_problem = joblib.Check();
  if (!joblib_problem.empty()) return "vibe joblib options: " + joblib_problem;
  if (min_track_frames < 1) return "vibe.min_track_frames must be >= 1";
  if (new_track_after_gap < 1) return "vibe.new_track_after_gap must be >= 1";
  if (!(bbox_scale >= 1.0)) return "vibe.bbox_scale must be >= 1";
  return "";
}

PickleValue VibeOutput(const SynthObservation& obs, const VibeWriterOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("synth: " + problem);
  PickleValue results = PickleValue::Dict();
  int64_t id = 1;
  for (const Track& track : MakeTracks(obs, options))
    results.Set(PickleValue::Int(id++), TrackDict(obs, track, options));
  return results;
}

int64_t WriteVibeVideo(const std::string& path, const SynthObservation& obs,
                       const VibeWriterOptions& options) {
  const std::vector<uint8_t> bytes =
      formats::SerializeJoblib(VibeOutput(obs, options), options.joblib);
  prep::WritePlainFile(path, bytes);
  return static_cast<int64_t>(bytes.size());
}

}  // namespace dsag::synth
