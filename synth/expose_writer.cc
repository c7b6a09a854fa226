#include "synth/expose_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <utility>

#include "core/error.h"
#include "formats/npy.h"
#include "formats/zip.h"
#include "prep/file_output.h"
#include "synth/landmarks.h"

namespace dsag::synth {
namespace {

using formats::NpyArray;

// np.save(np.array(None, dtype=object), allow_pickle=True) as NumPy 1.24
// writes it: the header, then a protocol 3 pickle of the 0-d array.
const std::vector<uint8_t>& ObjectNoneNpy() {
  static const std::vector<uint8_t> kBytes = [] {
    // Magic, version 1.0, header length 118 (little-endian), the dict padded
    // with spaces to 128 bytes in all.
    std::string header = std::string("\x93NUMPY\x01", 7) + '\0' + '\x76' + '\0' +
                         "{'descr': '|O', 'fortran_order': False, 'shape': (), }";
    header.append(128 - 1 - header.size(), ' ');
    header.push_back('\n');
    static const uint8_t kPickle[] = {
        0x80, 0x03, 'c',  'n',  'u',  'm',  'p',  'y',  '.',  'c',  'o',  'r',  'e',  '.',  'm',
        'u',  'l',  't',  'i',  'a',  'r',  'r',  'a',  'y',  '\n', '_',  'r',  'e',  'c',  'o',
        'n',  's',  't',  'r',  'u',  'c',  't',  '\n', 'q',  0x00, 'c',  'n',  'u',  'm',  'p',
        'y',  '\n', 'n',  'd',  'a',  'r',  'r',  'a',  'y',  '\n', 'q',  0x01, 'K',  0x00, 0x85,
        'q',  0x02, 'C',  0x01, 'b',  'q',  0x03, 0x87, 'q',  0x04, 'R',  'q',  0x05, '(',  'K',
        0x01, ')',  'c',  'n',  'u',  'm',  'p',  'y',  '\n', 'd',  't',  'y',  'p',  'e',  '\n',
        'q',  0x06, 'X',  0x02, 0x00, 0x00, 0x00, 'O',  '8',  'q',  0x07, 0x89, 0x88, 0x87, 'q',
        0x08, 'R',  'q',  0x09, '(',  'K',  0x03, 'X',  0x01, 0x00, 0x00, 0x00, '|',  'q',  0x0a,
        'N',  'N',  'N',  'J',  0xff, 0xff, 0xff, 0xff, 'J',  0xff, 0xff, 0xff, 0xff, 'K',  0x3f,
        't',  'q',  0x0b, 'b',  0x89, ']',  'q',  0x0c, 'N',  'a',  't',  'q',  0x0d, 'b',  '.'};
    std::vector<uint8_t> out(header.begin(), header.end());
    out.insert(out.end(), kPickle, kPickle + sizeof(kPickle));
    return out;
  }();
  return kBytes;
}

// The zeros of `vertices`, serialised once.
const std::vector<uint8_t>& ZeroVerticesNpy() {
  static const std::vector<uint8_t> kBytes =
      formats::SerializeNpy(NpyArray::FromFloat({10475, 3}, std::vector<float>(10475 * 3, 0.0f)));
  return kBytes;
}

NpyArray Matrices(const float* rotations, int first, int count) {
  return NpyArray::FromFloat(
      {count, 3, 3}, std::vector<float>(rotations + 9 * first, rotations + 9 * (first + count)));
}

}  // namespace

std::string ExposeWriterOptions::Check() const {
  if (!(focal_length_px > 0)) return "expose.focal_length_px must be positive";
  if (sensor_width_mm <= 0) return "expose.sensor_width_mm must be positive";
  if (!(bbox_scale >= 1.0)) return "expose.bbox_scale must be >= 1";
  if (deflate_level < 1 || deflate_level > 9) return "expose.deflate_level must be in [1, 9]";
  if (image_extension.empty() || image_extension[0] != '.')
    return "expose.image_extension must start with '.'";
  return "";
}

std::string ExposeImageName(const std::string& video, int frame, const std::string& extension) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "_frame_%06d", frame);
  return video + buf + extension;
}

std::vector<uint8_t> SerializeExposeParams(const SynthObservation& obs, const SynthDetection& d,
                                           const std::string& fname,
                                           const ExposeWriterOptions& options) {
  const SynthPerson& person = obs.people.at(d.person);
  const SynthCamera& cam = obs.camera;
  const std::vector<float> joints = ExposeJoints(
      {d.joints.data(), d.global_rotations.data(), person.rest_offsets.data(), person.height_m});
  const double W = cam.image_width, H = cam.image_height, F = cam.focal_px;
  const double Tx = d.transl[0], Ty = d.transl[1], Tz = std::max(d.transl[2], 0.1);

  // The detector's box: the extent of the joints in the real image, made
  // square and enlarged as ExPose's bbox_to_center_scale does.
  double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
  for (int j = 0; j < kExposeJoints; ++j) {
    const double p[3] = {joints[3 * j] + Tx, joints[3 * j + 1] + Ty, joints[3 * j + 2] + Tz};
    const auto px = ProjectToImage(cam, p);
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], px[k]);
      hi[k] = std::max(hi[k], px[k]);
    }
  }
  const double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
  const double size = std::max(1.0, options.bbox_scale * std::max(hi[0] - lo[0], hi[1] - lo[1]));

  // ExPose's camera (see the header): focal f, principal point at the box
  // centre, the same image scale as the real camera.
  const double f = options.focal_length_px;
  const double z = Tz * f / F;
  const double tx = Tx + (0.5 * W - cx) * Tz / F;
  const double ty = Ty + (0.5 * H - cy) * Tz / F;
  const double s = 2.0 * f / (z * size);
  std::vector<float> proj(2 * kExposeJoints);
  for (int j = 0; j < kExposeJoints; ++j) {
    proj[2 * j] = static_cast<float>(s * (joints[3 * j] + tx));
    proj[2 * j + 1] = static_cast<float>(s * (joints[3 * j + 1] + ty));
  }

  // Serialised members are owned here; the constant ones are shared views.
  std::deque<std::vector<uint8_t>> owned;
  std::vector<formats::ZipMember> members;
  auto add = [&](const char* key, const NpyArray& a) {
    owned.push_back(formats::SerializeNpy(a));
    members.push_back({std::string(key) + ".npy", {owned.back().data(), owned.back().size()}});
  };
  auto add_bytes = [&](const char* key, const std::vector<uint8_t>& bytes) {
    members.push_back({std::string(key) + ".npy", {bytes.data(), bytes.size()}});
  };
  const float* R = d.rotations.data();
  add("fname", NpyArray::FromStrings({}, {fname}));
  add("global_orient", Matrices(R, 0, 1));
  add("body_pose", Matrices(R, 1, 21));
  add("left_hand_pose", Matrices(R, 25, 15));
  add("right_hand_pose", Matrices(R, 40, 15));
  add("jaw_pose", Matrices(R, 22, 1));
  add("betas",
      NpyArray::FromFloat({10}, std::vector<float>(person.betas.begin(), person.betas.end())));
  add("expression", NpyArray::FromFloat({10}, std::vector<float>(10, 0.0f)));
  add("full_pose", Matrices(R, 0, 55));
  add("joints", NpyArray::FromFloat({kExposeJoints, 3}, joints));
  add_bytes("vertices", ZeroVerticesNpy());
  add("proj_joints", NpyArray::FromFloat({kExposeJoints, 2}, proj));
  if (options.write_v_shaped) add_bytes("v_shaped", ObjectNoneNpy());
  add("shift_x", NpyArray::FromDouble({}, {-(cx / W - 0.5)}));
  add("shift_y", NpyArray::FromDouble({}, {(cy - 0.5 * H) / W}));
  add("transl", NpyArray::FromDouble({3}, {tx, ty, z}));
  add("focal_length_in_mm", NpyArray::FromDouble({}, {f / W * options.sensor_width_mm}));
  add("focal_length_in_px", NpyArray::FromDouble({}, {f}));
  add("center", NpyArray::FromFloat({2}, {static_cast<float>(cx), static_cast<float>(cy)}));
  add("sensor_width", NpyArray::FromInt64({}, {options.sensor_width_mm}));

  formats::ZipWriteOptions zip;
  zip.deflate = true;
  zip.level = options.deflate_level;
  zip.force_zip64 = true;  // NumPy's savez opens every member with force_zip64.
  return formats::WriteZip(members, zip);
}

ExposeWriteStats WriteExposeVideo(const std::string& video_dir, const std::string& video,
                                  const SynthObservation& obs, const ExposeWriterOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("synth: " + problem);
  ExposeWriteStats stats;
  prep::MakeDirectories(video_dir);
  char idx[24];
  for (size_t i = 0; i < obs.detections.size(); ++i) {
    const SynthDetection& d = obs.detections[i];
    std::snprintf(idx, sizeof(idx), "_%03zu", i);
    const std::string fname = ExposeImageName(video, d.frame, options.image_extension) + idx;
    const std::string folder = video_dir + "/" + fname;
    prep::MakeDirectories(folder);
    const std::vector<uint8_t> bytes = SerializeExposeParams(obs, d, fname, options);
    prep::WritePlainFile(folder + "/" + fname + "_params.npz", bytes);
    ++stats.files;
    stats.bytes += static_cast<int64_t>(bytes.size());
  }
  return stats;
}

}  // namespace dsag::synth
