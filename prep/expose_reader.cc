#include "prep/expose_reader.h"

#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <system_error>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"
#include "formats/npy.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using formats::DType;
using formats::NpyArray;

constexpr int kJoints = 52;
constexpr char kParamsSuffix[] = "_params.npz";

// An InputError that also says which ObservationProblem reason it is.
class ExposeError : public InputError {
 public:
  ExposeError(std::string reason, const std::string& source, const std::string& field,
              const std::string& message)
      : InputError(source, field, message), reason_(std::move(reason)) {}
  const std::string& reason() const { return reason_; }

 private:
  std::string reason_;
};

// The members of one archive, read from the bytes read once.
class ParamsFile {
 public:
  ParamsFile(const uint8_t* bytes, size_t size, const std::string& source)
      : bytes_(bytes), size_(size), source_(source) {
    const std::vector<std::string> keys = formats::ListNpzKeys(bytes, size, source);
    for (const std::string& k : keys) keys_.emplace(k, true);
  }

  bool Has(const std::string& key) const { return keys_.count(key) != 0; }

  // Values of `key` in C order, after checking the shape against `shape`
  // (-1: any length >= 1); a leading batch axis of length 1 is dropped.
  std::vector<double> Get(const std::string& key, const std::vector<int64_t>& shape,
                          std::vector<int64_t>* found_shape = nullptr) const {
    if (!Has(key)) {
      throw ExposeError(
          "missing_key", source_, key,
          "missing key '" + key + "' (expected shape " + formats::ShapeRepr(shape) + ")");
    }
    NpyArray a = formats::ParseNpzMember(bytes_, size_, source_, key);
    if (!formats::IsNumericDType(a.dtype)) {
      throw ExposeError("bad_shape", source_, key,
                        "expected a numeric array, found a string array");
    }
    if (a.shape.size() == shape.size() + 1 && a.shape[0] == 1) a.shape.erase(a.shape.begin());
    bool ok = a.shape.size() == shape.size();
    for (size_t i = 0; ok && i < shape.size(); ++i)
      ok = shape[i] < 0 ? a.shape[i] >= 1 : a.shape[i] == shape[i];
    if (!ok) {
      throw ExposeError(
          "bad_shape", source_, key,
          "expected shape " + formats::ShapeRepr(shape) + ", found " + formats::ShapeRepr(a.shape));
    }
    if (found_shape != nullptr) *found_shape = a.shape;
    std::vector<double> v = a.ToDouble();
    for (size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) {
        throw ExposeError(
            key == "full_pose" || key.find("_pose") != std::string::npos || key == "global_orient"
                ? "bad_rotation"
                : "bad_value",
            source_, key,
            "expected finite values, found " + std::to_string(v[i]) + " at flat index " +
                std::to_string(i));
      }
    }
    return v;
  }

  const std::string& source() const { return source_; }

 private:
  const uint8_t* bytes_;
  size_t size_;
  const std::string& source_;
  std::map<std::string, bool> keys_;
};

// Checks one rotation and writes its projection onto SO(3) to out[0..8].
void CheckedRotation(const double* m, const std::string& source, const std::string& field, int row,
                     double tolerance, double* out) {
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M(r, c) = m[3 * r + c];
  const double err = (M.transpose() * M - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = M.determinant();
  if (!(err <= tolerance) || !(det > 0)) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "row %d is not a rotation: max |R^T R - I| = %.3g (tolerance %.3g), det = %.3g "
                  "(expected > 0)",
                  row, err, tolerance, det);
    throw ExposeError("bad_rotation", source, field, buf);
  }
  Eigen::Matrix3d R;
  core::ProjectToRotation(M, &R);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = R(r, c);
}

// The file name of a params file split into image name and detection index.
struct ParamsName {
  std::string image;
  int64_t index = 0;
};

ParamsName SplitParamsName(const std::string& file_name) {
  const std::string stem = file_name.substr(0, file_name.size() - (sizeof(kParamsSuffix) - 1));
  const size_t us = stem.rfind('_');
  if (us != std::string::npos && us + 1 < stem.size() && stem.size() - us - 1 <= 9 &&
      std::all_of(stem.begin() + us + 1, stem.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return {stem.substr(0, us), std::stoll(stem.substr(us + 1))};
  }
  return {stem, 0};  // No detection index: one detection for the image.
}

// The frame number in an image name: the last run of digits of its stem
// (extension removed); -1 when there is none or it is too long for an int.
int64_t FrameNumber(const std::string& image) {
  std::string stem = image;
  const size_t dot = stem.rfind('.');
  if (dot != std::string::npos && dot > 0) stem.resize(dot);
  size_t end = stem.size();
  while (end > 0 && !(stem[end - 1] >= '0' && stem[end - 1] <= '9')) --end;
  if (end == 0) return -1;
  size_t begin = end;
  while (begin > 0 && stem[begin - 1] >= '0' && stem[begin - 1] <= '9') --begin;
  if (end - begin > 9) return -1;
  return std::stoll(stem.substr(begin, end - begin));
}

bool EndsWith(const std::string& s, const char* suffix) {
  const size_t n = std::char_traits<char>::length(suffix);
  return s.size() > n && s.compare(s.size() - n, n, suffix) == 0;
}

struct FoundFile {
  std::string relative;  // Path relative to the video folder.
  std::string path;
  ParamsName name;
  int64_t frame = -1;
};

}  // namespace

std::string ExposeReadOptions::Check() const {
  const std::string camera_problem = camera.Check();
  if (!camera_problem.empty()) return camera_problem;
  if (first_frame_number < 0) return "expose.first_frame_number must be >= 0";
  if (max_frame_index < 0) return "expose.max_frame_index must be >= 0";
  if (!(orthonormal_tolerance > 0 && orthonormal_tolerance < 1))
    return "expose.orthonormal_tolerance must be in (0, 1)";
  return "";
}

Detection ParseExposeParams(const uint8_t* bytes, size_t size, const std::string& source,
                            const ExposeReadOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("expose reader: " + problem);
  const ParamsFile file(bytes, size, source);
  Detection d;
  d.source = source;
  d.has_fingers = true;

  // Rotations, SMPL-X order, then the smplh52 subset.
  std::vector<double> smplx;  // 55*9, or 52 + 3 placeholders when assembled from parts.
  std::string rot_field = "full_pose";
  std::vector<int> smplx_rows(kJoints);
  for (int j = 0; j < kJoints; ++j) smplx_rows[j] = j < 22 ? j : j + 3;
  d.rotations.resize(kJoints * 9);
  if (file.Has("full_pose")) {
    smplx = file.Get("full_pose", {55, 3, 3});
    for (int j = 0; j < kJoints; ++j)
      CheckedRotation(&smplx[9 * smplx_rows[j]], source, "full_pose", smplx_rows[j],
                      options.orthonormal_tolerance, &d.rotations[9 * j]);
  } else {
    struct Part {
      const char* key;
      int count;
      int first;  // smplh52 index of its first rotation.
    };
    for (const Part& part : {Part{"global_orient", 1, 0}, Part{"body_pose", 21, 1},
                             Part{"left_hand_pose", 15, 22}, Part{"right_hand_pose", 15, 37}}) {
      const std::vector<double> m = file.Get(part.key, {part.count, 3, 3});
      for (int i = 0; i < part.count; ++i)
        CheckedRotation(&m[9 * i], source, part.key, i, options.orthonormal_tolerance,
                        &d.rotations[9 * (part.first + i)]);
    }
  }

  // Joints relative to the pelvis.
  std::vector<int64_t> jshape;
  const std::vector<double> joints = file.Get("joints", {-1, 3}, &jshape);
  if (jshape[0] < 55) {
    throw ExposeError(
        "bad_shape", source, "joints",
        "expected at least 55 rows (the kinematic joints), found " + std::to_string(jshape[0]));
  }
  d.joints.resize(kJoints * 3);
  for (int j = 0; j < kJoints; ++j)
    for (int k = 0; k < 3; ++k) d.joints[3 * j + k] = joints[3 * smplx_rows[j] + k] - joints[k];

  // The root in the real camera.
  const std::vector<double> transl = file.Get("transl", {3});
  const std::vector<double> center = file.Get("center", {2});
  const double f = file.Get("focal_length_in_px", {})[0];
  if (!(f > 0)) {
    throw ExposeError("bad_value", source, "focal_length_in_px",
                      "expected a positive focal length, found " + std::to_string(f));
  }
  const double W = options.camera.image_width, H = options.camera.image_height;
  const double F = options.camera.focal_px;
  const double p[3] = {joints[0] + transl[0], joints[1] + transl[1], joints[2] + transl[2]};
  if (!(p[2] > 0)) {
    throw ExposeError("bad_value", source, "transl",
                      "expected the pelvis in front of the camera (joints[0].z + transl.z > 0), "
                      "found " +
                          std::to_string(p[2]));
  }
  d.root = {p[0] + (center[0] - 0.5 * W) * p[2] / f, p[1] + (center[1] - 0.5 * H) * p[2] / f,
            p[2] * F / f};

  // The box of the 52 joints in the real image.
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  for (int j = 0; j < kJoints; ++j) {
    double q[3];
    for (int k = 0; k < 3; ++k) q[k] = d.root[k] + d.joints[3 * j + k];
    if (!(q[2] > 1e-6)) {
      throw ExposeError("bad_value", source, "joints",
                        "expected every joint in front of the camera, found joint " +
                            std::to_string(smplx_rows[j]) + " at depth " + std::to_string(q[2]));
    }
    const double px[2] = {F * q[0] / q[2] + 0.5 * W, F * q[1] / q[2] + 0.5 * H};
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], px[k]);
      hi[k] = std::max(hi[k], px[k]);
    }
  }
  d.box = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[0] - lo[0], hi[1] - lo[1]};

  if (file.Has("betas")) {
    const std::vector<double> betas = file.Get("betas", {-1});
    // ExPose has 10; a model with fewer or more keeps what fits.
    for (size_t i = 0; i < betas.size() && i < d.betas.size(); ++i) d.betas[i] = betas[i];
  }
  return d;
}

VideoObservations ReadExposeVideo(const std::string& video_dir, const std::string& video_name,
                                  const ExposeReadOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("expose reader: " + problem);
  VideoObservations out;
  out.video = video_name;
  out.source = video_dir;

  // Find the files (directory order varies: sorted below).
  std::vector<FoundFile> found;
  std::error_code ec;
  if (!fs::is_directory(video_dir, ec)) {
    throw InputError(video_dir, "",
                     "expected a folder of ExPose results, found none (" +
                         (ec ? ec.message() : std::string("not a folder")) + ")");
  }
  auto add = [&](const fs::path& path, const std::string& relative) {
    const std::string name = path.filename().string();
    if (!EndsWith(name, kParamsSuffix)) return;
    std::error_code e;
    if (!fs::is_regular_file(path, e)) return;
    found.push_back({relative, path.string(), SplitParamsName(name), -1});
  };
  try {
    for (const fs::directory_entry& entry : fs::directory_iterator(video_dir)) {
      std::error_code e;
      const std::string name = entry.path().filename().string();
      if (entry.is_directory(e)) {
        for (const fs::directory_entry& inner : fs::directory_iterator(entry.path()))
          add(inner.path(), name + "/" + inner.path().filename().string());
      } else {
        add(entry.path(), name);
      }
    }
  } catch (const fs::filesystem_error& e) {
    throw InputError(video_dir, "", std::string("cannot list the folder: ") + e.what());
  }
  if (found.empty()) {
    throw InputError(video_dir, "",
                     "no ExPose *_params.npz files (looked in the folder and one level down)");
  }
  out.files = static_cast<int64_t>(found.size());

  for (FoundFile& f : found) {
    const int64_t number = FrameNumber(f.name.image);
    f.frame = number < 0 ? -1 : number - options.first_frame_number;
    if (f.frame > options.max_frame_index) f.frame = -1;
  }
  std::sort(found.begin(), found.end(), [](const FoundFile& a, const FoundFile& b) {
    if (a.frame != b.frame) return a.frame < b.frame;
    if (a.name.index != b.name.index) return a.name.index < b.name.index;
    return a.relative < b.relative;
  });

  // Which files are used: a frame belongs to the first image name seen for it.
  std::vector<ObservationProblem> name_problems;
  std::vector<const FoundFile*> used;
  std::map<int64_t, std::string> image_of_frame;
  for (const FoundFile& f : found) {
    if (f.frame < 0) {
      name_problems.push_back(
          {f.relative, "bad_frame_name",
           f.path + ": image name '" + f.name.image + "' " +
               (FrameNumber(f.name.image) < 0
                    ? std::string("has no frame number (expected digits in its stem)")
                    : "gives frame number " + std::to_string(FrameNumber(f.name.image)) +
                          ", expected " + std::to_string(options.first_frame_number) + " to " +
                          std::to_string(int64_t{options.first_frame_number} +
                                         options.max_frame_index))});
      continue;
    }
    const auto [it, inserted] = image_of_frame.emplace(f.frame, f.name.image);
    if (!inserted && it->second != f.name.image) {
      name_problems.push_back({f.relative, "duplicate_frame",
                               f.path + ": image '" + f.name.image + "' has frame " +
                                   std::to_string(f.frame) + ", already given by image '" +
                                   it->second + "'"});
      continue;
    }
    used.push_back(&f);
  }

  // Parse in parallel into fixed slots, then gather in order.
  struct Slot {
    bool ok = false;
    Detection detection;
    ObservationProblem problem;
  };
  std::vector<Slot> slots(used.size());
  tbb::parallel_for(size_t{0}, used.size(), [&](size_t i) {
    const FoundFile& f = *used[i];
    Slot& s = slots[i];
    try {
      const std::vector<uint8_t> bytes = formats::ReadFileBytes(f.path);
      s.detection = ParseExposeParams(bytes.data(), bytes.size(), f.path, options);
      s.detection.frame = static_cast<int>(f.frame);
      s.ok = true;
    } catch (const ExposeError& e) {
      s.problem = {f.relative, e.reason(), e.what()};
    } catch (const InputError& e) {
      s.problem = {f.relative, "bad_file", e.what()};
    }
  });
  for (Slot& s : slots) {
    if (s.ok) {
      out.num_frames = std::max(out.num_frames, s.detection.frame + 1);
      out.detections.push_back(std::move(s.detection));
    } else {
      out.problems.push_back(std::move(s.problem));
    }
  }
  out.problems.insert(out.problems.end(), name_problems.begin(), name_problems.end());
  return out;
}

}  // namespace dsag::prep
