// The dataset HDF5 file, schema v1 (docs/FORMAT.md): writer, reader and
// validator of the file every dsag command exchanges (prep output, refine
// input/output, generated sets).
//
// Ragged sequences live in one file: /frames holds every sequence's frames
// back to back, /sequences holds one row per sequence with its frame_offset
// into /frames. All HDF5 access goes through formats/hdf5_handle.h, so these
// functions may be called from several threads (they serialise on one lock;
// chunk decoding runs in parallel outside it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/sequence.h"

namespace dsag::formats {

inline constexpr char kDatasetFormat[] = "dsag-dataset";
// 2: code columns (refine_method, refine_status, refine_p<k>_status,
// refine_p<k>_termination) are int32 with their names in a `codes`
// attribute; 1: every column float64. Both are read.
inline constexpr int kDatasetFormatVersion = 2;
inline constexpr int kOldestDatasetFormatVersion = 1;

// A code column's values and names ("0=ok;1=not_converged;..."), or nullptr
// for a measurement column. In memory codes are doubles like every column;
// on disk (format 2) they are int32, kMissingCode where a sequence has none.
struct ColumnCode {
  int value;
  const char* name;
};
const std::vector<ColumnCode>* ColumnCodes(const std::string& column);
inline constexpr int32_t kMissingCode = -2147483647 - 1;
// Value of a split_<name> column for a sequence that is in neither part.
inline constexpr uint8_t kSplitUnassigned = 255;

struct DatasetWriteOptions {
  // Frames per chunk along axis 0 of /frames (every /frames array is chunked by
  // whole frames). With 256, whole-file reads were as fast as with larger
  // chunks in bench/dataset_read_vs_h5py.sh while a random sequence still
  // decodes only one or two chunks (numbers in docs/FORMAT.md).
  int64_t chunk_frames = 256;
  // zlib level for every array; 0 stores chunks uncompressed.
  int deflate_level = 4;
  // Byte shuffle before deflate: float motion data compresses better.
  bool shuffle = true;
  // Fletcher-32 checksum per chunk, verified on every read.
  bool fletcher32 = true;

  // "" when the options are usable, else the reason.
  std::string Check() const;
};

// Writes `dataset` to `path` atomically: a temp file `<path>.tmp-<random>` in
// the same folder is written, closed, synced, re-opened and fully validated,
// then renamed over `path`. On any failure the temp file is removed, `path` is
// left as it was, and the error is thrown (InputError for an unsound dataset
// or an unwritable path, UsageError for bad options). The same dataset gives
// the same bytes.
void WriteDataset(const std::string& path, const core::Dataset& dataset,
                  const DatasetWriteOptions& options = {});

// Where a streamed write gets sequence `index` with its frames: called once
// per sequence, in order; the reference must stay valid until the next call.
// It must be the metadata's sequence `index` (same name, num_frames, actors).
using SequenceSource = std::function<const core::Sequence&(int64_t index)>;

// WriteDataset for datasets too large to hold in memory: `metadata` is the
// dataset whose sequences carry no frames (actors with rest_offsets only, as
// DatasetReader::metadata() gives them), `has_rotations` says whether the
// frames carry rotations_6d, and the frames come from `source` one sequence
// at a time, so memory stays at one sequence plus one write block. The same
// bytes as WriteDataset of the whole dataset; the same atomic write.
void WriteDatasetStreaming(const std::string& path, const core::Dataset& metadata,
                           bool has_rotations, const SequenceSource& source,
                           const DatasetWriteOptions& options = {});

// Reads a whole file. Throws InputError naming the file, the object and what
// was expected versus found for anything that is not a sound schema-v1 file.
core::Dataset ReadDataset(const std::string& path);

// Random access to one file: the metadata (skeleton, classes, provenance,
// rejects, the /sequences table) is read and checked on construction; frames
// are read per sequence, touching only the chunks of that sequence.
// Thread-safe for concurrent reads.
class DatasetReader {
 public:
  explicit DatasetReader(const std::string& path);
  ~DatasetReader();
  DatasetReader(DatasetReader&&) noexcept;
  DatasetReader& operator=(DatasetReader&&) noexcept;

  const std::string& path() const;
  const core::Skeleton& skeleton() const;
  const std::vector<std::string>& class_names() const;
  const std::vector<int>& class_source_ids() const;
  const core::Provenance& provenance() const;
  const std::vector<core::Reject>& rejects() const;
  int64_t num_sequences() const;
  int64_t total_frames() const;  // F, rows of /frames.
  int max_actors() const;        // P, actor slots of /frames.
  bool has_rotations() const;    // Whether /frames/rotations_6d exists.
  // One entry per sequence with every field but the per-frame arrays: each
  // actor carries only its rest_offsets.
  const std::vector<core::Sequence>& metadata() const;

  // Sequence `index` in [0, num_sequences()) with its frames; UsageError when
  // out of range.
  core::Sequence ReadSequence(int64_t index) const;
  // Index of the sequence called `name`, or -1.
  int64_t IndexOf(const std::string& name) const;
  // The sequence called `name`, or nullopt.
  std::optional<core::Sequence> FindSequence(const std::string& name) const;
  // Every sequence, read in large chunk-aligned blocks.
  core::Dataset ReadAll() const;
  // All of /frames/joints, shape (F, P, J, 3), C order, in one pass.
  std::vector<float> ReadAllJoints() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct ValidationReport {
  std::string source;
  bool ok = true;
  std::vector<std::string> problems;  // One readable sentence each.

  // "<source>: ok" or the problems, one per line.
  std::string Summary() const;
};

// Full integrity check: the file opens (truncation is reported), root
// attributes, schema shapes and types, the /sequences index against /frames,
// every chunk read back with its checksum, finite values, valid flags in
// {0, 1}, the skeleton a tree. Never throws for bad input; reads are bounded
// by the file size.
ValidationReport ValidateDataset(const std::string& path);
// The same on an in-memory image of a file (no file is created).
ValidationReport ValidateDatasetImage(const uint8_t* bytes, size_t size, const std::string& source);

namespace h5 {
class File;
}

// Shared by the reader and the validator (dataset.cc, dataset_validate.cc).
namespace internal {

struct Problem {
  std::string object;  // HDF5 path, "" for the file as a whole.
  std::string message;
};

// Everything of a file but the /frames data.
struct Metadata {
  core::Dataset dataset;  // Sequences without frames; actors carry rest_offsets only.
  std::vector<int64_t> frame_offsets;
  int64_t total_frames = 0;  // F
  int max_actors = 0;        // P
  bool has_rotations = false;
  bool version_ok = false;  // Root says format "dsag-dataset", format_version 1.
  bool index_ok = false;    // Offsets, counts and /frames shapes agree.
};

// Reads and checks the metadata, appending every problem found. Returns true
// when none was found. Never throws InputError.
bool LoadMetadata(const h5::File& file, Metadata* metadata, std::vector<Problem>* problems);

// The message of an InputError without its "source: field: " prefix.
std::string MessageOf(const core::InputError& error);

// Checks the superblock at the start of a file image against the file size, so a
// truncated file is named as such; "" when it looks sound or is not at offset 0.
std::string CheckSuperblock(const uint8_t* head, size_t head_size, uint64_t file_size);

// Finds every global heap collection (where variable-length strings live) in a
// file image and checks that its objects tile it the way libhdf5 parses them;
// libhdf5 1.10 trusts those sizes and copies past its buffers otherwise.
// "" when sound, else the first damage found.
// The scan moves forward only; `done`, when given, is told every few MiB
// that bytes before an offset will not be read again (so a caller scanning a
// file mapping can release those pages and stay small).
std::string CheckGlobalHeaps(const uint8_t* bytes, size_t size,
                             const std::function<void(size_t)>& done = nullptr);

}  // namespace internal
}  // namespace dsag::formats
