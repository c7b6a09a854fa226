#include "formats/dataset.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <unordered_map>

#include "core/error.h"
#include "core/text.h"
#include "formats/hdf5_handle.h"

namespace dsag::formats {
namespace {

// Rows per chunk of the small per-sequence and per-class arrays.
constexpr int64_t kTableChunkRows = 4096;
// Frames are staged and read in blocks of about this many bytes.
constexpr int64_t kBlockBytes = int64_t{32} << 20;
// At most this many problems of one kind are listed per check.
constexpr int kMaxRepeats = 10;

constexpr const char* kProvenanceAttributes[] = {"dsag_version", "git_sha",     "command_line",
                                                 "config",       "created_utc", "source"};

std::string* ProvenanceField(core::Provenance* p, const std::string& name) {
  if (name == "dsag_version") return &p->dsag_version;
  if (name == "git_sha") return &p->git_sha;
  if (name == "command_line") return &p->command_line;
  if (name == "config") return &p->config_yaml;
  if (name == "created_utc") return &p->created_utc;
  return &p->source;
}

using internal::MessageOf;

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

bool IsIdentifier(const std::string& s) {
  if (s.empty()) return false;
  for (const char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return true;
}

bool IsFinite(float v) { return std::isfinite(v); }

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// ------------------------------------------------------------------ writing

std::string RandomSuffix() {
  std::random_device device;
  const uint64_t bits = (static_cast<uint64_t>(device()) << 32) ^ device();
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(bits));
  return text;
}

// Removes the temp file on every exit that did not commit it.
class TempFile {
 public:
  explicit TempFile(std::string path) : path_(std::move(path)) {}
  ~TempFile() {
    if (!committed_) {
      std::error_code ignored;
      std::filesystem::remove(path_, ignored);
    }
  }
  const std::string& path() const { return path_; }
  void Commit() { committed_ = true; }

 private:
  std::string path_;
  bool committed_ = false;
};

// Flushes a file (or folder) to the disk, so the rename publishes complete data.
void Sync(const std::string& path, const std::string& target) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    const int err = errno;
    if (fd >= 0) ::close(fd);
    core::ThrowSystemError(target, err, "cannot sync " + path);
  }
  ::close(fd);
}

// Everything but the frames, which CheckStreamed checks sequence by
// sequence as they are written.
void CheckWritable(const std::string& path, const core::Dataset& d) {
  auto fail = [&](const std::string& field, const std::string& message) {
    throw core::InputError(path, field, "cannot write: " + message);
  };
  if (const std::string e = core::CheckSkeleton(d.skeleton); !e.empty()) fail("skeleton", e);
  if (const std::string e = core::CheckDataset(d, /*metadata_only=*/true); !e.empty())
    fail("dataset", e);
  // The reader rebuilds the skeleton from its topology id, so it must match.
  core::Skeleton reference;
  try {
    reference = core::SkeletonFromId(d.skeleton.Id());
  } catch (const core::UsageError& e) {
    fail("skeleton", e.what());
  }
  if (reference.names != d.skeleton.names || reference.parents != d.skeleton.parents)
    fail("skeleton", "names or parents differ from topology " + d.skeleton.Id());
  if (d.provenance.source.empty()) fail("provenance.source", "is empty");
  auto utf8 = [&](const std::string& field, const std::string& text) {
    if (!core::IsValidUtf8(text))
      fail(field, core::QuoteForError(text) +
                      " is not valid UTF-8 (core::EscapeInvalidUtf8 makes it so)");
  };
  for (const auto& c : d.class_names) utf8("classes", c);
  for (const auto& r : d.rejects) {
    utf8("rejects", r.name);
    utf8("rejects", r.reason);
    utf8("rejects", r.detail);
  }
  std::set<std::string> names;
  for (const auto& s : d.sequences) {
    utf8("sequences", s.name);
    if (s.name.empty()) fail("sequences", "a sequence has an empty name");
    if (!names.insert(s.name).second) fail("sequences", "name " + Quote(s.name) + " repeats");
    for (const auto& [split, value] : s.splits) {
      if (!IsIdentifier(split))
        fail("splits", "split name " + Quote(split) + " is not [A-Za-z0-9_]+");
      if (value > 1)
        fail("splits", "sequence " + Quote(s.name) + " split " + Quote(split) + " is " +
                           std::to_string(value) + ", expected 0 (train) or 1 (test)");
    }
    for (const auto& [key, value] : s.columns)
      if (!(StartsWith(key, "refine_") || StartsWith(key, "filter_")) || !IsIdentifier(key))
        fail("columns", "column " + Quote(key) + " must be refine_* or filter_* of [A-Za-z0-9_]");
  }
}

bool HasRotations(const core::Dataset& d) {
  for (const auto& s : d.sequences)
    for (const auto& a : s.actors)
      if (!a.rotations_6d.empty()) return true;
  return false;
}

// Checks that a streamed sequence is the one the metadata announced.
void CheckStreamed(const std::string& path, const core::Dataset& meta, int64_t index,
                   bool has_rotations, const core::Sequence& s) {
  const core::Sequence& m = meta.sequences[index];
  auto fail = [&](const std::string& message) {
    throw core::InputError(path, "sequences[" + std::to_string(index) + "]",
                           "cannot write: " + message);
  };
  if (s.name != m.name || s.num_frames != m.num_frames || s.actors.size() != m.actors.size())
    fail("the sequence given (" + Quote(s.name) + ", " + std::to_string(s.num_frames) +
         " frames, " + std::to_string(s.actors.size()) + " actors) is not the one announced (" +
         Quote(m.name) + ", " + std::to_string(m.num_frames) + " frames, " +
         std::to_string(m.actors.size()) + " actors)");
  if (const std::string e = core::CheckSequence(meta.skeleton, meta.class_names.size(), s);
      !e.empty())
    fail(e);
  for (const auto& a : s.actors)
    if (a.rotations_6d.empty() == has_rotations)
      fail("sequence " + Quote(s.name) +
           (has_rotations ? " has no rotations_6d while others have them (all or none)"
                          : " has rotations_6d the file was announced without"));
}

void WriteContents(h5::File& file, const std::string& path, const core::Dataset& d, bool rotations,
                   const SequenceSource& source, const DatasetWriteOptions& options) {
  h5::ArrayLayout table;
  table.chunk_rows = kTableChunkRows;
  table.shuffle = options.shuffle;
  table.deflate_level = options.deflate_level;
  table.fletcher32 = options.fletcher32;
  h5::ArrayLayout frames = table;
  frames.chunk_rows = options.chunk_frames;

  const int64_t N = static_cast<int64_t>(d.sequences.size());
  const int64_t P = d.MaxActors();
  const int64_t J = d.skeleton.num_joints();
  const int64_t F = d.TotalFrames();
  const int64_t C = static_cast<int64_t>(d.class_names.size());

  file.SetStringAttribute("/", "format", kDatasetFormat);
  file.SetIntAttribute("/", "format_version", kDatasetFormatVersion);
  core::Provenance provenance = d.provenance;
  for (const char* name : kProvenanceAttributes)
    file.SetStringAttribute("/", name, *ProvenanceField(&provenance, name));

  file.CreateGroup("/skeleton");
  file.SetStringAttribute("/skeleton", "topology", d.skeleton.Id());
  h5::WriteStringArray(file, "/skeleton/names", d.skeleton.names, table);
  h5::WriteArray<int32_t>(
      file, "/skeleton/parents", {J},
      std::vector<int32_t>(d.skeleton.parents.begin(), d.skeleton.parents.end()), table);

  file.CreateGroup("/classes");
  h5::WriteStringArray(file, "/classes/names", d.class_names, table);
  h5::WriteArray<int32_t>(
      file, "/classes/source_ids", {C},
      std::vector<int32_t>(d.class_source_ids.begin(), d.class_source_ids.end()), table);

  // The per-sequence table.
  file.CreateGroup("/sequences");
  std::vector<std::string> names;
  std::vector<int32_t> label, num_actors, num_frames, setup, camera, performer, replication;
  std::vector<int64_t> frame_offset;
  std::vector<double> fps;
  std::set<std::string> split_names, column_names;
  std::vector<float> rest(static_cast<size_t>(N * P * J * 3), 0.0f);
  int64_t offset = 0;
  for (int64_t i = 0; i < N; ++i) {
    const core::Sequence& s = d.sequences[i];
    names.push_back(s.name);
    label.push_back(s.label);
    num_actors.push_back(static_cast<int32_t>(s.actors.size()));
    num_frames.push_back(s.num_frames);
    frame_offset.push_back(offset);
    offset += s.num_frames;
    fps.push_back(s.fps);
    setup.push_back(s.setup);
    camera.push_back(s.camera);
    performer.push_back(s.performer);
    replication.push_back(s.replication);
    for (const auto& kv : s.splits) split_names.insert(kv.first);
    for (const auto& kv : s.columns) column_names.insert(kv.first);
    for (size_t p = 0; p < s.actors.size(); ++p)
      std::copy(s.actors[p].rest_offsets.begin(), s.actors[p].rest_offsets.end(),
                rest.begin() + (i * P + static_cast<int64_t>(p)) * J * 3);
  }
  h5::WriteStringArray(file, "/sequences/name", names, table);
  h5::WriteArray<int32_t>(file, "/sequences/label", {N}, label, table);
  h5::WriteArray<int32_t>(file, "/sequences/num_actors", {N}, num_actors, table);
  h5::WriteArray<int32_t>(file, "/sequences/num_frames", {N}, num_frames, table);
  h5::WriteArray<int64_t>(file, "/sequences/frame_offset", {N}, frame_offset, table);
  h5::WriteArray<double>(file, "/sequences/fps", {N}, fps, table);
  h5::WriteArray<int32_t>(file, "/sequences/setup", {N}, setup, table);
  h5::WriteArray<int32_t>(file, "/sequences/camera", {N}, camera, table);
  h5::WriteArray<int32_t>(file, "/sequences/performer", {N}, performer, table);
  h5::WriteArray<int32_t>(file, "/sequences/replication", {N}, replication, table);
  h5::ArrayLayout rest_layout = table;
  rest_layout.chunk_rows = 256;
  h5::WriteArray<float>(file, "/sequences/rest_offsets", {N, P, J, 3}, rest, rest_layout);
  for (const std::string& split : split_names) {
    std::vector<uint8_t> values;
    for (const auto& s : d.sequences) {
      const auto it = s.splits.find(split);
      values.push_back(it == s.splits.end() ? kSplitUnassigned : it->second);
    }
    h5::WriteArray<uint8_t>(file, "/sequences/split_" + split, {N}, values, table);
  }
  for (const std::string& column : column_names) {
    if (const std::vector<ColumnCode>* codes = ColumnCodes(column)) {
      // A code: int32 and its names, so h5py users need not read refiner.h.
      std::vector<int32_t> values;
      for (const auto& s : d.sequences) {
        const auto it = s.columns.find(column);
        values.push_back(it == s.columns.end() || !std::isfinite(it->second)
                             ? kMissingCode
                             : static_cast<int32_t>(std::lround(it->second)));
      }
      h5::WriteArray<int32_t>(file, "/sequences/" + column, {N}, values, table);
      std::string names;
      for (const ColumnCode& c : *codes)
        names += (names.empty() ? "" : ";") + std::to_string(c.value) + "=" + c.name;
      file.SetStringAttribute("/sequences/" + column, "codes", names);
      file.SetIntAttribute("/sequences/" + column, "missing", kMissingCode);
      continue;
    }
    std::vector<double> values;
    for (const auto& s : d.sequences) {
      const auto it = s.columns.find(column);
      values.push_back(it == s.columns.end() ? std::numeric_limits<double>::quiet_NaN()
                                             : it->second);
    }
    h5::WriteArray<double>(file, "/sequences/" + column, {N}, values, table);
  }

  // The frames of every sequence, back to back, staged in chunk-aligned
  // blocks so HDF5 writes whole chunks and never reads one back.
  file.CreateGroup("/frames");
  h5::Array joints = h5::Array::Create<float>(file, "/frames/joints", {F, P, J, 3}, frames);
  h5::Array root = h5::Array::Create<float>(file, "/frames/root", {F, P, 3}, frames);
  h5::Array valid = h5::Array::Create<uint8_t>(file, "/frames/valid", {F, P}, frames);
  std::optional<h5::Array> rot;
  if (rotations) rot = h5::Array::Create<float>(file, "/frames/rotations_6d", {F, P, J, 6}, frames);

  const int64_t chunk_rows = joints.info().chunk.empty() ? 1 : joints.info().chunk[0];
  const int64_t frame_bytes = P * (J * 3 * 4 + 3 * 4 + 1 + (rotations ? J * 6 * 4 : 0));
  // Whole chunks of about kBlockBytes, but never more than the file holds: a
  // small file (a prep journal entry) must not stage and zero a full block.
  const int64_t block_rows =
      chunk_rows *
      std::min(std::max<int64_t>(1, kBlockBytes / std::max<int64_t>(1, chunk_rows * frame_bytes)),
               std::max<int64_t>(1, (F + chunk_rows - 1) / chunk_rows));
  std::vector<float> bj, br, bq;
  std::vector<uint8_t> bv;
  int64_t block_begin = 0, filled = 0;
  auto reset = [&] {
    bj.assign(static_cast<size_t>(block_rows * P * J * 3), 0.0f);
    br.assign(static_cast<size_t>(block_rows * P * 3), 0.0f);
    bv.assign(static_cast<size_t>(block_rows * P), 0);
    if (rotations) bq.assign(static_cast<size_t>(block_rows * P * J * 6), 0.0f);
  };
  auto flush = [&] {
    if (filled == 0) return;
    joints.WriteRows<float>(block_begin, filled, bj.data());
    root.WriteRows<float>(block_begin, filled, br.data());
    valid.WriteRows<uint8_t>(block_begin, filled, bv.data());
    if (rotations) rot->WriteRows<float>(block_begin, filled, bq.data());
    block_begin += filled;
    filled = 0;
    reset();
  };
  reset();
  for (int64_t i = 0; i < N; ++i) {
    const core::Sequence& s = source(i);
    CheckStreamed(path, d, i, rotations, s);
    for (int64_t t = 0; t < s.num_frames; ++t) {
      if (filled == block_rows) flush();
      for (size_t p = 0; p < s.actors.size(); ++p) {
        const core::ActorMotion& a = s.actors[p];
        const int64_t slot = filled * P + static_cast<int64_t>(p);
        std::copy_n(a.joints.begin() + t * J * 3, J * 3, bj.begin() + slot * J * 3);
        std::copy_n(a.root.begin() + t * 3, 3, br.begin() + slot * 3);
        bv[slot] = a.valid[t];
        if (rotations)
          std::copy_n(a.rotations_6d.begin() + t * J * 6, J * 6, bq.begin() + slot * J * 6);
      }
      ++filled;
    }
  }
  flush();

  file.CreateGroup("/rejects");
  std::vector<std::string> reject_names, reasons, details;
  for (const auto& r : d.rejects) {
    reject_names.push_back(r.name);
    reasons.push_back(r.reason);
    details.push_back(r.detail);
  }
  h5::WriteStringArray(file, "/rejects/name", reject_names, table);
  h5::WriteStringArray(file, "/rejects/reason", reasons, table);
  h5::WriteStringArray(file, "/rejects/detail", details, table);
}

// ------------------------------------------------------------------ metadata

enum class Want { kInteger, kFloat, kString };

struct Dim {
  const char* name;  // Symbol ("N", "F", ...) or "" for a fixed size.
  int64_t size;      // -1: any (the caller learns it from the file).
};

std::string Expected(Want want, const std::vector<Dim>& dims) {
  std::string out = want == Want::kInteger ? "integers"
                    : want == Want::kFloat ? "floats"
                                           : "strings";
  out += " (";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) out += ", ";
    if (*dims[i].name) {
      out += dims[i].name;
      if (dims[i].size >= 0) out += "=" + std::to_string(dims[i].size);
    } else {
      out += std::to_string(dims[i].size);
    }
  }
  if (dims.size() == 1) out += ",";
  return out + ")";
}

class Loader {
 public:
  Loader(const h5::File& file, std::vector<internal::Problem>* problems)
      : file_(file), problems_(problems) {}

  void Add(const std::string& object, const std::string& message) {
    problems_->push_back({object, message});
  }
  // Adds a problem of a kind that may repeat per sequence, listing at most a few.
  void AddRepeated(const std::string& key, const std::string& object, const std::string& message) {
    const int n = ++repeats_[key];
    if (n <= kMaxRepeats) Add(object, message);
    if (n == kMaxRepeats + 1) Add(object, "(further problems of this kind are not listed)");
  }

  bool StringAttribute(const std::string& object, const std::string& name, std::string* out) {
    try {
      *out = file_.StringAttribute(object, name);
      if (!core::IsValidUtf8(*out)) {
        Add(object, "attribute '" + name + "' " + core::QuoteForError(*out) + " is not valid UTF-8");
        return false;
      }
      return true;
    } catch (const core::InputError& e) {
      Add(object, MessageOf(e));
      return false;
    }
  }
  bool IntAttribute(const std::string& object, const std::string& name, int64_t* out) {
    try {
      *out = file_.IntAttribute(object, name);
      return true;
    } catch (const core::InputError& e) {
      Add(object, MessageOf(e));
      return false;
    }
  }

  // Opens `path` and checks its element class and shape; nullopt (with a
  // problem recorded) when it is missing or different.
  std::optional<h5::Array> Expect(const std::string& path, Want want,
                                  const std::vector<Dim>& dims) {
    try {
      h5::Array array = h5::Array::Open(file_, path);
      const h5::ArrayInfo& info = array.info();
      bool ok = info.dims.size() == dims.size();
      for (size_t i = 0; ok && i < dims.size(); ++i)
        ok = dims[i].size < 0 || dims[i].size == info.dims[i];
      switch (want) {
        case Want::kInteger:
          ok &= info.type_class == h5::TypeClass::kInteger;
          break;
        case Want::kFloat:
          ok &= info.type_class == h5::TypeClass::kFloat;
          break;
        case Want::kString:
          ok &= info.type_class == h5::TypeClass::kString && info.variable_string;
          break;
      }
      if (!ok) {
        Add(path, "expected " + Expected(want, dims) + ", found " + info.Describe());
        return std::nullopt;
      }
      return array;
    } catch (const core::InputError& e) {
      Add(path, MessageOf(e));
      return std::nullopt;
    }
  }

  template <typename T>
  std::optional<std::vector<T>> Read(const std::optional<h5::Array>& array) {
    if (!array) return std::nullopt;
    try {
      return array->ReadAll<T>();
    } catch (const core::InputError& e) {
      Add(array->path(), MessageOf(e));
      return std::nullopt;
    }
  }
  std::optional<std::vector<std::string>> ReadStrings(const std::optional<h5::Array>& array) {
    if (!array) return std::nullopt;
    try {
      std::vector<std::string> strings = array->ReadStrings();
      // h5py's .asstr() and JSON need UTF-8; the writer stores nothing else.
      for (size_t i = 0; i < strings.size(); ++i)
        if (!core::IsValidUtf8(strings[i])) {
          Add(array->path(), "entry " + std::to_string(i) + " " + core::QuoteForError(strings[i]) +
                                 " is not valid UTF-8");
          break;
        }
      return strings;
    } catch (const core::InputError& e) {
      Add(array->path(), MessageOf(e));
      return std::nullopt;
    }
  }
  // Expect + read of a 1-D column of `rows` rows.
  std::optional<std::vector<int64_t>> Ints(const std::string& path, const char* symbol,
                                           int64_t rows) {
    return Read<int64_t>(Expect(path, Want::kInteger, {{symbol, rows}}));
  }
  std::optional<std::vector<double>> Floats(const std::string& path, const char* symbol,
                                            int64_t rows) {
    return Read<double>(Expect(path, Want::kFloat, {{symbol, rows}}));
  }
  std::optional<std::vector<std::string>> Strings(const std::string& path, const char* symbol,
                                                  int64_t rows) {
    return ReadStrings(Expect(path, Want::kString, {{symbol, rows}}));
  }

  const h5::File& file() const { return file_; }

 private:
  const h5::File& file_;
  std::vector<internal::Problem>* problems_;
  std::unordered_map<std::string, int> repeats_;
};

std::string SequenceLabel(int64_t i, const std::vector<std::string>& names) {
  return "sequence " + std::to_string(i) + " " + Quote(names[i]);
}

}  // namespace

const std::vector<ColumnCode>* ColumnCodes(const std::string& column) {
  // The codes refine/refiner.cc writes (tests/refine keeps the two equal).
  static const std::vector<ColumnCode> method = {
      {0, "none"}, {1, "ceres"}, {2, "savgol"}, {3, "one-euro"}};
  static const std::vector<ColumnCode> status = {{0, "ok"},        {1, "not_converged"},
                                                 {2, "failed"},    {3, "too_short"},
                                                 {4, "empty"},     {5, "unrefined"}};
  static const std::vector<ColumnCode> termination = {
      {-1, "not_solved"}, {0, "convergence"}, {1, "no_convergence"}, {2, "failure"}};
  if (column == "refine_method") return &method;
  if (column == "refine_status") return &status;
  // refine_p<k>_status / refine_p<k>_termination
  if (column.rfind("refine_p", 0) == 0) {
    size_t i = 8;
    while (i < column.size() && std::isdigit(static_cast<unsigned char>(column[i]))) ++i;
    if (i > 8 && i < column.size()) {
      const std::string rest = column.substr(i);
      if (rest == "_status") return &status;
      if (rest == "_termination") return &termination;
    }
  }
  return nullptr;
}

std::string DatasetWriteOptions::Check() const {
  if (chunk_frames < 1 || chunk_frames > (int64_t{1} << 20))
    return "chunk_frames must be in [1, 1048576], got " + std::to_string(chunk_frames);
  if (deflate_level < 0 || deflate_level > 9)
    return "deflate_level must be in [0, 9], got " + std::to_string(deflate_level);
  return "";
}

void WriteDatasetStreaming(const std::string& path, const core::Dataset& metadata,
                           bool has_rotations, const SequenceSource& source,
                           const DatasetWriteOptions& options) {
  if (const std::string e = options.Check(); !e.empty())
    throw core::UsageError("DatasetWriteOptions: " + e);
  CheckWritable(path, metadata);
  TempFile temp(path + ".tmp-" + RandomSuffix());
  try {
    h5::File file = h5::File::Create(temp.path());
    WriteContents(file, path, metadata, has_rotations, source, options);
    file.Close();
  } catch (const core::EnvironmentError& e) {
    // Name the file the user asked for; the temp file is removed.
    throw core::EnvironmentError(path, e.error_number(), "writing " + temp.path());
  }
  Sync(temp.path(), path);
  const ValidationReport report = ValidateDataset(temp.path());
  if (!report.ok)
    throw std::runtime_error("internal error: the file written for " + path +
                             " does not validate: " + report.Summary());
  if (std::rename(temp.path().c_str(), path.c_str()) != 0)
    throw core::InputError(path, "",
                           "cannot rename " + temp.path() + " over it: " + std::strerror(errno));
  temp.Commit();
  const std::filesystem::path folder = std::filesystem::absolute(path).parent_path();
  Sync(folder.string(), path);
}

void WriteDataset(const std::string& path, const core::Dataset& dataset,
                  const DatasetWriteOptions& options) {
  // The streamed write checks every sequence as it goes (rotations all or
  // none included: a sequence without them fails against HasRotations).
  WriteDatasetStreaming(
      path, dataset, HasRotations(dataset),
      [&](int64_t i) -> const core::Sequence& { return dataset.sequences[i]; }, options);
}

namespace internal {

std::string MessageOf(const core::InputError& error) {
  std::string prefix = error.source() + ": ";
  if (!error.field().empty()) prefix += error.field() + ": ";
  const std::string what = error.what();
  return what.compare(0, prefix.size(), prefix) == 0 ? what.substr(prefix.size()) : what;
}

bool LoadMetadata(const h5::File& file, Metadata* meta, std::vector<Problem>* problems) {
  const size_t before = problems->size();
  Loader loader(file, problems);
  core::Dataset& d = meta->dataset;
  d = core::Dataset();

  // Root attributes: which file this is, then its provenance.
  std::string format;
  if (!loader.StringAttribute("/", "format", &format)) return false;
  if (format != kDatasetFormat) {
    loader.Add("/", "attribute 'format' is " + Quote(format) + ", expected 'dsag-dataset'");
    return false;
  }
  int64_t version = 0;
  if (!loader.IntAttribute("/", "format_version", &version)) return false;
  if (version < kOldestDatasetFormatVersion || version > kDatasetFormatVersion) {
    loader.Add("/", "format_version " + std::to_string(version) +
                        " is not supported (this build reads " +
                        std::to_string(kOldestDatasetFormatVersion) + " to " +
                        std::to_string(kDatasetFormatVersion) + ")");
    return false;
  }
  meta->version_ok = true;
  for (const char* name : kProvenanceAttributes)
    loader.StringAttribute("/", name, ProvenanceField(&d.provenance, name));

  // Skeleton: the file's names and parents must be its topology's.
  auto joint_names = loader.Strings("/skeleton/names", "J", -1);
  const int64_t J = joint_names ? static_cast<int64_t>(joint_names->size()) : -1;
  auto parents = J >= 0 ? loader.Ints("/skeleton/parents", "J", J) : std::nullopt;
  std::string topology;
  const bool has_topology = loader.StringAttribute("/skeleton", "topology", &topology);
  if (joint_names && parents) {
    core::Skeleton from_file;
    from_file.names = *joint_names;
    for (const int64_t p : *parents)
      from_file.parents.push_back(
          static_cast<int>(std::clamp<int64_t>(p, -2, std::numeric_limits<int>::max())));
    // Every index in range first: core::CheckSkeleton walks parent chains
    // and would index with an out-of-range parent met on the way.
    std::string range_problem;
    for (int64_t j = 0; j < J && range_problem.empty(); ++j) {
      const int64_t p = (*parents)[j];
      if (j == 0 ? p != -1 : (p < 0 || p >= J))
        range_problem = "joint " + std::to_string(j) + " has parent " + std::to_string(p) +
                        (j == 0 ? ", expected -1 (the root)" : ", outside [0, J)");
    }
    if (!range_problem.empty())
      loader.Add("/skeleton/parents", "the skeleton is not a tree: " + range_problem);
    else if (const std::string e = core::CheckSkeleton(from_file); !e.empty())
      loader.Add("/skeleton/parents", "the skeleton is not a tree: " + e);
    if (has_topology) {
      try {
        core::Skeleton reference = core::SkeletonFromId(topology);
        if (reference.names != from_file.names || reference.parents != from_file.parents) {
          std::string detail = "has " + std::to_string(J) + " joints";
          for (int64_t j = 0; j < std::min<int64_t>(J, reference.num_joints()); ++j) {
            if (reference.names[j] != from_file.names[j] ||
                reference.parents[j] != from_file.parents[j]) {
              detail = "joint " + std::to_string(j) + " is " + Quote(from_file.names[j]) +
                       " with parent " + std::to_string(from_file.parents[j]);
              break;
            }
          }
          loader.Add("/skeleton", "names/parents differ from topology " + Quote(topology) + ": " +
                                      detail + ", the topology has " +
                                      std::to_string(reference.num_joints()) + " joints");
        } else {
          d.skeleton = std::move(reference);
        }
      } catch (const core::UsageError& e) {
        loader.Add("/skeleton", std::string("attribute 'topology': ") + e.what());
      }
    }
  }

  // Classes.
  auto class_names = loader.Strings("/classes/names", "C", -1);
  const int64_t C = class_names ? static_cast<int64_t>(class_names->size()) : -1;
  auto source_ids = C >= 0 ? loader.Ints("/classes/source_ids", "C", C) : std::nullopt;

  // The per-sequence table.
  auto names = loader.Strings("/sequences/name", "N", -1);
  const int64_t N = names ? static_cast<int64_t>(names->size()) : -1;
  std::optional<std::vector<int64_t>> label, num_actors, num_frames, frame_offset, setup, camera,
      performer, replication;
  std::optional<std::vector<double>> fps;
  if (N >= 0) {
    label = loader.Ints("/sequences/label", "N", N);
    num_actors = loader.Ints("/sequences/num_actors", "N", N);
    num_frames = loader.Ints("/sequences/num_frames", "N", N);
    frame_offset = loader.Ints("/sequences/frame_offset", "N", N);
    fps = loader.Floats("/sequences/fps", "N", N);
    setup = loader.Ints("/sequences/setup", "N", N);
    camera = loader.Ints("/sequences/camera", "N", N);
    performer = loader.Ints("/sequences/performer", "N", N);
    replication = loader.Ints("/sequences/replication", "N", N);
  }

  // /frames shapes give F and P.
  int64_t F = -1, P = -1;
  const auto joints =
      loader.Expect("/frames/joints", Want::kFloat, {{"F", -1}, {"P", -1}, {"J", J}, {"", 3}});
  if (joints) {
    F = joints->info().dims[0];
    P = joints->info().dims[1];
    if (P < 1) {
      loader.Add("/frames/joints", "has no actor slots (P = 0)");
      P = -1;
    }
  }
  const bool frames_ok = joints && P >= 1;
  bool shapes_ok = frames_ok;
  if (frames_ok) {
    shapes_ok &=
        loader.Expect("/frames/root", Want::kFloat, {{"F", F}, {"P", P}, {"", 3}}).has_value();
    shapes_ok &= loader.Expect("/frames/valid", Want::kInteger, {{"F", F}, {"P", P}}).has_value();
    const h5::ObjectKind rot = file.Kind("/frames/rotations_6d");
    meta->has_rotations = rot != h5::ObjectKind::kMissing;
    if (meta->has_rotations)
      shapes_ok &=
          loader
              .Expect("/frames/rotations_6d", Want::kFloat, {{"F", F}, {"P", P}, {"J", J}, {"", 6}})
              .has_value();
  }
  std::optional<std::vector<float>> rest;
  if (N >= 0 && frames_ok && J >= 0) {
    rest = loader.Read<float>(loader.Expect("/sequences/rest_offsets", Want::kFloat,
                                            {{"N", N}, {"P", P}, {"J", J}, {"", 3}}));
    if (rest) {
      for (size_t k = 0; k < rest->size(); ++k) {
        if (!IsFinite((*rest)[k])) {
          const int64_t row = static_cast<int64_t>(k) / (J * 3);
          loader.AddRepeated("rest", "/sequences/rest_offsets",
                             "non-finite value at " + SequenceLabel(row / P, *names) + " actor " +
                                 std::to_string(row % P));
        }
      }
    }
  }

  // Optional per-sequence columns: splits and refine_/filter_ measurements.
  std::map<std::string, std::vector<int64_t>> splits;
  std::map<std::string, std::vector<double>> columns;
  if (N >= 0 && file.Kind("/sequences") == h5::ObjectKind::kGroup) {
    std::vector<std::string> members;
    try {
      members = file.Children("/sequences");
    } catch (const core::InputError& e) {
      loader.Add("/sequences", MessageOf(e));
    }
    for (const std::string& member : members) {
      const std::string path = "/sequences/" + member;
      if (StartsWith(member, "split_")) {
        auto values = loader.Ints(path, "N", N);
        if (!values) continue;
        for (int64_t i = 0; i < N; ++i) {
          const int64_t v = (*values)[i];
          if (v != 0 && v != 1 && v != kSplitUnassigned)
            loader.AddRepeated(path, path,
                               SequenceLabel(i, *names) + " has " + std::to_string(v) +
                                   ", expected 0 (train), 1 (test) or 255 (unassigned)");
        }
        splits[member.substr(6)] = std::move(*values);
      } else if (StartsWith(member, "refine_") || StartsWith(member, "filter_")) {
        if (version >= 2 && ColumnCodes(member) != nullptr) {
          // Format 2: an int32 code, kMissingCode where a sequence has none.
          if (auto codes = loader.Ints(path, "N", N)) {
            std::vector<double> values(codes->size());
            for (size_t i = 0; i < codes->size(); ++i)
              values[i] = (*codes)[i] == kMissingCode ? std::numeric_limits<double>::quiet_NaN()
                                                      : static_cast<double>((*codes)[i]);
            columns[member] = std::move(values);
          }
        } else if (auto values = loader.Floats(path, "N", N)) {
          columns[member] = std::move(*values);
        }
      }
    }
  }

  // Rejects.
  auto reject_names = loader.Strings("/rejects/name", "R", -1);
  if (reject_names) {
    const int64_t R = static_cast<int64_t>(reject_names->size());
    auto reasons = loader.Strings("/rejects/reason", "R", R);
    auto details = loader.Strings("/rejects/detail", "R", R);
    if (reasons && details)
      for (int64_t r = 0; r < R; ++r)
        d.rejects.push_back({(*reject_names)[r], (*reasons)[r], (*details)[r]});
  }
  if (class_names && source_ids) {
    d.class_names = *class_names;
    for (const int64_t id : *source_ids)
      d.class_source_ids.push_back(static_cast<int>(std::clamp<int64_t>(
          id, std::numeric_limits<int>::min(), std::numeric_limits<int>::max())));
  }

  // The index: every sequence inside /frames, contiguous and in order.
  const bool table_ok = N >= 0 && label && num_actors && num_frames && frame_offset && fps &&
                        setup && camera && performer && replication && rest;
  if (!table_ok || !shapes_ok) return false;
  const size_t index_before = problems->size();
  std::unordered_map<std::string, int64_t> seen;
  int64_t expected = 0;
  constexpr int64_t kIntMax = std::numeric_limits<int32_t>::max();
  for (int64_t i = 0; i < N; ++i) {
    const std::string who = SequenceLabel(i, *names);
    const int64_t nf = (*num_frames)[i], off = (*frame_offset)[i];
    if (const auto [it, inserted] = seen.emplace((*names)[i], i); !inserted)
      loader.AddRepeated("name", "/sequences/name",
                         who + " repeats the name of sequence " + std::to_string(it->second));
    if (nf < 1 || nf > kIntMax)
      loader.AddRepeated("num_frames", "/sequences/num_frames",
                         who + " has num_frames " + std::to_string(nf) + ", expected >= 1");
    if (off < 0) {
      loader.AddRepeated("offset", "/sequences/frame_offset",
                         who + " has a negative frame_offset " + std::to_string(off));
    } else if (nf >= 1 && off > F - nf) {
      loader.AddRepeated("offset", "/sequences/frame_offset",
                         who + ": frame_offset " + std::to_string(off) + " + num_frames " +
                             std::to_string(nf) + " is an index that points past /frames (" +
                             std::to_string(F) + " rows)");
    } else if (off != expected) {
      loader.AddRepeated("contiguous", "/sequences/frame_offset",
                         who + " starts at frame " + std::to_string(off) + ", expected " +
                             std::to_string(expected) +
                             " (sequences are contiguous and in order, without overlap)");
    }
    if (nf >= 1 && off >= 0) expected = off + std::min(nf, kIntMax);
    const int64_t lab = (*label)[i], actors = (*num_actors)[i];
    if (lab < 0 || (C >= 0 && lab >= C))
      loader.AddRepeated("label", "/sequences/label",
                         who + " has label " + std::to_string(lab) + " outside [0, " +
                             std::to_string(std::max<int64_t>(C, 0)) + ")");
    if (actors < 1 || actors > P)
      loader.AddRepeated("num_actors", "/sequences/num_actors",
                         who + " has num_actors " + std::to_string(actors) + " outside [1, " +
                             std::to_string(P) + "]");
    const double rate = (*fps)[i];
    if (!(std::isfinite(rate) && rate > 0))
      loader.AddRepeated("fps", "/sequences/fps",
                         who + " has fps " + std::to_string(rate) + ", expected a positive number");
    for (const auto* column : {&setup, &camera, &performer, &replication}) {
      const int64_t v = (**column)[i];
      if (v < -1 || v > kIntMax)
        loader.AddRepeated("ids", "/sequences",
                           who + " has an id " + std::to_string(v) + " outside [-1, 2^31)");
    }
  }
  if (problems->size() == index_before && expected != F)
    loader.Add("/frames", "has " + std::to_string(F) + " rows but the sequences cover " +
                              std::to_string(expected));
  meta->index_ok = problems->size() == index_before;
  if (!meta->index_ok) return false;
  meta->total_frames = F;
  meta->max_actors = static_cast<int>(P);
  meta->frame_offsets = *frame_offset;
  d.sequences.resize(static_cast<size_t>(N));
  for (int64_t i = 0; i < N; ++i) {
    core::Sequence& s = d.sequences[i];
    s.name = (*names)[i];
    s.label = static_cast<int>((*label)[i]);
    s.num_frames = static_cast<int>((*num_frames)[i]);
    s.fps = (*fps)[i];
    s.setup = static_cast<int>((*setup)[i]);
    s.camera = static_cast<int>((*camera)[i]);
    s.performer = static_cast<int>((*performer)[i]);
    s.replication = static_cast<int>((*replication)[i]);
    for (const auto& [split, values] : splits)
      if (values[i] != kSplitUnassigned) s.splits[split] = static_cast<uint8_t>(values[i]);
    for (const auto& [column, values] : columns)
      if (!std::isnan(values[i])) s.columns[column] = values[i];
    s.actors.resize(static_cast<size_t>((*num_actors)[i]));
    for (int64_t p = 0; p < static_cast<int64_t>(s.actors.size()); ++p) {
      const auto begin = rest->begin() + (i * P + p) * J * 3;
      s.actors[p].rest_offsets.assign(begin, begin + J * 3);
    }
  }
  return problems->size() == before;
}

}  // namespace internal

// ------------------------------------------------------------------ reader

namespace {

// Rows [begin, begin + rows) of every /frames array, frame-major (row, slot, ...).
struct FrameBlock {
  int64_t begin = 0;
  std::vector<float> joints, root, rotations;
  std::vector<uint8_t> valid;
};

// Throws InputError at the first non-finite value of a (rows, P, width) block.
void CheckFinite(const std::string& source, const std::string& object,
                 const std::vector<float>& values, int64_t first_row, int64_t P, int64_t width) {
  // A branch-free test first (exponent bits all set), in fixed blocks the
  // compiler vectorises; the slow search runs only when something is wrong.
  const auto non_finite = [](const float* v) {
    uint32_t bits;
    std::memcpy(&bits, v, sizeof(bits));
    return ((bits & 0x7f800000u) + 0x00800000u) >> 31;
  };
  uint32_t bad = 0;
  const float* v = values.data();
  const size_t n = values.size();
  size_t k = 0;
  for (; k + 64 <= n; k += 64)
    for (size_t i = 0; i < 64; ++i) bad |= non_finite(v + k + i);
  for (; k < n; ++k) bad |= non_finite(v + k);
  if (!bad) return;
  for (size_t k = 0; k < values.size(); ++k) {
    if (std::isfinite(values[k])) continue;
    const int64_t slot = static_cast<int64_t>(k) / width;
    throw core::InputError(source, object,
                           (std::isnan(values[k]) ? std::string("NaN") : std::string("infinity")) +
                               " at frame " + std::to_string(first_row + slot / P) + " actor " +
                               std::to_string(slot % P));
  }
}

}  // namespace

struct DatasetReader::Impl {
  std::string path;
  h5::File file;
  internal::Metadata meta;
  std::optional<h5::Array> joints, root, valid, rotations;
  std::unordered_map<std::string, int64_t> by_name;

  explicit Impl(const std::string& p) : path(p), file(h5::File::Open(p)) {}

  int64_t J() const { return meta.dataset.skeleton.num_joints(); }
  int64_t P() const { return meta.max_actors; }

  FrameBlock Read(int64_t begin, int64_t rows) const {
    FrameBlock b;
    b.begin = begin;
    const int64_t P = this->P(), J = this->J();
    b.joints.resize(static_cast<size_t>(rows * P * J * 3));
    b.root.resize(static_cast<size_t>(rows * P * 3));
    b.valid.resize(static_cast<size_t>(rows * P));
    joints->ReadRows<float>(begin, rows, b.joints.data());
    root->ReadRows<float>(begin, rows, b.root.data());
    valid->ReadRows<uint8_t>(begin, rows, b.valid.data());
    CheckFinite(path, joints->path(), b.joints, begin, P, J * 3);
    CheckFinite(path, root->path(), b.root, begin, P, 3);
    for (size_t k = 0; k < b.valid.size(); ++k)
      if (b.valid[k] > 1)
        throw core::InputError(path, valid->path(),
                               "value " + std::to_string(b.valid[k]) + " at frame " +
                                   std::to_string(begin + static_cast<int64_t>(k) / P) +
                                   ", expected 0 or 1");
    if (rotations) {
      b.rotations.resize(static_cast<size_t>(rows * P * J * 6));
      rotations->ReadRows<float>(begin, rows, b.rotations.data());
      CheckFinite(path, rotations->path(), b.rotations, begin, P, J * 6);
    }
    return b;
  }

  // Fills the actors of metadata sequence `index` from a block holding its rows.
  core::Sequence Fill(int64_t index, const FrameBlock& b) const {
    core::Sequence s = meta.dataset.sequences[index];
    const int64_t P = this->P(), J = this->J(), T = s.num_frames;
    const int64_t r0 = meta.frame_offsets[index] - b.begin;
    for (int64_t p = 0; p < static_cast<int64_t>(s.actors.size()); ++p) {
      core::ActorMotion& a = s.actors[p];
      a.joints.resize(static_cast<size_t>(T * J * 3));
      a.root.resize(static_cast<size_t>(T * 3));
      a.valid.resize(static_cast<size_t>(T));
      if (rotations) a.rotations_6d.resize(static_cast<size_t>(T * J * 6));
      for (int64_t t = 0; t < T; ++t) {
        const int64_t slot = (r0 + t) * P + p;
        std::copy_n(b.joints.begin() + slot * J * 3, J * 3, a.joints.begin() + t * J * 3);
        std::copy_n(b.root.begin() + slot * 3, 3, a.root.begin() + t * 3);
        a.valid[t] = b.valid[slot];
        if (rotations)
          std::copy_n(b.rotations.begin() + slot * J * 6, J * 6,
                      a.rotations_6d.begin() + t * J * 6);
      }
    }
    return s;
  }
};

DatasetReader::DatasetReader(const std::string& path) : impl_(std::make_unique<Impl>(path)) {
  std::vector<internal::Problem> problems;
  if (!internal::LoadMetadata(impl_->file, &impl_->meta, &problems)) {
    const internal::Problem& p =
        problems.empty() ? internal::Problem{"", "unreadable metadata"} : problems.front();
    throw core::InputError(path, p.object, p.message);
  }
  impl_->joints = h5::Array::Open(impl_->file, "/frames/joints");
  impl_->root = h5::Array::Open(impl_->file, "/frames/root");
  impl_->valid = h5::Array::Open(impl_->file, "/frames/valid");
  if (impl_->meta.has_rotations)
    impl_->rotations = h5::Array::Open(impl_->file, "/frames/rotations_6d");
  for (const auto* array : {&impl_->joints, &impl_->root, &impl_->valid, &impl_->rotations})
    if (*array && !(*array)->unreadable_reason().empty())
      throw core::InputError(path, (*array)->path(), (*array)->unreadable_reason());
  const auto& sequences = impl_->meta.dataset.sequences;
  for (int64_t i = 0; i < static_cast<int64_t>(sequences.size()); ++i)
    impl_->by_name.emplace(sequences[i].name, i);
}

DatasetReader::~DatasetReader() = default;
DatasetReader::DatasetReader(DatasetReader&&) noexcept = default;
DatasetReader& DatasetReader::operator=(DatasetReader&&) noexcept = default;

const std::string& DatasetReader::path() const { return impl_->path; }
const core::Skeleton& DatasetReader::skeleton() const { return impl_->meta.dataset.skeleton; }
const std::vector<std::string>& DatasetReader::class_names() const {
  return impl_->meta.dataset.class_names;
}
const std::vector<int>& DatasetReader::class_source_ids() const {
  return impl_->meta.dataset.class_source_ids;
}
const core::Provenance& DatasetReader::provenance() const { return impl_->meta.dataset.provenance; }
const std::vector<core::Reject>& DatasetReader::rejects() const {
  return impl_->meta.dataset.rejects;
}
int64_t DatasetReader::num_sequences() const {
  return static_cast<int64_t>(impl_->meta.dataset.sequences.size());
}
int64_t DatasetReader::total_frames() const { return impl_->meta.total_frames; }
int DatasetReader::max_actors() const { return impl_->meta.max_actors; }
bool DatasetReader::has_rotations() const { return impl_->meta.has_rotations; }
const std::vector<core::Sequence>& DatasetReader::metadata() const {
  return impl_->meta.dataset.sequences;
}

core::Sequence DatasetReader::ReadSequence(int64_t index) const {
  if (index < 0 || index >= num_sequences())
    throw core::UsageError("sequence index " + std::to_string(index) + " is outside [0, " +
                           std::to_string(num_sequences()) + ") of " + impl_->path);
  const FrameBlock block = impl_->Read(impl_->meta.frame_offsets[index],
                                       impl_->meta.dataset.sequences[index].num_frames);
  return impl_->Fill(index, block);
}

int64_t DatasetReader::IndexOf(const std::string& name) const {
  const auto it = impl_->by_name.find(name);
  return it == impl_->by_name.end() ? -1 : it->second;
}

std::optional<core::Sequence> DatasetReader::FindSequence(const std::string& name) const {
  const int64_t index = IndexOf(name);
  if (index < 0) return std::nullopt;
  return ReadSequence(index);
}

core::Dataset DatasetReader::ReadAll() const {
  const internal::Metadata& m = impl_->meta;
  core::Dataset d;
  d.skeleton = m.dataset.skeleton;
  d.class_names = m.dataset.class_names;
  d.class_source_ids = m.dataset.class_source_ids;
  d.rejects = m.dataset.rejects;
  d.provenance = m.dataset.provenance;
  const int64_t N = num_sequences();
  d.sequences.reserve(static_cast<size_t>(N));
  const int64_t J = impl_->J(), P = impl_->P();
  const int64_t frame_bytes = P * (J * 3 * 4 + 12 + 1 + (m.has_rotations ? J * 24 : 0));
  const int64_t block_rows = std::max<int64_t>(1, kBlockBytes / std::max<int64_t>(frame_bytes, 1));
  for (int64_t first = 0; first < N;) {
    // A block of whole sequences, at least one, of about kBlockBytes.
    int64_t last = first + 1;
    const int64_t begin = m.frame_offsets[first];
    while (last < N &&
           m.frame_offsets[last] + m.dataset.sequences[last].num_frames - begin <= block_rows)
      ++last;
    const int64_t end = m.frame_offsets[last - 1] + m.dataset.sequences[last - 1].num_frames;
    const FrameBlock block = impl_->Read(begin, end - begin);
    for (int64_t i = first; i < last; ++i) d.sequences.push_back(impl_->Fill(i, block));
    first = last;
  }
  return d;
}

std::vector<float> DatasetReader::ReadAllJoints() const {
  std::vector<float> joints = impl_->joints->ReadAll<float>();
  CheckFinite(impl_->path, "/frames/joints", joints, 0, impl_->P(), impl_->J() * 3);
  return joints;
}

core::Dataset ReadDataset(const std::string& path) { return DatasetReader(path).ReadAll(); }

}  // namespace dsag::formats
