#include "prep/export.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/file_io.h"
#include "core/rotation.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "formats/pickle_writer.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;

// A new, empty output folder.
void MakeEmptyFolder(const std::string& out, const char* what) {
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw core::InputError(out, "", std::string("exists and is not a folder (") + what +
                                        " writes a new folder)");
  if (fs::exists(out, ec) && !fs::is_empty(out, ec))
    throw core::InputError(out, "", "exists and is not empty (export writes a new folder)");
  fs::create_directories(out, ec);
  if (ec) throw core::InputError(out, "", "cannot create the folder: " + ec.message());
}

// A file name for a sequence's actor: NAME.ext, NAME_actor2.ext, ...
std::string ActorFile(const std::string& name, size_t actor, const char* ext) {
  std::string file = name + (actor == 0 ? "" : "_actor" + std::to_string(actor + 1)) + ext;
  for (char& c : file)
    if (c == '/' || c == '\\') c = '_';
  return file;
}

// Z-X-Y Euler angles (radians) of R = Rz(z) Rx(x) Ry(y), of the two
// solutions the one nearest `previous` (each angle unwrapped by 2 pi), so
// curves do not jump between frames.
Eigen::Vector3d EulerZxyNear(const Eigen::Matrix3d& R, const Eigen::Vector3d& previous) {
  const double kPi = 3.14159265358979323846;
  const Eigen::Vector3d a = R.eulerAngles(2, 0, 1);
  const Eigen::Vector3d b(a[0] + kPi, kPi - a[1], a[2] + kPi);
  Eigen::Vector3d best;
  double best_d = 1e300;
  for (Eigen::Vector3d c : {a, b}) {
    for (int k = 0; k < 3; ++k) c[k] -= 2 * kPi * std::round((c[k] - previous[k]) / (2 * kPi));
    const double d = (c - previous).squaredNorm();
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

std::vector<int64_t> SelectForExport(const formats::DatasetReader& reader,
                                     const ExportSelection& selection) {
  const std::string& path = reader.path();
  const auto& meta = reader.metadata();
  std::vector<int64_t> picked;
  if (selection.split.name.empty()) {
    for (int64_t i = 0; i < reader.num_sequences(); ++i) picked.push_back(i);
  } else {
    picked = formats::SelectSplit(meta, selection.split.name, selection.split.part, path);
  }
  if (!selection.names.empty()) {
    std::set<int64_t> in_split(picked.begin(), picked.end());
    std::vector<int64_t> named;
    for (const std::string& name : selection.names) {
      const int64_t i = reader.IndexOf(name);
      if (i < 0) throw core::InputError(path, "/sequences/name", "no sequence named " + name);
      if (!in_split.count(i))
        throw core::InputError(path, "/sequences/name",
                               name + " is not in " + selection.split.ToString());
      named.push_back(i);
    }
    std::sort(named.begin(), named.end());
    named.erase(std::unique(named.begin(), named.end()), named.end());
    picked = named;
  }
  if (picked.empty()) throw core::InputError(path, "/sequences", "the selection holds no sequence");
  return picked;
}

ExportReport ExportNpz(const std::string& in, const std::string& out,
                       const ExportSelection& selection) {
  const formats::DatasetReader reader(in);
  const std::vector<int64_t> picked = SelectForExport(reader, selection);
  const auto& meta = reader.metadata();
  const int64_t N = static_cast<int64_t>(picked.size());
  const int64_t J = reader.skeleton().num_joints();
  int64_t T = 0, P = 1;
  for (int64_t i : picked) {
    T = std::max<int64_t>(T, meta[i].num_frames);
    P = std::max<int64_t>(P, static_cast<int64_t>(meta[i].actors.size()));
  }
  // The whole archive is built in memory: say what it costs before trying.
  const double gib = static_cast<double>(N) * T * P * J * 3 * 4 / (1u << 30);
  if (gib > 16)
    throw core::InputError(in, "",
                           "the selection pads to " + std::to_string(static_cast<int>(gib)) +
                               " GiB of joints (N x T x P x J x 3 float32): export a split "
                               "(--split) or fewer names (--names)");
  std::vector<float> joints(static_cast<size_t>(N * T * P * J * 3), 0.0f);
  std::vector<uint8_t> valid(static_cast<size_t>(N * T * P), 0);
  std::vector<int64_t> lengths, labels;
  std::vector<double> fps;
  std::vector<std::string> names;
  std::map<std::string, std::vector<uint8_t>> splits;
  for (int64_t i : picked)
    for (const auto& [split, part] : meta[i].splits) splits[split];
  ExportReport report;
  for (int64_t k = 0; k < N; ++k) {
    const core::Sequence q = reader.ReadSequence(picked[k]);
    lengths.push_back(q.num_frames);
    labels.push_back(q.label);
    fps.push_back(q.fps);
    names.push_back(q.name);
    for (auto& [split, values] : splits) {
      const auto it = q.splits.find(split);
      values.push_back(it == q.splits.end() ? formats::kSplitUnassigned : it->second);
    }
    for (size_t p = 0; p < q.actors.size(); ++p) {
      const auto& a = q.actors[p];
      for (int t = 0; t < q.num_frames; ++t) {
        std::copy_n(a.joints.begin() + static_cast<int64_t>(t) * J * 3, J * 3,
                    joints.begin() + ((k * T + t) * P + static_cast<int64_t>(p)) * J * 3);
        valid[(k * T + t) * P + p] = a.valid.empty() ? 1 : a.valid[t];
      }
    }
    report.frames += q.num_frames;
  }
  formats::NpzArchive z;
  z["joints"] = formats::NpyArray::FromFloat({N, T, P, J, 3}, joints);
  z["valid"] = formats::NpyArray::FromUInt8({N, T, P}, valid);
  z["lengths"] = formats::NpyArray::FromInt64({N}, lengths);
  z["labels"] = formats::NpyArray::FromInt64({N}, labels);
  z["names"] = formats::NpyArray::FromStrings({N}, names);
  z["fps"] = formats::NpyArray::FromDouble({N}, fps);
  const auto& classes = reader.class_names();
  const int64_t C = static_cast<int64_t>(classes.size());
  z["class_names"] = formats::NpyArray::FromStrings({C}, classes);
  const auto& ids = reader.class_source_ids();
  z["class_source_ids"] =
      formats::NpyArray::FromInt64({C}, std::vector<int64_t>(ids.begin(), ids.end()));
  for (auto& [split, values] : splits) z["split_" + split] = formats::NpyArray::FromUInt8({N}, values);
  const core::Skeleton& s = reader.skeleton();
  z["joint_names"] = formats::NpyArray::FromStrings({J}, s.names);
  z["joint_parents"] =
      formats::NpyArray::FromInt64({J}, std::vector<int64_t>(s.parents.begin(), s.parents.end()));
  z["topology"] = formats::NpyArray::FromStrings({}, {s.Id()});
  formats::WriteNpz(out, z, /*compressed=*/true);
  report.sequences = N;
  report.files = 1;
  report.bytes = static_cast<int64_t>(fs::file_size(out));
  return report;
}

ExportReport ExportHumanMl3d(const std::string& in, const std::string& out,
                             const ExportSelection& selection) {
  const formats::DatasetReader reader(in);
  const std::vector<int64_t> picked = SelectForExport(reader, selection);
  const core::Skeleton& s = reader.skeleton();
  // The 22 SMPL body joints lead every SMPL-family topology, in SMPL's order.
  if (s.topology == core::Topology::kNtu25)
    throw core::InputError(in, "/skeleton",
                           "topology ntu25 has no SMPL body joints: humanml3d needs smplh52, "
                           "smplx55 or smpl24");
  const int J = s.num_joints();
  MakeEmptyFolder(out, "humanml3d");
  std::string index = "file,name,actor,label,class_name,source_id,frames,fps\n";
  ExportReport report;
  for (int64_t i : picked) {
    const core::Sequence q = reader.ReadSequence(i);
    for (size_t p = 0; p < q.actors.size(); ++p) {
      std::vector<float> body(static_cast<size_t>(q.num_frames) * 22 * 3);
      for (int t = 0; t < q.num_frames; ++t)
        std::copy_n(q.actors[p].joints.begin() + static_cast<int64_t>(t) * J * 3, 22 * 3,
                    body.begin() + static_cast<int64_t>(t) * 22 * 3);
      const std::string file = ActorFile(q.name, p, ".npy");
      formats::WriteNpy((fs::path(out) / file).string(),
                        formats::NpyArray::FromFloat({q.num_frames, 22, 3}, body));
      const bool known = q.label >= 0 && q.label < static_cast<int>(reader.class_names().size());
      index += CsvField(file) + "," + CsvField(q.name) + "," + std::to_string(p + 1) + "," +
               std::to_string(q.label) + "," +
               CsvField(known ? reader.class_names()[q.label] : std::string()) + "," +
               std::to_string(known ? reader.class_source_ids()[q.label] : -1) + "," +
               std::to_string(q.num_frames) + "," + std::to_string(q.fps) + "\n";
      report.files += 1;
      report.bytes += static_cast<int64_t>(128 + body.size() * 4);
    }
    report.sequences += 1;
    report.frames += q.num_frames;
  }
  core::WriteFileAtomic((fs::path(out) / "index.csv").string(),
                        reinterpret_cast<const uint8_t*>(index.data()), index.size());
  report.files += 1;
  return report;
}

ExportReport ExportBvh(const std::string& in, const std::string& out,
                       const ExportSelection& selection) {
  const formats::DatasetReader reader(in);
  const std::vector<int64_t> picked = SelectForExport(reader, selection);
  if (!reader.has_rotations())
    throw core::InputError(in, "/frames/rotations_6d",
                           "missing: BVH stores rotations, and this set holds joints only");
  const core::Skeleton& s = reader.skeleton();
  const int J = s.num_joints();
  std::vector<std::vector<int>> children(J);
  for (int j = 1; j < J; ++j) children[s.parents[j]].push_back(j);
  MakeEmptyFolder(out, "bvh");
  ExportReport report;
  for (int64_t i : picked) {
    const core::Sequence q = reader.ReadSequence(i);
    for (size_t p = 0; p < q.actors.size(); ++p) {
      const core::ActorMotion& a = q.actors[p];
      if (a.rotations_6d.size() != static_cast<size_t>(q.num_frames) * J * 6 ||
          a.rest_offsets.size() != static_cast<size_t>(J) * 3 ||
          a.root.size() != static_cast<size_t>(q.num_frames) * 3)
        throw core::InputError(in, "/frames/rotations_6d",
                               "sequence " + q.name + " actor " + std::to_string(p + 1) +
                                   " has no rotations, rest offsets or root");
      std::string text = "HIERARCHY\n";
      char line[256];
      // Depth-first from the root; `order` is the channel order of MOTION.
      std::vector<int> order;
      const auto indent = [](int depth) { return std::string(2 * depth, ' '); };
      std::function<void(int, int)> write = [&](int j, int depth) {
        const float* o = a.rest_offsets.data() + 3 * j;
        order.push_back(j);
        text += indent(depth) + (j == 0 ? "ROOT " : "JOINT ") + s.names[j] + "\n" + indent(depth) + "{\n";
        std::snprintf(line, sizeof(line), "%sOFFSET %.6f %.6f %.6f\n", indent(depth + 1).c_str(), o[0], o[1], o[2]);
        text += line;
        text += indent(depth + 1) +
                (j == 0 ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                        : "CHANNELS 3 Zrotation Xrotation Yrotation\n");
        if (children[j].empty()) {
          // End Site along the joint's own bone, half its length (2 cm where it has none).
          Eigen::Vector3d tip(o[0], o[1], o[2]);
          tip = tip.norm() > 1e-6 ? Eigen::Vector3d(0.5 * tip) : Eigen::Vector3d(0, 0.02, 0);
          std::snprintf(line, sizeof(line), "%sEnd Site\n%s{\n%sOFFSET %.6f %.6f %.6f\n%s}\n",
                        indent(depth + 1).c_str(), indent(depth + 1).c_str(), indent(depth + 2).c_str(),
                        tip.x(), tip.y(), tip.z(), indent(depth + 1).c_str());
          text += line;
        }
        for (int c : children[j]) write(c, depth + 1);
        text += indent(depth) + "}\n";
      };
      write(0, 0);
      std::snprintf(line, sizeof(line), "MOTION\nFrames: %d\nFrame Time: %.8f\n", q.num_frames,
                    1.0 / (q.fps > 0 ? q.fps : 30.0));
      text += line;
      const double kDeg = 57.29577951308232;
      std::vector<Eigen::Vector3d> previous(J, Eigen::Vector3d::Zero());
      for (int t = 0; t < q.num_frames; ++t) {
        const float* r = a.root.data() + 3 * t;
        std::snprintf(line, sizeof(line), "%.6f %.6f %.6f", r[0], r[1], r[2]);
        text += line;
        for (int j : order) {
          core::Sixd d;
          for (int k = 0; k < 6; ++k)
            d[k] = a.rotations_6d[(static_cast<size_t>(t) * J + j) * 6 + k];
          const Eigen::Matrix3d R = core::SixdToRotationMatrix(d);
          previous[j] = EulerZxyNear(R, previous[j]);
          std::snprintf(line, sizeof(line), " %.6f %.6f %.6f", previous[j][0] * kDeg,
                        previous[j][1] * kDeg, previous[j][2] * kDeg);
          text += line;
        }
        text += "\n";
      }
      const std::string file = (fs::path(out) / ActorFile(q.name, p, ".bvh")).string();
      core::WriteFileAtomic(file, reinterpret_cast<const uint8_t*>(text.data()), text.size());
      report.files += 1;
      report.bytes += static_cast<int64_t>(text.size());
    }
    report.sequences += 1;
    report.frames += q.num_frames;
  }
  return report;
}

std::vector<int> NtuFromSmpl(const core::Skeleton& skeleton, const std::string& source) {
  if (skeleton.topology == core::Topology::kNtu25)
    throw core::InputError(source, "/skeleton", "is ntu25 already: leave --joints out");
  // NTU (Kinect v2) joint -> SMPL-family joints by preference (the first the
  // topology has): the nearest anatomical match, not a fitted regressor.
  const std::vector<std::vector<const char*>> choice = {
      {"pelvis"}, {"spine2"}, {"neck"}, {"head"},
      {"left_shoulder"}, {"left_elbow"}, {"left_wrist"}, {"left_middle1", "left_hand", "left_wrist"},
      {"right_shoulder"}, {"right_elbow"}, {"right_wrist"},
      {"right_middle1", "right_hand", "right_wrist"},
      {"left_hip"}, {"left_knee"}, {"left_ankle"}, {"left_foot"},
      {"right_hip"}, {"right_knee"}, {"right_ankle"}, {"right_foot"},
      {"spine3"},
      {"left_middle3", "left_hand", "left_wrist"}, {"left_thumb3", "left_hand", "left_wrist"},
      {"right_middle3", "right_hand", "right_wrist"}, {"right_thumb3", "right_hand", "right_wrist"}};
  std::vector<int> out;
  for (const auto& names : choice) {
    int j = -1;
    for (const char* n : names)
      if ((j = skeleton.Find(n)) >= 0) break;
    if (j < 0)
      throw core::InputError(source, "/skeleton",
                             std::string("topology ") + skeleton.Id() + " has no joint '" + names[0] +
                                 "' for ntu25");
    out.push_back(j);
  }
  return out;
}

ExportReport ExportPyskl(const std::string& in, const std::string& out,
                         const ExportSelection& selection, const std::string& joints) {
  const formats::DatasetReader reader(in);
  const std::vector<int64_t> picked = SelectForExport(reader, selection);
  const core::Skeleton& s = reader.skeleton();
  const int J = s.num_joints();
  std::vector<int> pick;
  if (joints == "ntu25") {
    pick = NtuFromSmpl(s, in);
  } else if (joints.empty()) {
    for (int j = 0; j < J; ++j) pick.push_back(j);
  } else {
    throw core::UsageError("--joints: expected ntu25 or nothing, found '" + joints + "'");
  }
  const int V = static_cast<int>(pick.size());
  // pyskl's split names: xsub_train / xsub_val and so on.
  const auto split_key = [](const std::string& split) {
    const std::string name = split == "cross_subject" ? "xsub"
                             : split == "cross_setup" ? "xset"
                             : split == "cross_view"  ? "xview"
                                                      : split;
    return name;
  };
  std::map<std::string, formats::PickleValue> parts;
  formats::PickleValue annotations = formats::PickleValue::List();
  ExportReport report;
  for (int64_t i : picked) {
    const core::Sequence q = reader.ReadSequence(i);
    const int M = static_cast<int>(q.actors.size());
    std::vector<float> k(static_cast<size_t>(M) * q.num_frames * V * 3, 0.0f);
    for (int m = 0; m < M; ++m)
      for (int t = 0; t < q.num_frames; ++t)
        for (int v = 0; v < V; ++v)
          for (int c = 0; c < 3; ++c)
            k[((static_cast<size_t>(m) * q.num_frames + t) * V + v) * 3 + c] =
                q.actors[m].joints[(static_cast<size_t>(t) * J + pick[v]) * 3 + c];
    formats::PickleValue a = formats::PickleValue::Dict();
    a.Set(formats::PickleValue::String("frame_dir"), formats::PickleValue::String(q.name));
    a.Set(formats::PickleValue::String("label"), formats::PickleValue::Int(q.label));
    a.Set(formats::PickleValue::String("keypoint"),
          formats::PickleValue::Array(formats::NpyArray::FromFloat({M, q.num_frames, V, 3}, k)));
    a.Set(formats::PickleValue::String("total_frames"), formats::PickleValue::Int(q.num_frames));
    annotations.Append(std::move(a));
    for (const auto& [split, part] : q.splits) {
      if (part != 0 && part != 1) continue;
      const std::string key = split_key(split) + (part == 0 ? "_train" : "_val");
      auto it = parts.find(key);
      if (it == parts.end()) it = parts.emplace(key, formats::PickleValue::List()).first;
      it->second.Append(formats::PickleValue::String(q.name));
    }
    report.sequences += 1;
    report.frames += q.num_frames;
  }
  formats::PickleValue split = formats::PickleValue::Dict();
  for (auto& [key, names] : parts) split.Set(formats::PickleValue::String(key), std::move(names));
  formats::PickleValue root = formats::PickleValue::Dict();
  root.Set(formats::PickleValue::String("split"), std::move(split));
  root.Set(formats::PickleValue::String("annotations"), std::move(annotations));
  formats::WriteJoblib(out, root, formats::JoblibWriteOptions::PlainPickle());
  report.files = 1;
  report.bytes = static_cast<int64_t>(fs::file_size(out));
  return report;
}

}  // namespace dsag::prep
