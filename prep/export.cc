#include "prep/export.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/file_io.h"
#include "formats/dataset.h"
#include "formats/npy.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

std::vector<int64_t> SelectForExport(const std::string& path, const ExportSelection& selection) {
  const formats::DatasetReader reader(path);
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
  const std::vector<int64_t> picked = SelectForExport(in, selection);
  const formats::DatasetReader reader(in);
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
  const std::vector<int64_t> picked = SelectForExport(in, selection);
  const formats::DatasetReader reader(in);
  const core::Skeleton& s = reader.skeleton();
  // The 22 SMPL body joints lead every SMPL-family topology, in SMPL's order.
  if (s.topology == core::Topology::kNtu25)
    throw core::InputError(in, "/skeleton",
                           "topology ntu25 has no SMPL body joints: humanml3d needs smplh52, "
                           "smplx55 or smpl24");
  const int J = s.num_joints();
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw core::InputError(out, "", "exists and is not a folder (humanml3d writes a new folder)");
  if (fs::exists(out, ec) && !fs::is_empty(out, ec))
    throw core::InputError(out, "", "exists and is not empty (export writes a new folder)");
  fs::create_directories(out, ec);
  if (ec) throw core::InputError(out, "", "cannot create the folder: " + ec.message());
  std::string index = "file,name,actor,label,class_name,source_id,frames,fps\n";
  ExportReport report;
  for (int64_t i : picked) {
    const core::Sequence q = reader.ReadSequence(i);
    for (size_t p = 0; p < q.actors.size(); ++p) {
      std::vector<float> body(static_cast<size_t>(q.num_frames) * 22 * 3);
      for (int t = 0; t < q.num_frames; ++t)
        std::copy_n(q.actors[p].joints.begin() + static_cast<int64_t>(t) * J * 3, 22 * 3,
                    body.begin() + static_cast<int64_t>(t) * 22 * 3);
      std::string file = q.name + (p == 0 ? "" : "_actor" + std::to_string(p + 1)) + ".npy";
      for (char& c : file)
        if (c == '/' || c == '\\') c = '_';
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

}  // namespace dsag::prep
