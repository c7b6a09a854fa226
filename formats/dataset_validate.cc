// ValidateDataset / ValidateDatasetImage (declared in formats/dataset.h): the
// metadata checks shared with the reader, then a bounded pass over every row
// of /frames.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>

#include "core/error.h"
#include "formats/dataset.h"
#include "formats/hdf5_handle.h"

namespace dsag::formats {
namespace {

using internal::MessageOf;
using internal::Problem;

// Rows are read in slabs of about this size, whatever the file declares.
constexpr int64_t kSlabBytes = int64_t{8} << 20;
// A damaged array is abandoned after this many failing slabs.
constexpr int kMaxReadErrors = 5;

std::string Sentence(const Problem& p) {
  return p.object.empty() ? p.message : p.object + ": " + p.message;
}

// Reads `array` in chunk-aligned slabs, calling visit(first_row, rows, values)
// for each slab that reads back; read failures (checksums) become problems.
template <typename T, typename Visit>
void ForEachSlab(const h5::Array& array, std::vector<Problem>* problems, Visit visit) {
  if (!array.unreadable_reason().empty()) {
    problems->push_back({array.path(), array.unreadable_reason()});
    return;
  }
  const h5::ArrayInfo& info = array.info();
  if (info.dims.empty()) return;
  const int64_t row_bytes = array.RowBytes<T>();
  if (row_bytes <= 0) return;
  const int64_t chunk = info.chunk.empty() ? 1 : std::max<int64_t>(info.chunk[0], 1);
  const int64_t slab =
      chunk * std::max<int64_t>(1, kSlabBytes / std::max<int64_t>(1, chunk * row_bytes));
  const int64_t row_values = row_bytes / static_cast<int64_t>(sizeof(T));
  std::vector<T> values;
  int errors = 0;
  for (int64_t begin = 0; begin < info.dims[0]; begin += slab) {
    const int64_t rows = std::min(slab, info.dims[0] - begin);
    values.resize(static_cast<size_t>(rows * row_values));
    try {
      array.ReadRows<T>(begin, rows, values.data());
    } catch (const core::InputError& e) {
      problems->push_back({array.path(), MessageOf(e)});
      if (++errors == kMaxReadErrors) {
        problems->push_back({array.path(), "stopped reading after " +
                                               std::to_string(kMaxReadErrors) + " failures"});
        return;
      }
      continue;
    }
    visit(begin, rows, values);
  }
}

// Scans float rows of shape (rows, P, width) for NaN and infinity; `per_joint`
// values make up one joint (0 when the row is not per joint).
void CheckFiniteRows(const h5::Array& array, int64_t P, int64_t width, int64_t per_joint,
                     std::vector<Problem>* problems) {
  int64_t count = 0;
  std::string first;
  ForEachSlab<float>(
      array, problems, [&](int64_t begin, int64_t, const std::vector<float>& values) {
        for (size_t k = 0; k < values.size(); ++k) {
          if (std::isfinite(values[k])) continue;
          if (count++ == 0) {
            const int64_t slot = static_cast<int64_t>(k) / width;
            const int64_t v = static_cast<int64_t>(k) % width;
            first = std::string(std::isnan(values[k]) ? "NaN" : "infinity") + " in " +
                    array.path() + " at frame " + std::to_string(begin + slot / P) + " actor " +
                    std::to_string(slot % P) + " (" +
                    (per_joint > 0 ? "joint " + std::to_string(v / per_joint) + ", component " +
                                         std::to_string(v % per_joint)
                                   : "component " + std::to_string(v)) +
                    ")";
          }
        }
      });
  if (count > 0)
    problems->push_back({"", first + "; " + std::to_string(count) + " non-finite value" +
                                 (count == 1 ? "" : "s") + " in all"});
}

// valid must be 0 or 1, and 0 in the slots beyond a sequence's actors.
void CheckValid(const h5::Array& array, int64_t P, const internal::Metadata& meta,
                std::vector<Problem>* problems) {
  int64_t bad_values = 0, bad_slots = 0;
  std::string first_value, first_slot;
  const auto& offsets = meta.frame_offsets;
  const auto& sequences = meta.dataset.sequences;
  ForEachSlab<uint8_t>(
      array, problems, [&](int64_t begin, int64_t rows, const std::vector<uint8_t>& values) {
        // The sequence holding row `begin`; offsets are sorted when index_ok.
        size_t s = 0;
        if (meta.index_ok && !offsets.empty())
          s = static_cast<size_t>(std::upper_bound(offsets.begin(), offsets.end(), begin) -
                                  offsets.begin() - 1);
        for (int64_t r = 0; r < rows; ++r) {
          const int64_t frame = begin + r;
          if (meta.index_ok)
            while (s + 1 < offsets.size() && offsets[s + 1] <= frame) ++s;
          for (int64_t p = 0; p < P; ++p) {
            const uint8_t v = values[static_cast<size_t>(r * P + p)];
            const std::string where =
                "frame " + std::to_string(frame) + " actor " + std::to_string(p);
            if (v > 1) {
              if (bad_values++ == 0) first_value = std::to_string(v) + " at " + where;
            } else if (v == 1 && meta.index_ok && s < sequences.size() &&
                       p >= static_cast<int64_t>(sequences[s].actors.size())) {
              if (bad_slots++ == 0)
                first_slot = where + " is marked valid but sequence '" + sequences[s].name +
                             "' has " + std::to_string(sequences[s].actors.size()) + " actor(s)";
            }
          }
        }
      });
  if (bad_values > 0)
    problems->push_back({array.path(), "values must be 0 or 1, found " + first_value + " (" +
                                           std::to_string(bad_values) + " in all)"});
  if (bad_slots > 0)
    problems->push_back({array.path(), first_slot + " (" + std::to_string(bad_slots) +
                                           " absent slots marked valid in all)"});
}

std::optional<h5::Array> OpenForScan(const h5::File& file, const std::string& path, size_t rank) {
  if (file.Kind(path) != h5::ObjectKind::kDataset) return std::nullopt;
  try {
    h5::Array array = h5::Array::Open(file, path);
    // Shape and type problems were reported by the metadata checks.
    if (array.info().dims.size() != rank) return std::nullopt;
    if (array.info().type_class != h5::TypeClass::kFloat &&
        array.info().type_class != h5::TypeClass::kInteger)
      return std::nullopt;
    return array;
  } catch (const core::InputError&) {
    return std::nullopt;
  }
}

void ValidateFile(const h5::File& file, std::vector<Problem>* problems) {
  internal::Metadata meta;
  internal::LoadMetadata(file, &meta, problems);
  if (!meta.version_ok) return;  // Not a schema-v1 file: the rest would be noise.
  const auto joints = OpenForScan(file, "/frames/joints", 4);
  if (!joints) return;
  const int64_t P = joints->info().dims[1], J = joints->info().dims[2];
  if (P < 1 || J < 1) return;
  CheckFiniteRows(*joints, P, J * 3, 3, problems);
  if (const auto root = OpenForScan(file, "/frames/root", 3))
    CheckFiniteRows(*root, P, 3, 0, problems);
  if (const auto rotations = OpenForScan(file, "/frames/rotations_6d", 4))
    CheckFiniteRows(*rotations, P, J * 6, 6, problems);
  if (const auto valid = OpenForScan(file, "/frames/valid", 2)) {
    if (valid->info().dims[1] == P) CheckValid(*valid, P, meta, problems);
  }
}

ValidationReport Finish(const std::string& source, const std::vector<Problem>& problems) {
  ValidationReport report;
  report.source = source;
  for (const Problem& p : problems) report.problems.push_back(Sentence(p));
  report.ok = report.problems.empty();
  return report;
}

uint64_t ReadLittle(const uint8_t* p, size_t n) {
  uint64_t v = 0;
  for (size_t i = 0; i < n && i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

// Checks of the raw bytes that guard libhdf5 against damage it does not
// check itself: a truncated file, and global heap collections whose objects
// run past their end (libhdf5 1.10 would copy past a buffer).
std::string RawChecks(const uint8_t* bytes, size_t size) {
  if (std::string e = internal::CheckSuperblock(bytes, size, size); !e.empty()) return e;
  return internal::CheckGlobalHeaps(bytes, size);
}

}  // namespace

namespace internal {

std::string CheckSuperblock(const uint8_t* head, size_t head_size, uint64_t file_size) {
  static const uint8_t kSignature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  if (head_size < 9 || std::memcmp(head, kSignature, 8) != 0) return "";
  const uint8_t version = head[8];
  size_t offsets = 0, base_at = 0, eof_at = 0;
  if (version <= 1) {
    if (head_size < 16) return "";
    offsets = head[13];
    base_at = version == 0 ? 24 : 28;
    eof_at = base_at + 2 * offsets;
  } else if (version <= 3) {
    offsets = head[9];
    base_at = 12;
    eof_at = base_at + 2 * offsets;
  } else {
    return "";  // HDF5 names unknown versions itself.
  }
  if (offsets != 4 && offsets != 8) return "";
  if (head_size < eof_at + offsets) return "";
  const uint64_t base = ReadLittle(head + base_at, offsets);
  const uint64_t eof = ReadLittle(head + eof_at, offsets);
  const uint64_t undefined = offsets == 8 ? ~uint64_t{0} : 0xffffffffull;
  if (base != 0 || eof == undefined) return "";
  if (eof > file_size)
    return "the file is truncated: it has " + std::to_string(file_size) +
           " bytes but its superblock records " + std::to_string(eof);
  return "";
}

std::string CheckGlobalHeaps(const uint8_t* bytes, size_t size,
                             const std::function<void(size_t)>& done) {
  // Size of a length field, from the superblock (8 unless it says otherwise).
  unsigned lengths = 8;
  static const uint8_t kSignature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  if (size >= 16 && std::memcmp(bytes, kSignature, 8) == 0)
    lengths = bytes[8] <= 1 ? bytes[14] : bytes[10];
  if (lengths != 2 && lengths != 4 && lengths != 8) return "";  // HDF5 refuses these itself.
  static const uint8_t kCollection[8] = {'G', 'C', 'O', 'L', 1, 0, 0, 0};
  constexpr size_t kWindow = size_t{8} << 20;  // memmem over at most this at a time.
  std::map<unsigned, uint64_t> objects;
  size_t pos = 0;
  while (size - pos >= sizeof(kCollection)) {
    const size_t window = std::min(size - pos, kWindow);
    const uint8_t* at =
        static_cast<const uint8_t*>(memmem(bytes + pos, window, kCollection, sizeof(kCollection)));
    if (at == nullptr) {
      if (pos + window == size) break;
      pos += window - (sizeof(kCollection) - 1);  // A signature may straddle windows.
    } else {
      if (const std::string e = h5::ParseHeapCollection(at, bytes + size - at, lengths, &objects);
          !e.empty())
        return "global heap collection at byte " + std::to_string(at - bytes) + " " + e;
      pos = static_cast<size_t>(at - bytes) + sizeof(kCollection);
    }
    if (done) done(pos);
  }
  return "";
}

}  // namespace internal

std::string ValidationReport::Summary() const {
  if (ok) return source + ": ok";
  std::string out = source + ": " + std::to_string(problems.size()) + " problem" +
                    (problems.size() == 1 ? "" : "s");
  for (const auto& p : problems) out += "\n  " + p;
  return out;
}

ValidationReport ValidateDataset(const std::string& path) {
  std::vector<Problem> problems;
  {
    // The raw-byte checks run on a read-only mapping of the file.
    const int fd = ::open(path.c_str(), O_RDONLY);
    struct stat st;
    if (fd < 0 || ::fstat(fd, &st) != 0) {
      if (fd >= 0) ::close(fd);
      problems.push_back({"", std::string("cannot open the file: ") + std::strerror(errno)});
      return Finish(path, problems);
    }
    const size_t size = static_cast<size_t>(st.st_size);
    void* map = size > 0 ? ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0) : MAP_FAILED;
    ::close(fd);
    if (map != MAP_FAILED) {
      // Pages already scanned are released as the scan goes, so validating a
      // large file does not hold it all in memory.
      const uint8_t* base = static_cast<const uint8_t*>(map);
      const size_t page = static_cast<size_t>(::sysconf(_SC_PAGESIZE));
      size_t released = 0;
      auto release = [&](size_t upto) {
        const size_t end = upto / page * page;
        if (end < released + (size_t{16} << 20)) return;
        ::madvise(const_cast<uint8_t*>(base) + released, end - released, MADV_DONTNEED);
        released = end;
      };
      std::string e = internal::CheckSuperblock(base, size, size);
      if (e.empty()) e = internal::CheckGlobalHeaps(base, size, release);
      ::munmap(map, size);
      if (!e.empty()) {
        problems.push_back({"", e});
        return Finish(path, problems);
      }
    }
  }
  try {
    const h5::File file = h5::File::Open(path);
    ValidateFile(file, &problems);
  } catch (const core::InputError& e) {
    problems.push_back({"", MessageOf(e)});
  }
  return Finish(path, problems);
}

ValidationReport ValidateDatasetImage(const uint8_t* bytes, size_t size,
                                      const std::string& source) {
  std::vector<Problem> problems;
  if (const std::string e = RawChecks(bytes, size); !e.empty()) {
    problems.push_back({"", e});
    return Finish(source, problems);
  }
  try {
    const h5::File file = h5::File::OpenImage(bytes, size, source);
    ValidateFile(file, &problems);
  } catch (const core::InputError& e) {
    problems.push_back({"", MessageOf(e)});
  }
  return Finish(source, problems);
}

}  // namespace dsag::formats
