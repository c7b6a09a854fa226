#include "formats/hdf5_handle.h"

#include <fcntl.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <limits>
#include <system_error>

#include "core/error.h"

namespace dsag::formats::h5 {
namespace {

// Slack allowed on top of the expansion bound, so tiny arrays are never refused.
constexpr uint64_t kSizeSlack = uint64_t{64} << 10;
// Dataset chunk cache: room for a few of our chunks, so a sequence read that
// straddles chunks does not decompress one twice.
constexpr size_t kChunkCacheBytes = size_t{8} << 20;
constexpr size_t kChunkCacheSlots = 1021;

std::recursive_mutex& Mutex() {
  static std::recursive_mutex mutex;
  return mutex;
}

herr_t CollectError(unsigned /*n*/, const H5E_error2_t* error, void* data) {
  auto* out = static_cast<std::vector<std::string>*>(data);
  std::string entry = error->func_name ? error->func_name : "?";
  entry += "(): ";
  entry += error->desc ? error->desc : "";
  out->push_back(std::move(entry));
  return 0;
}

template <typename T>
hid_t NativeType();
template <>
hid_t NativeType<float>() {
  return H5T_NATIVE_FLOAT;
}
template <>
hid_t NativeType<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
hid_t NativeType<int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
hid_t NativeType<int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
hid_t NativeType<uint8_t>() {
  return H5T_NATIVE_UINT8;
}

// The file types we write: fixed little-endian types, whatever the host.
template <typename T>
hid_t FileType();
template <>
hid_t FileType<float>() {
  return H5T_IEEE_F32LE;
}
template <>
hid_t FileType<double>() {
  return H5T_IEEE_F64LE;
}
template <>
hid_t FileType<int32_t>() {
  return H5T_STD_I32LE;
}
template <>
hid_t FileType<int64_t>() {
  return H5T_STD_I64LE;
}
template <>
hid_t FileType<uint8_t>() {
  return H5T_STD_U8LE;
}

// Variable-length UTF-8 string type, for datasets and attributes alike.
TypeId MakeStringType(const std::string& source, const std::string& object) {
  TypeId type(H5Tcopy(H5T_C_S1));
  if (!type.valid() || H5Tset_size(type.get(), H5T_VARIABLE) < 0 ||
      H5Tset_cset(type.get(), H5T_CSET_UTF8) < 0)
    Fail(source, object, "cannot make the string type");
  return type;
}

std::vector<std::string> SplitPath(const std::string& path) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    const size_t end = slash == std::string::npos ? path.size() : slash;
    if (end > start) parts.push_back(path.substr(start, end - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return parts;
}

// HDF5's Fletcher-32 (H5checksum.c): 16-bit big-endian words, sums folded
// every 360 words, a trailing odd byte as the high half of a word.
uint32_t Fletcher32(const uint8_t* data, size_t size) {
  size_t words = size / 2;
  uint32_t sum1 = 0, sum2 = 0;
  while (words > 0) {
    size_t block = words > 360 ? 360 : words;
    words -= block;
    do {
      sum1 += (static_cast<uint32_t>(data[0]) << 8) | data[1];
      data += 2;
      sum2 += sum1;
    } while (--block);
    sum1 = (sum1 & 0xffff) + (sum1 >> 16);
    sum2 = (sum2 & 0xffff) + (sum2 >> 16);
  }
  if (size % 2) {
    sum1 += static_cast<uint32_t>(*data) << 8;
    sum2 += sum1;
    sum1 = (sum1 & 0xffff) + (sum1 >> 16);
    sum2 = (sum2 & 0xffff) + (sum2 >> 16);
  }
  sum1 = (sum1 & 0xffff) + (sum1 >> 16);
  sum2 = (sum2 & 0xffff) + (sum2 >> 16);
  return (sum2 << 16) | sum1;
}

// HDF5 before 1.6.3 stored the checksum with the bytes of each half swapped;
// HDF5 still accepts that form, so we do too.
uint32_t SwapHalves(uint32_t v) { return ((v & 0x00ff00ffu) << 8) | ((v & 0xff00ff00u) >> 8); }

// Undoes HDF5's byte shuffle for elements [e0, e1) of a chunk of `total`
// elements: byte j of element e sits at src[j * total + e].
template <size_t S>
void Unshuffle(const uint8_t* src, size_t total, size_t e0, size_t e1, uint8_t* dst) {
  for (size_t e = e0; e < e1; ++e)
    for (size_t j = 0; j < S; ++j) dst[(e - e0) * S + j] = src[j * total + e];
}

// The 4-byte case (float32, int32), assembled a word at a time so the
// compiler vectorises it: it runs once per byte of /frames.
template <>
void Unshuffle<4>(const uint8_t* src, size_t total, size_t e0, size_t e1, uint8_t* dst) {
  const uint8_t* b0 = src;
  const uint8_t* b1 = src + total;
  const uint8_t* b2 = src + 2 * total;
  const uint8_t* b3 = src + 3 * total;
  const auto one = [&](size_t e) {
    const uint32_t word = static_cast<uint32_t>(b0[e]) | (static_cast<uint32_t>(b1[e]) << 8) |
                          (static_cast<uint32_t>(b2[e]) << 16) |
                          (static_cast<uint32_t>(b3[e]) << 24);
    std::memcpy(dst + (e - e0) * 4, &word, 4);
  };
  size_t e = e0;
  for (; e + 64 <= e1; e += 64)  // Fixed-size blocks vectorise at -O2.
    for (size_t i = 0; i < 64; ++i) one(e + i);
  for (; e < e1; ++e) one(e);
}

// One thread's zlib stream, reset per chunk. A chunk whose deflated bytes
// passed Fletcher-32 is inflated raw, skipping zlib's own Adler-32 (a second
// checksum over the same data, ~7% of the read); otherwise zlib checks it.
class Inflater {
 public:
  Inflater() = default;
  Inflater(const Inflater&) = delete;
  Inflater& operator=(const Inflater&) = delete;
  ~Inflater() {
    if (ready_) inflateEnd(&stream_);
  }
  // Inflates a zlib stream of `size` bytes into exactly `expected` bytes;
  // "" on success, else what went wrong.
  std::string Run(const uint8_t* data, size_t size, uint8_t* out, size_t expected,
                  bool checksummed) {
    if (size < 2) return "too short for a zlib stream";
    const unsigned cmf = data[0], flg = data[1];
    if ((cmf & 0x0f) != 8 || (cmf >> 4) > 7 || ((cmf << 8) | flg) % 31 != 0 || (flg & 0x20))
      return "not a zlib stream";
    const int bits = checksummed ? -15 : 15;  // Raw deflate after the 2-byte header.
    if (!ready_) {
      std::memset(&stream_, 0, sizeof(stream_));
      if (inflateInit2(&stream_, bits) != Z_OK) return "zlib cannot start";
      ready_ = true;
    } else if (inflateReset2(&stream_, bits) != Z_OK) {
      return "zlib cannot reset";
    }
    stream_.next_in = const_cast<Bytef*>(data + (checksummed ? 2 : 0));
    stream_.avail_in = static_cast<uInt>(size - (checksummed ? 2 : 0));
    stream_.next_out = out;
    stream_.avail_out = static_cast<uInt>(expected);
    const int rc = inflate(&stream_, Z_FINISH);
    if (rc != Z_STREAM_END) {
      return rc == Z_BUF_ERROR && stream_.avail_out == 0 ? "it inflates to more"
             : stream_.msg != nullptr                    ? std::string("zlib: ") + stream_.msg
                                                         : "zlib error " + std::to_string(rc);
    }
    if (stream_.total_out != expected) return "it inflates to " + std::to_string(stream_.total_out);
    return "";
  }

 private:
  z_stream stream_;
  bool ready_ = false;
};

// Scratch space of one thread, kept between chunks: a fresh large block per
// chunk would cost a round of page faults each time.
struct Scratch {
  std::unique_ptr<uint8_t[]> data;
  size_t size = 0;
  uint8_t* Get(size_t n) {
    if (n > size) {
      data.reset(new uint8_t[n]);  // Not zeroed: every byte is written before use.
      size = n;
    }
    return data.get();
  }
  // Large scratch (a crafted file's big chunk) is not kept after use.
  void Trim() {
    if (size > (size_t{16} << 20)) {
      data.reset();
      size = 0;
    }
  }
};

// Owns every variable-length buffer HDF5 allocates during one string read.
class VlenArena {
 public:
  VlenArena() = default;
  VlenArena(const VlenArena&) = delete;
  VlenArena& operator=(const VlenArena&) = delete;
  ~VlenArena() { Reset(0); }
  void Reset(size_t expected) {
    for (void* p : blocks_) std::free(p);
    blocks_.clear();
    blocks_.reserve(expected);
  }
  void* Allocate(size_t size) {
    void* p = std::malloc(size > 0 ? size : 1);
    if (p == nullptr) return nullptr;
    try {
      blocks_.push_back(p);
    } catch (...) {
      std::free(p);
      return nullptr;
    }
    return p;
  }
  void Free(void* p) {
    if (p == nullptr) return;
    const auto it = std::find(blocks_.rbegin(), blocks_.rend(), p);
    if (it == blocks_.rend()) return;  // Not ours: never free a foreign pointer.
    blocks_.erase(std::next(it).base());
    std::free(p);
  }

 private:
  std::vector<void*> blocks_;
};

void* ArenaAlloc(size_t size, void* arena) {
  return static_cast<VlenArena*>(arena)->Allocate(size);
}
void ArenaFree(void* p, void* arena) { static_cast<VlenArena*>(arena)->Free(p); }

std::string RowRange(int64_t begin, int64_t end) {
  return "rows " + std::to_string(begin) + ".." + std::to_string(end - 1);
}

}  // namespace

std::unique_lock<std::recursive_mutex> Lock() {
  std::unique_lock<std::recursive_mutex> lock(Mutex());
  static bool initialised = false;
  if (!initialised) {
    initialised = true;
    // No library shutdown at exit: after a close that failed (a full disk
    // fails the flush) HDF5 keeps the half-closed file and its exit handler
    // crashed flushing it again (exit 139 instead of the error's exit 1).
    // The process is ending; the OS frees what the handler would.
    H5dont_atexit();
    H5open();
  }
  // Failures become exceptions with the stack's text; nothing is printed.
  // A thread-safe HDF5 keeps this setting per thread, so every thread that
  // calls in (the TBB workers of prep) turns printing off for itself.
  thread_local bool quiet = false;
  if (!quiet) {
    quiet = true;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  return lock;
}

namespace {
// The errno a file driver recorded in its message ("..., errno = 28, error
// message = 'No space left on device', ..."), or 0.
int ErrnoOf(const std::vector<std::string>& entries) {
  for (const std::string& e : entries) {
    const size_t at = e.find("errno = ");
    if (at != std::string::npos) return std::atoi(e.c_str() + at + 8);
  }
  return 0;
}

bool MentionsChecksum(const std::vector<std::string>& entries) {
  for (const std::string& e : entries)
    if (e.find("checksum") != std::string::npos) return true;
  return false;
}

std::string JoinStack(const std::vector<std::string>& entries) {
  if (entries.empty()) return "no HDF5 error detail";
  std::string out;
  const size_t shown = std::min<size_t>(entries.size(), 4);
  for (size_t i = 0; i < shown; ++i) {
    if (i) out += "; ";
    out += entries[i];
  }
  return out;
}

std::vector<std::string> TakeEntries() {
  auto lock = Lock();
  std::vector<std::string> entries;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, CollectError, &entries);
  H5Eclear2(H5E_DEFAULT);
  return entries;
}
}  // namespace

std::string TakeErrorStack() { return JoinStack(TakeEntries()); }

bool StackHasChecksumError() { return MentionsChecksum(TakeEntries()); }

void ThrowIfDamaged(const std::string& source, const std::string& object) {
  if (StackHasChecksumError())
    throw core::InputError(source, object,
                           "incorrect metadata checksum: the file is damaged (its object "
                           "headers fail HDF5's checks; restore it from a copy)");
}

void Fail(const std::string& source, const std::string& object, const std::string& what) {
  const std::vector<std::string> entries = TakeEntries();
  // A full disk or an I/O error is the machine's failure, not the file's.
  if (const int e = ErrnoOf(entries); core::EnvironmentError::IsEnvironmentErrno(e))
    throw core::EnvironmentError(source, e, what);
  if (MentionsChecksum(entries))
    throw core::InputError(source, object,
                           what + ": incorrect metadata checksum (the file is damaged): " +
                               JoinStack(entries));
  throw core::InputError(source, object, what + ": " + JoinStack(entries));
}

// ---------------------------------------------------------------- File

struct File::Raw {
  std::vector<uint8_t> image;  // In-memory files: our copy of the bytes.
  int fd = -1;                 // Files on disk: a descriptor of our own.
  std::map<uint64_t, std::map<unsigned, uint64_t>> collections;  // Parsed heap collections.
  ~Raw() {
    if (fd >= 0) ::close(fd);
  }
};

File::File(FileId id, std::string source, uint64_t size, std::shared_ptr<Raw> raw)
    : id_(std::move(id)), source_(std::move(source)), size_(size), raw_(std::move(raw)) {
  auto lock = Lock();
  PlistId fcpl(H5Fget_create_plist(id_.get()));
  size_t offsets = 8, lengths = 8;
  if (fcpl.valid() && H5Pget_sizes(fcpl.get(), &offsets, &lengths) >= 0) {
    sizeof_offsets_ = static_cast<unsigned>(offsets);
    sizeof_lengths_ = static_cast<unsigned>(lengths);
  }
  H5Eclear2(H5E_DEFAULT);
}

bool File::ReadRaw(uint64_t offset, size_t size, uint8_t* out) const {
  if (!raw_ || offset > size_ || size > size_ - offset) return false;
  if (raw_->fd < 0) {
    if (offset + size > raw_->image.size()) return false;
    std::memcpy(out, raw_->image.data() + offset, size);
    return true;
  }
  size_t done = 0;
  while (done < size) {
    const ssize_t got =
        ::pread(raw_->fd, out + done, size - done, static_cast<off_t>(offset + done));
    if (got <= 0) return false;
    done += static_cast<size_t>(got);
  }
  return true;
}

const std::map<unsigned, uint64_t>& File::HeapCollection(uint64_t address) const {
  auto lock = Lock();
  static const std::map<unsigned, uint64_t> kNone;
  if (!raw_) return kNone;
  const auto cached = raw_->collections.find(address);
  if (cached != raw_->collections.end()) return cached->second;
  const std::string where = "global heap collection at byte " + std::to_string(address);
  const unsigned lengths = sizeof_lengths_;
  std::vector<uint8_t> head(8 + lengths);
  if (!ReadRaw(address, head.size(), head.data()))
    throw core::InputError(source_, "", where + " lies outside the file");
  uint64_t size = 0;
  for (unsigned i = 0; i < lengths && i < 8; ++i)
    size |= static_cast<uint64_t>(head[8 + i]) << (8 * i);
  if (size < head.size() || size > size_ - address)
    throw core::InputError(
        source_, "",
        where + " claims " + std::to_string(size) + " bytes, past the end of the file");
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  if (!ReadRaw(address, bytes.size(), bytes.data()))
    throw core::InputError(source_, "", where + " cannot be read");
  std::map<unsigned, uint64_t> objects;
  if (const std::string e = ParseHeapCollection(bytes.data(), size, lengths, &objects); !e.empty())
    throw core::InputError(source_, "", where + " " + e);
  return raw_->collections.emplace(address, std::move(objects)).first->second;
}

std::string ParseHeapCollection(const uint8_t* at, uint64_t available, unsigned lengths,
                                std::map<unsigned, uint64_t>* objects) {
  static const uint8_t kCollection[8] = {'G', 'C', 'O', 'L', 1, 0, 0, 0};
  if (lengths != 2 && lengths != 4 && lengths != 8) return "has an unsupported length size";
  const auto align = [](uint64_t n) { return (n + 7) / 8 * 8; };
  const auto little = [&](uint64_t offset, unsigned n) {
    uint64_t v = 0;
    for (unsigned i = 0; i < n; ++i) v |= static_cast<uint64_t>(at[offset + i]) << (8 * i);
    return v;
  };
  const uint64_t header = align(8 + lengths);         // "GCOL", version, reserved, size.
  const uint64_t object_header = align(8 + lengths);  // Index, references, reserved, size.
  if (available < header || std::memcmp(at, kCollection, 8) != 0) return "is not a collection";
  const uint64_t collection = little(8, lengths);
  if (collection < header || collection > available)
    return "claims " + std::to_string(collection) + " bytes, past the end of the file";
  objects->clear();
  uint64_t p = header;
  while (p < collection) {
    if (collection - p < object_header) break;  // Too small for an object: free space.
    const unsigned index = static_cast<unsigned>(little(p, 2));
    const uint64_t size = little(p + 8, lengths);
    const uint64_t left = collection - p;
    const bool fits = index > 0 ? size <= left && object_header + align(size) <= left
                                : size >= object_header && size <= left;
    if (!fits)
      return "is damaged: object " + std::to_string(index) + " at offset " + std::to_string(p) +
             " claims " + std::to_string(size) + " bytes, more than the " + std::to_string(left) +
             " left in the collection";
    if (index > 0 && !objects->emplace(index, size).second)
      return "is damaged: object " + std::to_string(index) + " appears twice";
    p += index > 0 ? object_header + align(size) : size;
  }
  return "";
}

File File::Create(const std::string& path) {
  auto lock = Lock();
  // The HDF5 1.10 object formats, pinned at both ends: chunk indexes and
  // object headers far smaller than 1.8's B-trees (a tiny file is ~20 KB, not
  // ~100 KB), checksummed metadata, and the same bytes from newer libraries.
  PlistId fapl(H5Pcreate(H5P_FILE_ACCESS));
  if (!fapl.valid() || H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_V110) < 0)
    h5::Fail(path, "", "cannot set up file properties");
  // The root group's header would otherwise carry creation/modification
  // times, so two writes a second apart would differ in bytes.
  PlistId fcpl(H5Pcreate(H5P_FILE_CREATE));
  if (!fcpl.valid() || H5Pset_obj_track_times(fcpl.get(), 0) < 0)
    h5::Fail(path, "", "cannot set up file creation properties");
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_EXCL, fcpl.get(), fapl.get());
  if (id < 0) h5::Fail(path, "", "cannot create HDF5 file");
  // A file being written has no size bound yet: reads back are not limited.
  return File(FileId(id), path, std::numeric_limits<uint64_t>::max() / (2 * kMaxExpansion),
              nullptr);
}

File File::Open(const std::string& path) {
  std::error_code ec;
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) throw core::InputError(path, "", "cannot open: " + ec.message());
  auto raw = std::make_shared<Raw>();
  raw->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (raw->fd < 0)
    throw core::InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
  auto lock = Lock();
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) h5::Fail(path, "", "cannot open as an HDF5 file");
  return File(FileId(id), path, size, std::move(raw));
}

File File::OpenImage(const uint8_t* bytes, size_t size, const std::string& source) {
  if (size == 0) throw core::InputError(source, "", "cannot open as an HDF5 file: empty input");
  auto lock = Lock();
  PlistId fapl(H5Pcreate(H5P_FILE_ACCESS));
  if (!fapl.valid() || H5Pset_fapl_core(fapl.get(), 64 * 1024, 0) < 0 ||
      H5Pset_file_image(fapl.get(), const_cast<uint8_t*>(bytes), size) < 0)
    h5::Fail(source, "", "cannot set up an in-memory file");
  // The core driver refuses an image whose name exists on disk; nothing can
  // exist below /dev/null, and the counter keeps open images apart.
  static std::atomic<uint64_t> counter{0};
  const std::string name = "/dev/null/dsag-image-" + std::to_string(counter++);
  const hid_t id = H5Fopen(name.c_str(), H5F_ACC_RDONLY, fapl.get());
  if (id < 0) h5::Fail(source, "", "cannot open as an HDF5 file");
  auto raw = std::make_shared<Raw>();
  raw->image.assign(bytes, bytes + size);
  return File(FileId(id), source, size, std::move(raw));
}

void File::Close() {
  auto lock = Lock();
  const hid_t id = id_.release();
  if (id >= 0 && H5Fclose(id) < 0) h5::Fail(source_, "", "cannot close (flush) the file");
}

void File::Fail(const std::string& object, const std::string& what) const {
  h5::Fail(source_, object, what);
}

ObjectKind File::Kind(const std::string& object) const {
  auto lock = Lock();
  std::string prefix;
  for (const auto& part : SplitPath(object)) {
    prefix += "/" + part;
    const htri_t exists = H5Lexists(id(), prefix.c_str(), H5P_DEFAULT);
    if (exists < 0) ThrowIfDamaged(source_, prefix);
    if (exists <= 0) {
      H5Eclear2(H5E_DEFAULT);
      return ObjectKind::kMissing;
    }
    // Soft and external links are not part of the schema; an external link
    // would make us open another file.
    H5L_info_t info;
    if (H5Lget_info(id(), prefix.c_str(), &info, H5P_DEFAULT) < 0 || info.type != H5L_TYPE_HARD) {
      H5Eclear2(H5E_DEFAULT);
      return ObjectKind::kOther;
    }
  }
  const hid_t obj = H5Oopen(id(), prefix.empty() ? "/" : prefix.c_str(), H5P_DEFAULT);
  if (obj < 0) {
    ThrowIfDamaged(source_, prefix.empty() ? "/" : prefix);
    return ObjectKind::kOther;
  }
  const H5I_type_t type = H5Iget_type(obj);
  H5Oclose(obj);
  H5Eclear2(H5E_DEFAULT);
  if (type == H5I_GROUP) return ObjectKind::kGroup;
  if (type == H5I_DATASET) return ObjectKind::kDataset;
  return ObjectKind::kOther;
}

void File::CreateGroup(const std::string& object) {
  auto lock = Lock();
  PlistId gcpl(H5Pcreate(H5P_GROUP_CREATE));
  // No timestamps in object headers: the same data gives the same bytes.
  if (!gcpl.valid() || H5Pset_obj_track_times(gcpl.get(), 0) < 0)
    Fail(object, "cannot make group properties");
  GroupId group(H5Gcreate2(id(), object.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT));
  if (!group.valid()) Fail(object, "cannot create group");
}

namespace {

struct ChildList {
  std::vector<std::string> names;
  bool too_many = false;
};

herr_t CollectChild(hid_t /*group*/, const char* name, const H5L_info_t* /*info*/, void* data) {
  auto* list = static_cast<ChildList*>(data);
  if (list->names.size() >= 100000) {
    list->too_many = true;
    return 1;  // Stop: no schema group has this many members.
  }
  list->names.emplace_back(name);
  return 0;
}

}  // namespace

std::vector<std::string> File::Children(const std::string& group) const {
  auto lock = Lock();
  if (Kind(group) != ObjectKind::kGroup) throw core::InputError(source_, group, "is not a group");
  GroupId g(H5Gopen2(id(), group.c_str(), H5P_DEFAULT));
  if (!g.valid()) Fail(group, "cannot open group");
  ChildList list;
  if (H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, CollectChild, &list) < 0)
    Fail(group, "cannot list the group's members");
  if (list.too_many) throw core::InputError(source_, group, "has more than 100000 members");
  return list.names;
}

bool File::HasAttribute(const std::string& object, const std::string& name) const {
  auto lock = Lock();
  if (Kind(object) == ObjectKind::kMissing) return false;
  const htri_t exists = H5Aexists_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT);
  if (exists < 0) ThrowIfDamaged(source_, object);
  H5Eclear2(H5E_DEFAULT);
  return exists > 0;
}

AttrId File::OpenAttribute(const std::string& object, const std::string& name) const {
  auto lock = Lock();
  if (!HasAttribute(object, name))
    throw core::InputError(source_, object, "attribute '" + name + "' is missing");
  AttrId attr(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid()) Fail(object, "cannot open attribute '" + name + "'");
  SpaceId space(H5Aget_space(attr.get()));
  const hssize_t points = space.valid() ? H5Sget_simple_extent_npoints(space.get()) : -1;
  if (points != 1)
    throw core::InputError(
        source_, object,
        "attribute '" + name + "': expected one value, found " + std::to_string(points));
  return attr;
}

namespace {

void WriteAttribute(const File& file, const std::string& object, const std::string& name,
                    hid_t type, const void* value) {
  auto lock = Lock();
  if (H5Aexists_by_name(file.id(), object.c_str(), name.c_str(), H5P_DEFAULT) > 0)
    H5Adelete_by_name(file.id(), object.c_str(), name.c_str(), H5P_DEFAULT);
  SpaceId space(H5Screate(H5S_SCALAR));
  AttrId attr(H5Acreate_by_name(file.id(), object.c_str(), name.c_str(), type, space.get(),
                                H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid()) file.Fail(object, "cannot create attribute '" + name + "'");
  if (H5Awrite(attr.get(), type, value) < 0)
    file.Fail(object, "cannot write attribute '" + name + "'");
}

std::string ClassName(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER:
      return "an integer";
    case H5T_FLOAT:
      return "a float";
    case H5T_STRING:
      return "a string";
    case H5T_COMPOUND:
      return "a compound";
    case H5T_ARRAY:
      return "an array";
    case H5T_VLEN:
      return "a variable-length sequence";
    case H5T_ENUM:
      return "an enum";
    default:
      return "another type";
  }
}

}  // namespace

void File::SetStringAttribute(const std::string& object, const std::string& name,
                              const std::string& value) {
  auto lock = Lock();
  TypeId type = MakeStringType(source_, object);
  const char* text = value.c_str();
  WriteAttribute(*this, object, name, type.get(), &text);
}

void File::SetIntAttribute(const std::string& object, const std::string& name, int64_t value) {
  auto lock = Lock();
  WriteAttribute(*this, object, name, H5T_STD_I64LE, &value);
}

void File::SetDoubleAttribute(const std::string& object, const std::string& name, double value) {
  auto lock = Lock();
  WriteAttribute(*this, object, name, H5T_IEEE_F64LE, &value);
}

std::string File::StringAttribute(const std::string& object, const std::string& name) const {
  auto lock = Lock();
  AttrId attr = OpenAttribute(object, name);
  TypeId type(H5Aget_type(attr.get()));
  const H5T_class_t cls = type.valid() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
  if (cls != H5T_STRING)
    throw core::InputError(source_, object,
                           "attribute '" + name + "': expected a string, found " + ClassName(cls));
  if (H5Tis_variable_str(type.get()) > 0) {
    TypeId mem = MakeStringType(source_, object);
    char* text = nullptr;
    if (H5Aread(attr.get(), mem.get(), &text) < 0) {
      H5free_memory(text);
      Fail(object, "cannot read attribute '" + name + "'");
    }
    std::string value = text ? text : "";
    H5free_memory(text);
    return value;
  }
  const size_t size = H5Tget_size(type.get());
  if (size == 0 || size > size_)
    throw core::InputError(source_, object,
                           "attribute '" + name + "': string of " + std::to_string(size) +
                               " bytes cannot fit in a file of " + std::to_string(size_));
  std::vector<char> buffer(size + 1, '\0');
  if (H5Aread(attr.get(), type.get(), buffer.data()) < 0)
    Fail(object, "cannot read attribute '" + name + "'");
  return std::string(buffer.data(), strnlen(buffer.data(), size));
}

int64_t File::IntAttribute(const std::string& object, const std::string& name) const {
  auto lock = Lock();
  AttrId attr = OpenAttribute(object, name);
  TypeId type(H5Aget_type(attr.get()));
  const H5T_class_t cls = type.valid() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
  if (cls != H5T_INTEGER)
    throw core::InputError(
        source_, object, "attribute '" + name + "': expected an integer, found " + ClassName(cls));
  int64_t value = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0)
    Fail(object, "cannot read attribute '" + name + "'");
  return value;
}

double File::DoubleAttribute(const std::string& object, const std::string& name) const {
  auto lock = Lock();
  AttrId attr = OpenAttribute(object, name);
  TypeId type(H5Aget_type(attr.get()));
  const H5T_class_t cls = type.valid() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
  if (cls != H5T_FLOAT && cls != H5T_INTEGER)
    throw core::InputError(source_, object,
                           "attribute '" + name + "': expected a number, found " + ClassName(cls));
  double value = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &value) < 0)
    Fail(object, "cannot read attribute '" + name + "'");
  return value;
}

// ---------------------------------------------------------------- ArrayInfo

int64_t ArrayInfo::elements() const {
  int64_t n = 1;
  for (const int64_t d : dims) {
    if (d < 0) return -1;
    if (d != 0 && n > std::numeric_limits<int64_t>::max() / d) return -1;
    n *= d;
  }
  return n;
}

std::string ArrayInfo::ShapeString() const {
  std::string out = "(";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) out += ", ";
    out += std::to_string(dims[i]);
  }
  if (dims.size() == 1) out += ",";
  return out + ")";
}

std::string ArrayInfo::Describe() const {
  std::string type;
  switch (type_class) {
    case TypeClass::kInteger:
      type = (is_signed ? "int" : "uint") + std::to_string(8 * type_size);
      break;
    case TypeClass::kFloat:
      type = "float" + std::to_string(8 * type_size);
      break;
    case TypeClass::kString:
      type = variable_string ? "string" : "fixed-length string";
      break;
    case TypeClass::kOther:
      type = "unsupported type";
      break;
  }
  return type + " " + ShapeString();
}

// ---------------------------------------------------------------- Array

Array::Array(const File* file, std::string path, DatasetId id)
    : file_(file), path_(std::move(path)), id_(std::move(id)) {}

Array Array::Open(const File& file, const std::string& path) {
  auto lock = Lock();
  const ObjectKind kind = file.Kind(path);
  if (kind == ObjectKind::kMissing) throw core::InputError(file.source(), path, "is missing");
  if (kind != ObjectKind::kDataset) throw core::InputError(file.source(), path, "is not a dataset");
  PlistId dapl(H5Pcreate(H5P_DATASET_ACCESS));
  if (dapl.valid()) H5Pset_chunk_cache(dapl.get(), kChunkCacheSlots, kChunkCacheBytes, 0.75);
  DatasetId id(H5Dopen2(file.id(), path.c_str(), dapl.valid() ? dapl.get() : H5P_DEFAULT));
  if (!id.valid()) file.Fail(path, "cannot open dataset");
  Array array(&file, path, std::move(id));
  array.Inspect();
  return array;
}

void Array::Inspect() {
  auto lock = Lock();
  const std::string& source = file_->source();
  TypeId type(H5Dget_type(id_.get()));
  if (!type.valid()) Fail(source, path_, "cannot read the element type");
  const H5T_class_t cls = H5Tget_class(type.get());
  info_.type_size = H5Tget_size(type.get());
  if (cls == H5T_INTEGER) {
    info_.type_class = TypeClass::kInteger;
    info_.is_signed = H5Tget_sign(type.get()) == H5T_SGN_2;
  } else if (cls == H5T_FLOAT) {
    info_.type_class = TypeClass::kFloat;
  } else if (cls == H5T_STRING) {
    info_.type_class = TypeClass::kString;
    info_.variable_string = H5Tis_variable_str(type.get()) > 0;
  }
  H5Eclear2(H5E_DEFAULT);

  SpaceId space(H5Dget_space(id_.get()));
  const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
  if (rank < 0 || rank > H5S_MAX_RANK) Fail(source, path_, "cannot read the dataspace");
  std::vector<hsize_t> dims(rank);
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0)
    Fail(source, path_, "cannot read the dimensions");
  bool absurd = false;
  for (const hsize_t d : dims) {
    absurd |= d > (hsize_t{1} << 62);
    info_.dims.push_back(static_cast<int64_t>(std::min<hsize_t>(d, hsize_t{1} << 62)));
  }

  PlistId dcpl(H5Dget_create_plist(id_.get()));
  if (!dcpl.valid()) Fail(source, path_, "cannot read the storage properties");
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  layout_ = static_cast<int>(layout);
  if (layout == H5D_CHUNKED) {
    std::vector<hsize_t> chunk(rank > 0 ? rank : 1);
    const int chunk_rank = H5Pget_chunk(dcpl.get(), rank, chunk.data());
    if (chunk_rank != rank) {
      unreadable_ = "chunk rank differs from the dataset rank";
    } else {
      for (int i = 0; i < rank; ++i)
        info_.chunk.push_back(static_cast<int64_t>(std::min<hsize_t>(chunk[i], hsize_t{1} << 40)));
    }
  } else if (layout != H5D_CONTIGUOUS && layout != H5D_COMPACT) {
    unreadable_ = "storage layout is not supported (only chunked, contiguous, compact)";
  }
  const int external = H5Pget_external_count(dcpl.get());
  if (external != 0 && unreadable_.empty()) unreadable_ = "external storage is not supported";

  const int nfilters = H5Pget_nfilters(dcpl.get());
  if (nfilters < 0 || nfilters > 32) {
    if (unreadable_.empty()) unreadable_ = "cannot read the filter pipeline";
  }
  for (int i = 0; i < std::max(0, std::min(nfilters, 32)); ++i) {
    unsigned flags = 0, config = 0;
    size_t cd_count = 8;
    unsigned cd[8] = {0};
    const H5Z_filter_t filter = H5Pget_filter2(dcpl.get(), static_cast<unsigned>(i), &flags,
                                               &cd_count, cd, 0, nullptr, &config);
    info_.filters.push_back(static_cast<int>(filter));
    if (filter == H5Z_FILTER_SHUFFLE) shuffle_element_size_ = cd_count >= 1 ? cd[0] : 0;
  }
  H5Eclear2(H5E_DEFAULT);
  info_.storage_bytes = H5Dget_storage_size(id_.get());
  H5Eclear2(H5E_DEFAULT);

  // Only the filters we write are decoded: anything else (szip, nbit,
  // scale-offset, a repeated deflate that could expand a millionfold) is refused.
  bool seen[3] = {false, false, false};
  int last = -1;
  bool ordered = true;
  for (const int f : info_.filters) {
    const int slot = f == H5Z_FILTER_SHUFFLE      ? 0
                     : f == H5Z_FILTER_DEFLATE    ? 1
                     : f == H5Z_FILTER_FLETCHER32 ? 2
                                                  : -1;
    if (slot < 0 || seen[slot]) {
      if (unreadable_.empty())
        unreadable_ = "filter pipeline is not supported (filter id " + std::to_string(f) +
                      "; dsag reads shuffle, deflate and fletcher32, each once)";
      continue;
    }
    seen[slot] = true;
    ordered &= slot > last;
    last = slot;
  }

  const bool numeric =
      info_.type_class == TypeClass::kInteger || info_.type_class == TypeClass::kFloat;
  if (unreadable_.empty()) {
    if (info_.type_class == TypeClass::kOther)
      unreadable_ = "element type is not supported";
    else if (numeric && (info_.type_size == 0 || info_.type_size > 8))
      unreadable_ = "element size " + std::to_string(info_.type_size) + " is not supported";
    else if (info_.type_class == TypeClass::kString && !info_.variable_string)
      unreadable_ = "fixed-length strings are not supported (expected variable-length strings)";
  }
  const int64_t elements = info_.elements();
  if (unreadable_.empty() && (absurd || elements < 0))
    unreadable_ = "dimensions " + info_.ShapeString() + " overflow";

  // The bound on what the bytes in the file can decode to.
  const uint64_t stored = std::min<uint64_t>(info_.storage_bytes, file_->size());
  const uint64_t limit = stored * kMaxExpansion + kSizeSlack;
  const uint64_t element_bytes = std::max<size_t>(info_.type_size, 1);
  if (unreadable_.empty() && elements >= 0 &&
      static_cast<uint64_t>(elements) > limit / element_bytes)
    unreadable_ = "declares " + std::to_string(elements) + " elements of " +
                  std::to_string(element_bytes) + " bytes, more than its " +
                  std::to_string(info_.storage_bytes) + " stored bytes could hold";
  if (unreadable_.empty() && !info_.chunk.empty()) {
    uint64_t chunk_elements = 1;
    bool overflow = false;
    for (const int64_t c : info_.chunk) {
      if (c <= 0) overflow = true;
      if (c > 0 && chunk_elements > kMaxChunkBytes / static_cast<uint64_t>(c)) overflow = true;
      if (!overflow) chunk_elements *= static_cast<uint64_t>(c);
    }
    const uint64_t chunk_limit =
        std::min<uint64_t>(kMaxChunkBytes, file_->size() * kMaxExpansion + kSizeSlack);
    if (overflow || chunk_elements * element_bytes > chunk_limit) {
      unreadable_ = "chunks are larger than " + std::to_string(chunk_limit) + " bytes";
    } else {
      // Every written chunk costs the file at least a few bytes; far more chunks
      // than that could only be unwritten ones, each a separate library call.
      uint64_t chunks = 1;
      for (size_t k = 0; k < info_.dims.size() && chunks <= file_->size(); ++k) {
        const uint64_t c = static_cast<uint64_t>(info_.chunk[k]);
        chunks *= (static_cast<uint64_t>(info_.dims[k]) + c - 1) / c;
      }
      if (chunks > std::max<uint64_t>(64, file_->size() / 8))
        unreadable_ = "has more chunks than its file could hold";
    }
  }

  // The direct path decodes whole-row chunks through our own filter code.
  direct_ok_ = unreadable_.empty() && numeric && ordered && !info_.chunk.empty() &&
               !info_.dims.empty() && info_.chunk[0] > 0;
  for (size_t k = 1; direct_ok_ && k < info_.dims.size(); ++k)
    direct_ok_ = info_.chunk[k] == info_.dims[k] && info_.dims[k] > 0;
  if (seen[0] && shuffle_element_size_ != info_.type_size) direct_ok_ = false;
}

template <typename T>
int64_t Array::RowBytes() const {
  int64_t bytes = sizeof(T);
  for (size_t k = 1; k < info_.dims.size(); ++k) bytes *= info_.dims[k];
  return bytes;
}

template <typename T>
Array Array::Create(File& file, const std::string& path, const std::vector<int64_t>& dims,
                    const ArrayLayout& layout) {
  auto lock = Lock();
  if (dims.empty()) throw core::InputError(file.source(), path, "cannot create a scalar array");
  const int rank = static_cast<int>(dims.size());
  std::vector<hsize_t> current(rank), maximum(rank), chunk(rank);
  int64_t row_bytes = sizeof(T);
  for (int k = 0; k < rank; ++k) {
    if (dims[k] < 0 || (k > 0 && dims[k] == 0))
      throw core::InputError(file.source(), path, "cannot create an array with a zero axis");
    current[k] = maximum[k] = chunk[k] = static_cast<hsize_t>(dims[k]);
    if (k > 0) row_bytes *= dims[k];
  }
  // Fixed extents give HDF5's compact chunk indexes (single chunk, fixed
  // array); an empty array needs an unlimited axis to be chunked at all.
  maximum[0] = dims[0] > 0 ? current[0] : H5S_UNLIMITED;
  const int64_t max_rows = std::max<int64_t>(1, static_cast<int64_t>(kMaxChunkBytes) / row_bytes);
  chunk[0] =
      static_cast<hsize_t>(std::clamp<int64_t>(std::min(layout.chunk_rows, dims[0]), 1, max_rows));

  SpaceId space(H5Screate_simple(rank, current.data(), maximum.data()));
  PlistId dcpl(H5Pcreate(H5P_DATASET_CREATE));
  PlistId lcpl(H5Pcreate(H5P_LINK_CREATE));
  if (!space.valid() || !dcpl.valid() || !lcpl.valid() ||
      H5Pset_chunk(dcpl.get(), rank, chunk.data()) < 0 ||
      (layout.shuffle && H5Pset_shuffle(dcpl.get()) < 0) ||
      (layout.deflate_level > 0 &&
       H5Pset_deflate(dcpl.get(), static_cast<unsigned>(layout.deflate_level)) < 0) ||
      (layout.fletcher32 && H5Pset_fletcher32(dcpl.get()) < 0) ||
      H5Pset_obj_track_times(dcpl.get(), 0) < 0 ||
      H5Pset_create_intermediate_group(lcpl.get(), 0) < 0)
    file.Fail(path, "cannot set up the dataset properties");
  DatasetId id(H5Dcreate2(file.id(), path.c_str(), FileType<T>(), space.get(), lcpl.get(),
                          dcpl.get(), H5P_DEFAULT));
  if (!id.valid()) file.Fail(path, "cannot create dataset");
  Array array(&file, path, std::move(id));
  array.Inspect();
  return array;
}

Array Array::CreateStrings(File& file, const std::string& path, int64_t rows,
                           const ArrayLayout& layout) {
  auto lock = Lock();
  hsize_t current = static_cast<hsize_t>(std::max<int64_t>(rows, 0));
  hsize_t maximum = rows > 0 ? current : H5S_UNLIMITED;
  hsize_t chunk = static_cast<hsize_t>(
      std::clamp<int64_t>(std::min(layout.chunk_rows, rows), 1, int64_t{1} << 16));
  TypeId type = MakeStringType(file.source(), path);
  SpaceId space(H5Screate_simple(1, &current, &maximum));
  PlistId dcpl(H5Pcreate(H5P_DATASET_CREATE));
  PlistId lcpl(H5Pcreate(H5P_LINK_CREATE));
  // HDF5 1.10 applies no filter to variable-length data (optional ones are
  // dropped, fletcher32 is refused), so string arrays are stored unfiltered.
  if (!space.valid() || !dcpl.valid() || !lcpl.valid() || H5Pset_chunk(dcpl.get(), 1, &chunk) < 0 ||
      H5Pset_obj_track_times(dcpl.get(), 0) < 0 ||
      H5Pset_create_intermediate_group(lcpl.get(), 0) < 0)
    file.Fail(path, "cannot set up the dataset properties");
  DatasetId id(H5Dcreate2(file.id(), path.c_str(), type.get(), space.get(), lcpl.get(), dcpl.get(),
                          H5P_DEFAULT));
  if (!id.valid()) file.Fail(path, "cannot create dataset");
  Array array(&file, path, std::move(id));
  array.Inspect();
  return array;
}

void Array::CheckRows(int64_t row_begin, int64_t num_rows, const char* what) const {
  if (info_.dims.empty())
    throw core::InputError(file_->source(), path_,
                           std::string("cannot ") + what + " rows of a scalar");
  if (row_begin < 0 || num_rows < 0 || row_begin > info_.dims[0] - num_rows)
    throw core::InputError(file_->source(), path_,
                           std::string("cannot ") + what + " rows " + std::to_string(row_begin) +
                               "+" + std::to_string(num_rows) + " of an array with " +
                               std::to_string(info_.dims[0]) + " rows");
}

namespace {

// File and memory dataspaces selecting rows [row_begin, row_begin + num_rows).
void SelectRows(const File& file, const std::string& path, hid_t dataset, const ArrayInfo& info,
                int64_t row_begin, int64_t num_rows, SpaceId* file_space, SpaceId* mem_space) {
  const size_t rank = info.dims.size();
  std::vector<hsize_t> start(rank, 0), count(rank);
  for (size_t k = 0; k < rank; ++k) count[k] = static_cast<hsize_t>(info.dims[k]);
  start[0] = static_cast<hsize_t>(row_begin);
  count[0] = static_cast<hsize_t>(num_rows);
  *file_space = SpaceId(H5Dget_space(dataset));
  *mem_space = SpaceId(H5Screate_simple(static_cast<int>(rank), count.data(), nullptr));
  if (!file_space->valid() || !mem_space->valid() ||
      H5Sselect_hyperslab(file_space->get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                          nullptr) < 0)
    file.Fail(path, "cannot select " + RowRange(row_begin, row_begin + num_rows));
}

}  // namespace

template <typename T>
void Array::WriteRows(int64_t row_begin, int64_t num_rows, const T* data) {
  CheckRows(row_begin, num_rows, "write");
  if (num_rows == 0) return;
  auto lock = Lock();
  SpaceId file_space, mem_space;
  SelectRows(*file_, path_, id_.get(), info_, row_begin, num_rows, &file_space, &mem_space);
  if (H5Dwrite(id_.get(), NativeType<T>(), mem_space.get(), file_space.get(), H5P_DEFAULT, data) <
      0)
    file_->Fail(path_, "cannot write " + RowRange(row_begin, row_begin + num_rows));
}

void Array::WriteStrings(const std::vector<std::string>& values) {
  if (info_.dims.size() != 1 || static_cast<int64_t>(values.size()) != info_.dims[0])
    throw core::InputError(file_->source(), path_,
                           "expected " + std::to_string(info_.rows()) + " strings, got " +
                               std::to_string(values.size()));
  if (values.empty()) return;
  std::vector<const char*> pointers;
  pointers.reserve(values.size());
  for (const auto& v : values) pointers.push_back(v.c_str());
  auto lock = Lock();
  TypeId type = MakeStringType(file_->source(), path_);
  if (H5Dwrite(id_.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0)
    file_->Fail(path_, "cannot write strings");
}

template <typename T>
void Array::ReadRowsByHdf5(int64_t row_begin, int64_t num_rows, T* out) const {
  auto lock = Lock();
  SpaceId file_space, mem_space;
  SelectRows(*file_, path_, id_.get(), info_, row_begin, num_rows, &file_space, &mem_space);
  if (H5Dread(id_.get(), NativeType<T>(), mem_space.get(), file_space.get(), H5P_DEFAULT, out) <
      0) {
    const std::string stack = TakeErrorStack();
    const bool checksum = stack.find("Fletcher32") != std::string::npos ||
                          stack.find("checksum") != std::string::npos;
    throw core::InputError(
        file_->source(), path_,
        std::string(checksum ? "checksum error while reading " : "cannot read ") +
            RowRange(row_begin, row_begin + num_rows) + ": " + stack);
  }
}

template <typename T>
bool Array::ReadRowsDirect(int64_t row_begin, int64_t num_rows, T* out) const {
  if (!direct_ok_) return false;
  {
    auto lock = Lock();
    TypeId type(H5Dget_type(id_.get()));
    const htri_t same = type.valid() ? H5Tequal(type.get(), NativeType<T>()) : -1;
    H5Eclear2(H5E_DEFAULT);
    if (same <= 0) return false;  // HDF5 converts other types.
  }
  const int64_t c0 = info_.chunk[0];
  const size_t row_bytes = static_cast<size_t>(RowBytes<T>());
  const size_t chunk_bytes = static_cast<size_t>(c0) * row_bytes;
  const size_t chunk_elements = chunk_bytes / sizeof(T);
  const int64_t row_end = row_begin + num_rows;
  const int64_t first = row_begin / c0;
  const int64_t count = (row_end - 1) / c0 - first + 1;
  const uint64_t max_raw = std::min<uint64_t>(chunk_bytes + chunk_bytes / 16 + 1024, file_->size());
  const size_t rank = info_.dims.size();
  // Chunks are decoded in batches so the bookkeeping stays small for any row count.
  constexpr int64_t kBatch = 256;
  std::vector<std::string> errors;
  std::vector<char> unallocated;
  int64_t batch_first = 0;

  auto decode = [&](int64_t k) {
    const int64_t chunk_row = (first + k) * c0;
    const int64_t copy_begin = std::max(row_begin, chunk_row);
    const int64_t copy_end = std::min(row_end, chunk_row + c0);
    const std::string where = "the chunk holding " + RowRange(chunk_row, chunk_row + c0);
    std::vector<hsize_t> offset(rank, 0);
    offset[0] = static_cast<hsize_t>(chunk_row);
    thread_local Scratch raw_scratch, inflate_scratch;
    uint8_t* raw = nullptr;
    size_t raw_size = 0;
    uint32_t mask = 0;
    {
      auto lock = Lock();
      hsize_t stored = 0;
      if (H5Dget_chunk_storage_size(id_.get(), offset.data(), &stored) < 0) {
        errors[k - batch_first] = "cannot locate " + where + ": " + TakeErrorStack();
        return;
      }
      if (stored == 0) {
        unallocated[k - batch_first] = 1;  // Never written: HDF5 supplies the fill value.
        return;
      }
      if (stored > max_raw) {
        errors[k - batch_first] = where + " claims " + std::to_string(stored) +
                                  " stored bytes, more than its " + std::to_string(chunk_bytes) +
                                  " bytes can take";
        return;
      }
      raw_size = static_cast<size_t>(stored);
      raw = raw_scratch.Get(raw_size);
      if (H5Dread_chunk(id_.get(), H5P_DEFAULT, offset.data(), &mask, raw) < 0) {
        errors[k - batch_first] = "cannot read " + where + ": " + TakeErrorStack();
        return;
      }
    }
    const uint8_t* data = raw;
    size_t size = raw_size;
    bool shuffled = false;
    bool checksummed = false;  // Fletcher-32 verified the deflated bytes already.
    for (int i = static_cast<int>(info_.filters.size()) - 1; i >= 0; --i) {
      if (i < 32 && (mask & (1u << i))) continue;  // The writer skipped this filter.
      const int filter = info_.filters[i];
      if (filter == H5Z_FILTER_FLETCHER32) {
        checksummed = true;
        if (size < 4) {
          errors[k - batch_first] = "checksum error in " + where + ": too short to hold a checksum";
          return;
        }
        size -= 4;
        const uint32_t stored = static_cast<uint32_t>(data[size]) |
                                (static_cast<uint32_t>(data[size + 1]) << 8) |
                                (static_cast<uint32_t>(data[size + 2]) << 16) |
                                (static_cast<uint32_t>(data[size + 3]) << 24);
        const uint32_t computed = Fletcher32(data, size);
        if (stored != computed && stored != SwapHalves(computed)) {
          char text[64];
          std::snprintf(text, sizeof(text), "stored 0x%08x, computed 0x%08x", stored, computed);
          errors[k - batch_first] = "checksum error (Fletcher32) in " + where + ": " + text;
          return;
        }
      } else if (filter == H5Z_FILTER_DEFLATE) {
        uint8_t* inflated = inflate_scratch.Get(chunk_bytes);
        thread_local Inflater inflater;
        const std::string e = inflater.Run(data, size, inflated, chunk_bytes, checksummed);
        if (!e.empty()) {
          errors[k - batch_first] =
              where + " does not inflate to its " + std::to_string(chunk_bytes) + " bytes: " + e;
          return;
        }
        data = inflated;
        size = chunk_bytes;
      } else if (filter == H5Z_FILTER_SHUFFLE) {
        shuffled = true;
      }
    }
    if (size != chunk_bytes) {
      errors[k - batch_first] = where + " holds " + std::to_string(size) + " bytes, expected " +
                                std::to_string(chunk_bytes);
      return;
    }
    uint8_t* dst = reinterpret_cast<uint8_t*>(out) + (copy_begin - row_begin) * row_bytes;
    const size_t e0 = static_cast<size_t>(copy_begin - chunk_row) * (row_bytes / sizeof(T));
    const size_t e1 = static_cast<size_t>(copy_end - chunk_row) * (row_bytes / sizeof(T));
    if (shuffled && sizeof(T) > 1) {
      Unshuffle<sizeof(T)>(data, chunk_elements, e0, e1, dst);
    } else {
      std::memcpy(dst, data + e0 * sizeof(T), (e1 - e0) * sizeof(T));
    }
    raw_scratch.Trim();
    inflate_scratch.Trim();
  };

  for (batch_first = 0; batch_first < count; batch_first += kBatch) {
    const int64_t batch_end = std::min(count, batch_first + kBatch);
    errors.assign(batch_end - batch_first, std::string());
    unallocated.assign(batch_end - batch_first, 0);
    tbb::parallel_for(tbb::blocked_range<int64_t>(batch_first, batch_end, 1),
                      [&](const tbb::blocked_range<int64_t>& range) {
                        for (int64_t k = range.begin(); k != range.end(); ++k) decode(k);
                      });
    // Report the first failing chunk, so the message does not depend on timing.
    for (const auto& error : errors)
      if (!error.empty()) throw core::InputError(file_->source(), path_, error);
    for (int64_t k = batch_first; k < batch_end; ++k) {
      if (!unallocated[k - batch_first]) continue;
      const int64_t chunk_row = (first + k) * c0;
      const int64_t b = std::max(row_begin, chunk_row);
      const int64_t e = std::min(row_end, chunk_row + c0);
      ReadRowsByHdf5(b, e - b, out + (b - row_begin) * (row_bytes / sizeof(T)));
    }
  }
  return true;
}

template <typename T>
void Array::ReadRows(int64_t row_begin, int64_t num_rows, T* out) const {
  if (!unreadable_.empty()) throw core::InputError(file_->source(), path_, unreadable_);
  if (info_.type_class != TypeClass::kInteger && info_.type_class != TypeClass::kFloat)
    throw core::InputError(file_->source(), path_, "expected numbers, found " + info_.Describe());
  CheckRows(row_begin, num_rows, "read");
  if (num_rows == 0 || RowBytes<T>() == 0) return;
  if (!ReadRowsDirect(row_begin, num_rows, out)) ReadRowsByHdf5(row_begin, num_rows, out);
}

template <typename T>
std::vector<T> Array::ReadAll() const {
  if (!unreadable_.empty()) throw core::InputError(file_->source(), path_, unreadable_);
  std::vector<T> out(static_cast<size_t>(info_.elements()));
  if (info_.dims.empty()) {
    if (info_.type_class != TypeClass::kInteger && info_.type_class != TypeClass::kFloat)
      throw core::InputError(file_->source(), path_, "expected numbers, found " + info_.Describe());
    auto lock = Lock();
    if (H5Dread(id_.get(), NativeType<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      file_->Fail(path_, "cannot read");
    return out;
  }
  ReadRows(0, info_.dims[0], out.data());
  return out;
}

void Array::CheckStringReferences(int64_t row_begin, int64_t num_rows) const {
  auto lock = Lock();
  const unsigned O = file_->sizeof_offsets();
  const size_t element = 4 + O + 4;  // Length, collection address, object index.
  if (!file_->has_bytes()) return;   // A file we are writing: our own strings.
  std::vector<uint8_t> raw(static_cast<size_t>(num_rows) * element, 0);
  auto fail = [&](const std::string& what) {
    throw core::InputError(file_->source(), path_, what);
  };
  if (layout_ == H5D_CONTIGUOUS) {
    const haddr_t offset = H5Dget_offset(id_.get());
    H5Eclear2(H5E_DEFAULT);
    if (offset == HADDR_UNDEF) return;  // Never written: every string is empty.
    if (!file_->ReadRaw(offset + static_cast<uint64_t>(row_begin) * element, raw.size(),
                        raw.data()))
      fail("string references lie outside the file");
  } else if (layout_ == H5D_CHUNKED && info_.chunk.size() == 1 && info_.filters.empty()) {
    const int64_t c0 = info_.chunk[0];
    std::vector<uint8_t> chunk(static_cast<size_t>(c0) * element);
    for (int64_t k = row_begin / c0; k <= (row_begin + num_rows - 1) / c0; ++k) {
      hsize_t offset = static_cast<hsize_t>(k * c0), stored = 0;
      if (H5Dget_chunk_storage_size(id_.get(), &offset, &stored) < 0)
        file_->Fail(path_, "cannot locate a chunk of string references");
      if (stored == 0) continue;  // Never written: empty strings.
      if (stored != chunk.size())
        fail("a chunk of string references holds " + std::to_string(stored) + " bytes, expected " +
             std::to_string(chunk.size()));
      uint32_t mask = 0;
      if (H5Dread_chunk(id_.get(), H5P_DEFAULT, &offset, &mask, chunk.data()) < 0)
        file_->Fail(path_, "cannot read a chunk of string references");
      const int64_t b = std::max(row_begin, k * c0),
                    e = std::min(row_begin + num_rows, (k + 1) * c0);
      std::memcpy(raw.data() + (b - row_begin) * element, chunk.data() + (b - k * c0) * element,
                  static_cast<size_t>(e - b) * element);
    }
  } else {
    fail("string arrays must be chunked without filters or contiguous");
  }
  for (int64_t r = 0; r < num_rows; ++r) {
    const uint8_t* p = raw.data() + r * element;
    uint64_t length = 0, address = 0, index = 0;
    for (unsigned i = 0; i < 4; ++i) length |= static_cast<uint64_t>(p[i]) << (8 * i);
    for (unsigned i = 0; i < O && i < 8; ++i) address |= static_cast<uint64_t>(p[4 + i]) << (8 * i);
    for (unsigned i = 0; i < 4; ++i) index |= static_cast<uint64_t>(p[4 + O + i]) << (8 * i);
    if (address == 0) continue;  // A null string.
    const std::string who = "string " + std::to_string(row_begin + r);
    const auto& objects = file_->HeapCollection(address);
    const auto it = objects.find(static_cast<unsigned>(index));
    if (index == 0 || index > 0xffff || it == objects.end())
      fail(who + " refers to heap object " + std::to_string(index) +
           ", which the collection at byte " + std::to_string(address) + " does not hold");
    if (it->second != length)
      fail(who + " claims " + std::to_string(length) + " bytes but its heap object holds " +
           std::to_string(it->second));
  }
}

std::vector<std::string> Array::ReadStrings() const {
  if (info_.type_class != TypeClass::kString || !info_.variable_string || info_.dims.size() != 1)
    throw core::InputError(
        file_->source(), path_,
        "expected a 1-D array of variable-length strings, found " + info_.Describe());
  if (!unreadable_.empty()) throw core::InputError(file_->source(), path_, unreadable_);
  const int64_t n = info_.dims[0];
  std::vector<std::string> values;
  // Read in slabs and bound the total: many elements may point at one large
  // heap object, which would otherwise be copied once per element.
  constexpr int64_t kSlab = 256;
  uint64_t total = 0;
  std::vector<char*> pointers;
  auto lock = Lock();
  TypeId type = MakeStringType(file_->source(), path_);
  // HDF5 allocates the strings through our arena and we free them all
  // ourselves: a read that fails half-way (a damaged heap) leaves strings
  // behind in HDF5's conversion buffer that nothing else would free.
  VlenArena arena;
  PlistId dxpl(H5Pcreate(H5P_DATASET_XFER));
  if (!dxpl.valid() ||
      H5Pset_vlen_mem_manager(dxpl.get(), ArenaAlloc, &arena, ArenaFree, &arena) < 0)
    file_->Fail(path_, "cannot set up the string read");
  for (int64_t begin = 0; begin < n; begin += kSlab) {
    const int64_t rows = std::min(kSlab, n - begin);
    SpaceId file_space, mem_space;
    SelectRows(*file_, path_, id_.get(), info_, begin, rows, &file_space, &mem_space);
    CheckStringReferences(begin, rows);
    pointers.assign(static_cast<size_t>(rows), nullptr);
    arena.Reset(static_cast<size_t>(rows));
    if (H5Dread(id_.get(), type.get(), mem_space.get(), file_space.get(), dxpl.get(),
                pointers.data()) < 0) {
      const std::string stack = TakeErrorStack();
      const bool checksum = stack.find("Fletcher32") != std::string::npos ||
                            stack.find("checksum") != std::string::npos;
      throw core::InputError(
          file_->source(), path_,
          std::string(checksum ? "checksum error while reading strings " : "cannot read strings ") +
              RowRange(begin, begin + rows) + ": " + stack);
    }
    for (const char* p : pointers) {
      values.emplace_back(p ? p : "");
      total += values.back().size();
    }
    if (total > file_->size() + kSizeSlack)
      throw core::InputError(
          file_->source(), path_,
          "strings total more bytes than the file holds (" + std::to_string(total) + ")");
  }
  return values;
}

template <typename T>
void WriteArray(File& file, const std::string& path, const std::vector<int64_t>& dims,
                const std::vector<T>& data, const ArrayLayout& layout) {
  Array array = Array::Create<T>(file, path, dims, layout);
  if (static_cast<int64_t>(data.size()) != array.info().elements())
    throw core::InputError(file.source(), path,
                           "expected " + std::to_string(array.info().elements()) + " values, got " +
                               std::to_string(data.size()));
  array.WriteRows<T>(0, dims[0], data.data());
}

void WriteStringArray(File& file, const std::string& path, const std::vector<std::string>& values,
                      const ArrayLayout& layout) {
  Array array = Array::CreateStrings(file, path, static_cast<int64_t>(values.size()), layout);
  array.WriteStrings(values);
}

#define DSAG_H5_INSTANTIATE(T)                                                            \
  template Array Array::Create<T>(File&, const std::string&, const std::vector<int64_t>&, \
                                  const ArrayLayout&);                                    \
  template int64_t Array::RowBytes<T>() const;                                            \
  template void Array::WriteRows<T>(int64_t, int64_t, const T*);                          \
  template void Array::ReadRows<T>(int64_t, int64_t, T*) const;                           \
  template std::vector<T> Array::ReadAll<T>() const;                                      \
  template void WriteArray<T>(File&, const std::string&, const std::vector<int64_t>&,     \
                              const std::vector<T>&, const ArrayLayout&);
DSAG_H5_INSTANTIATE(float)
DSAG_H5_INSTANTIATE(double)
DSAG_H5_INSTANTIATE(int32_t)
DSAG_H5_INSTANTIATE(int64_t)
DSAG_H5_INSTANTIATE(uint8_t)
#undef DSAG_H5_INSTANTIATE

}  // namespace dsag::formats::h5
