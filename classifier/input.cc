#include "classifier/input.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <random>

namespace dsag::classifier {

std::string InputTransform::Check() const {
  if (window < 8 || window > 4096) return "window must be in 8..4096";
  if (num_person < 1 || num_person > 8) return "num_person must be in 1..8";
  if (center_joint < 0) return "center_joint must be a joint index";
  if (!(crop_min > 0 && crop_min <= crop_max && crop_max <= 1.0))
    return "crop ratios must satisfy 0 < crop_min <= crop_max <= 1";
  if (!(crop_eval > 0 && crop_eval <= 1.0)) return "crop_eval must be in (0, 1]";
  if (!(rotation >= 0 && rotation <= M_PI)) return "rotation must be in [0, pi]";
  if (face_front && !CanFaceFront())
    return "face_front needs the skeleton's left_hip, right_hip, left_shoulder and right_shoulder";
  if (hands_from_wrist && !CanHandsFromWrist())
    return "hands_from_wrist needs joints below a left_wrist or right_wrist";
  return "";
}

bool InputTransform::CanFaceFront() const {
  return std::all_of(std::begin(facing_joints), std::end(facing_joints), [](int j) { return j >= 0; });
}

bool InputTransform::CanHandsFromWrist() const {
  return std::any_of(wrist_of.begin(), wrist_of.end(), [](int w) { return w >= 0; });
}

namespace {

// out = a · b, row-major 3x3 (out may not alias a or b).
void Mul3(const double* a, const double* b, double* out) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      out[i * 3 + j] = 0;
      for (int k = 0; k < 3; ++k) out[i * 3 + j] += a[i * 3 + k] * b[k * 3 + j];
    }
}

}  // namespace

InputTransform DefaultTransform(const core::Skeleton& skeleton, int window, int num_person) {
  InputTransform t;
  t.window = window;
  t.num_person = num_person;
  int c = skeleton.Find("spine_mid");
  if (c < 0) c = skeleton.Find("spine1");
  t.center_joint = c < 0 ? 0 : c;
  const char* facing[4] = {"left_hip", "right_hip", "left_shoulder", "right_shoulder"};
  for (int k = 0; k < 4; ++k) t.facing_joints[k] = skeleton.Find(facing[k]);
  const int wrists[2] = {skeleton.Find("left_wrist"), skeleton.Find("right_wrist")};
  t.wrist_of.assign(skeleton.num_joints(), -1);
  for (int j = 0; j < skeleton.num_joints(); ++j)
    for (int a = skeleton.parents[j]; a >= 0; a = skeleton.parents[a])
      if (a == wrists[0] || a == wrists[1]) {
        t.wrist_of[j] = a;
        break;
      }
  return t;
}

InputTransform TransformForArch(const ArchSpec& spec, const core::Skeleton& skeleton) {
  InputTransform t = DefaultTransform(skeleton, spec.window, spec.num_person);
  if (spec.IsGru()) {
    t.center_joint = 0;
    t.consecutive = true;
  }
  return t;
}

uint64_t SampleKey(uint64_t seed, int64_t epoch, int64_t index) {
  // splitmix64 over the three numbers: well mixed, cheap, fixed forever.
  uint64_t z = seed * 0x9E3779B97F4A7C15ull ^ (static_cast<uint64_t>(epoch) + 0x632BE59BD9B4E019ull);
  z ^= static_cast<uint64_t>(index) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void FacingRotation(const JointsView& in, const InputTransform& tr, double* R) {
  const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::copy(identity, identity + 9, R);
  if (!tr.face_front || in.frames <= 0 || in.actors <= 0) return;
  const int V = in.joints;
  for (int j : tr.facing_joints)
    if (j < 0 || j >= V) return;
  // Actor 1 at frame 0.
  const auto at = [&](int j, int c) { return static_cast<double>(in.data[static_cast<size_t>(j) * 3 + c]); };
  const int lh = tr.facing_joints[0], rh = tr.facing_joints[1], ls = tr.facing_joints[2],
            rs = tr.facing_joints[3];
  const double ax = at(lh, 0) - at(rh, 0) + at(ls, 0) - at(rs, 0);
  const double az = at(lh, 2) - at(rh, 2) + at(ls, 2) - at(rs, 2);
  const double norm = std::hypot(ax, az);
  if (!(norm > 0.01)) return;
  // R = [[c, 0, s], [0, 1, 0], [-s, 0, c]] takes (ax, 0, az) to (norm, 0, 0).
  const double c = ax / norm, s = az / norm;
  const double r[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
  std::copy(r, r + 9, R);
}

void BuildSample(const JointsView& in, const InputTransform& tr, bool train, uint64_t key,
                 float* out) {
  const int T = tr.window, V = in.joints, M = tr.num_person;
  std::fill(out, out + static_cast<size_t>(3) * T * V * M, 0.0f);
  const int valid = in.frames;
  if (valid <= 0 || in.actors <= 0) return;
  std::mt19937_64 rng(key);
  std::uniform_real_distribution<double> unit(0.0, 1.0);

  // Crop (valid_crop_resize).
  int begin = 0, length = valid;
  if (tr.consecutive) {
    length = std::min(valid, T);
    if (train) {
      std::uniform_int_distribution<int> offset(0, valid - length);
      begin = offset(rng);
    } else {
      begin = (valid - length) / 2;
    }
  } else if (train) {
    const double p = unit(rng) * (tr.crop_max - tr.crop_min) + tr.crop_min;
    length = std::min(std::max(static_cast<int>(std::floor(valid * p)), T), valid);
    std::uniform_int_distribution<int> offset(0, valid - length);
    begin = offset(rng);
  } else {
    const int bias = static_cast<int>((1.0 - tr.crop_eval) * valid / 2);
    begin = bias;
    length = valid - 2 * bias;
    if (length <= 0) {
      begin = 0;
      length = valid;
    }
  }

  // Rotation (random_rot): R = Rz · Ry · Rx.
  double r[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (train && tr.rotation > 0) {
    std::uniform_real_distribution<double> angle(-tr.rotation, tr.rotation);
    const double ax = angle(rng), ay = angle(rng), az = angle(rng);
    const double cx = std::cos(ax), sx = std::sin(ax), cy = std::cos(ay), sy = std::sin(ay),
                 cz = std::cos(az), sz = std::sin(az);
    const double rx[9] = {1, 0, 0, 0, cx, sx, 0, -sx, cx};
    const double ry[9] = {cy, 0, -sy, 0, 1, 0, sy, 0, cy};
    const double rz[9] = {cz, sz, 0, -sz, cz, 0, 0, 0, 1};
    double ryx[9];
    Mul3(ry, rx, ryx);
    Mul3(rz, ryx, r);
  }
  if (tr.face_front) {
    double f[9], rf[9];
    FacingRotation(in, tr, f);
    Mul3(r, f, rf);
    std::copy(rf, rf + 9, r);
  }

  // Centre: actor 1's centre joint at the first frame.
  const size_t frame_stride = static_cast<size_t>(in.actors) * V * 3;
  const int cj = std::min(tr.center_joint, V - 1);
  const float* origin = in.data + static_cast<size_t>(cj) * 3;
  const double o[3] = {tr.center ? origin[0] : 0.0f, tr.center ? origin[1] : 0.0f, tr.center ? origin[2] : 0.0f};

  // Resize `length` frames to T: linear, align_corners=False, as
  // F.interpolate computes source positions (clamped at 0).
  const double scale = static_cast<double>(length) / T;
  const int actors = std::min(in.actors, M);
  const bool from_wrist = tr.hands_from_wrist && static_cast<int>(tr.wrist_of.size()) == V;
  for (int t = 0; t < T; ++t) {
    double src = std::max(0.0, scale * (t + 0.5) - 0.5);
    int i0 = static_cast<int>(std::floor(src));
    if (i0 > length - 1) i0 = length - 1;
    const int i1 = std::min(i0 + 1, length - 1);
    const double w1 = src - i0, w0 = 1.0 - w1;
    const float* f0 = in.data + static_cast<size_t>(begin + i0) * frame_stride;
    const float* f1 = in.data + static_cast<size_t>(begin + i1) * frame_stride;
    for (int m = 0; m < actors; ++m)
      for (int v = 0; v < V; ++v) {
        const size_t at = (static_cast<size_t>(m) * V + v) * 3;
        double p[3];
        if (from_wrist && tr.wrist_of[v] >= 0) {
          // Relative to this frame's wrist of the same actor.
          const size_t w = (static_cast<size_t>(m) * V + tr.wrist_of[v]) * 3;
          for (int c = 0; c < 3; ++c) p[c] = w0 * (f0[at + c] - f0[w + c]) + w1 * (f1[at + c] - f1[w + c]);
        } else {
          for (int c = 0; c < 3; ++c) p[c] = w0 * (f0[at + c] - o[c]) + w1 * (f1[at + c] - o[c]);
        }
        for (int c = 0; c < 3; ++c) {
          const double q = r[c * 3 + 0] * p[0] + r[c * 3 + 1] * p[1] + r[c * 3 + 2] * p[2];
          // out[c][t][v][m]
          out[((static_cast<size_t>(c) * T + t) * V + v) * M + m] = static_cast<float>(q);
        }
      }
  }
}

}  // namespace dsag::classifier
