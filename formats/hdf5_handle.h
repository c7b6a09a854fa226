// A small RAII layer over the HDF5 1.10 C API, used by the dataset file
// (formats/dataset.h). No HDF5 C++ API.
//
// Thread safety: Debian's libhdf5 is the serial build, which is not thread
// safe. Every HDF5 call made through this layer holds one process-wide
// recursive mutex (h5::Lock()), so callers may use these classes from several
// threads (TBB tasks) at once; the HDF5 calls themselves run one at a time.
// The chunk decoding of Array::ReadRows (checksum, inflate, unshuffle) runs
// outside the lock, in parallel. Never call ReadRows while holding Lock():
// its worker tasks take the lock themselves.
//
// Errors: HDF5's automatic error printing is turned off; a failing call throws
// core::InputError(file, object path, what failed + HDF5's error-stack message).
//
// Reads are bounded: an array whose declared size could not come from the
// file's bytes (even at deflate's best ratio), or whose chunks are larger than
// kMaxChunkBytes, is refused before anything is allocated.
#pragma once

#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace dsag::formats::h5 {

// The lock that serialises every HDF5 call in the process. Also initialises
// the library once and turns off its automatic error printing.
std::unique_lock<std::recursive_mutex> Lock();

// Move-only owner of one HDF5 identifier, closed with `Close` on destruction.
template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& other) noexcept : id_(other.release()) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = other.release();
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  hid_t release() {
    const hid_t id = id_;
    id_ = H5I_INVALID_HID;
    return id;
  }
  void reset() {
    if (id_ >= 0) {
      auto lock = Lock();
      Close(id_);
      H5Eclear2(H5E_DEFAULT);  // A failed close during unwinding must not leak into the next call.
    }
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

using FileId = Handle<H5Fclose>;
using GroupId = Handle<H5Gclose>;
using DatasetId = Handle<H5Dclose>;
using SpaceId = Handle<H5Sclose>;
using TypeId = Handle<H5Tclose>;
using PlistId = Handle<H5Pclose>;
using AttrId = Handle<H5Aclose>;

// The messages of HDF5's current error stack, innermost first, joined by
// "; " (at most a few entries), and clears the stack. Call with Lock() held.
std::string TakeErrorStack();
// Takes the stack; whether a metadata checksum failed in it.
bool StackHasChecksumError();
// Takes the stack; InputError "incorrect metadata checksum" naming `object`
// when a checksum failed in it (a lookup that failed on a damaged header
// must not read as "missing").
void ThrowIfDamaged(const std::string& source, const std::string& object);

// Throws InputError(source, object, what + ": " + TakeErrorStack()); an
// EnvironmentError when the stack holds a driver's ENOSPC, EDQUOT, EIO, EROFS
// or EFBIG; a damaged object's checksum failure is named as such.
[[noreturn]] void Fail(const std::string& source, const std::string& object,
                       const std::string& what);

// Deflate can shrink data about 1032:1 at best; a declared size beyond this
// ratio times the stored bytes cannot be real data.
inline constexpr uint64_t kMaxExpansion = 1100;
// No chunk we write exceeds this; larger ones are refused before HDF5 would
// allocate a buffer for them.
inline constexpr uint64_t kMaxChunkBytes = uint64_t{64} << 20;

enum class ObjectKind { kMissing, kGroup, kDataset, kOther };

// An open HDF5 file (on disk or an in-memory image). Move-only.
class File {
 public:
  // Creates a new file; fails if `path` exists.
  static File Create(const std::string& path);
  // Opens an existing file read-only.
  static File Open(const std::string& path);
  // Opens a copy of `bytes` as a read-only in-memory file (core driver, no
  // file on disk); `source` names it in errors.
  static File OpenImage(const uint8_t* bytes, size_t size, const std::string& source);

  File(File&&) noexcept = default;
  File& operator=(File&&) noexcept = default;
  ~File() = default;

  // Closes the file, flushing it; throws when HDF5 cannot.
  void Close();

  const std::string& source() const { return source_; }
  hid_t id() const { return id_.get(); }
  // Size of the file in bytes, the bound for every read from it.
  uint64_t size() const { return size_; }
  [[noreturn]] void Fail(const std::string& object, const std::string& what) const;

  // What the absolute path `object` names; every link along it is checked,
  // so a missing intermediate group gives kMissing, not an error.
  ObjectKind Kind(const std::string& object) const;
  void CreateGroup(const std::string& object);
  // Names of the links in a group, in HDF5's name order.
  std::vector<std::string> Children(const std::string& group) const;

  // Attributes of the object at `object` ("/" for the root group). Strings are
  // scalar variable-length UTF-8 (h5py reads them as str), ints are int64 and
  // doubles float64. The getters accept any integer / float size and fixed- or
  // variable-length strings, and throw InputError on anything else.
  bool HasAttribute(const std::string& object, const std::string& name) const;
  void SetStringAttribute(const std::string& object, const std::string& name,
                          const std::string& value);
  void SetIntAttribute(const std::string& object, const std::string& name, int64_t value);
  void SetDoubleAttribute(const std::string& object, const std::string& name, double value);
  std::string StringAttribute(const std::string& object, const std::string& name) const;
  int64_t IntAttribute(const std::string& object, const std::string& name) const;
  double DoubleAttribute(const std::string& object, const std::string& name) const;

  // Copies bytes [offset, offset + size) of the file itself (not through
  // HDF5); false when the range is outside the file or the file was created.
  bool ReadRaw(uint64_t offset, size_t size, uint8_t* out) const;
  // Whether ReadRaw can see the file's bytes (not for a file being created).
  bool has_bytes() const { return raw_ != nullptr; }
  // Object sizes (index -> bytes) of the global heap collection at `address`,
  // checked to tile the collection; throws InputError when it does not.
  const std::map<unsigned, uint64_t>& HeapCollection(uint64_t address) const;
  unsigned sizeof_offsets() const { return sizeof_offsets_; }
  unsigned sizeof_lengths() const { return sizeof_lengths_; }

 private:
  struct Raw;
  File(FileId id, std::string source, uint64_t size, std::shared_ptr<Raw> raw);
  AttrId OpenAttribute(const std::string& object, const std::string& name) const;

  FileId id_;
  std::string source_;
  uint64_t size_ = 0;
  std::shared_ptr<Raw> raw_;  // The file's bytes, for checks HDF5 does not make.
  unsigned sizeof_offsets_ = 8, sizeof_lengths_ = 8;
};

// Parses the global heap collection starting at `at` (`available` bytes to the
// end of the file; `lengths` = size of length fields) the way libhdf5 does and
// checks that its objects tile it exactly. Fills `objects` (index -> size) and
// returns "" when sound, else the damage found. libhdf5 1.10 trusts these
// sizes and indexes and copies past its buffers when they lie.
std::string ParseHeapCollection(const uint8_t* at, uint64_t available, unsigned lengths,
                                std::map<unsigned, uint64_t>* objects);

enum class TypeClass { kInteger, kFloat, kString, kOther };

// What an array (HDF5 dataset) holds, read from its metadata only.
struct ArrayInfo {
  TypeClass type_class = TypeClass::kOther;
  size_t type_size = 0;          // Bytes per element in the file.
  bool is_signed = false;        // Integers only.
  bool variable_string = false;  // Strings only: variable- rather than fixed-length.
  std::vector<int64_t> dims;     // Empty for a scalar.
  std::vector<int64_t> chunk;    // Empty unless chunked.
  uint64_t storage_bytes = 0;    // Bytes the data occupies in the file.
  std::vector<int> filters;      // H5Z filter ids, pipeline order.

  int64_t rows() const { return dims.empty() ? 1 : dims[0]; }
  // Product of dims, or -1 when it would overflow.
  int64_t elements() const;
  // E.g. "float32 (100, 2, 52, 3)".
  std::string Describe() const;
  // E.g. "(100, 2, 52, 3)".
  std::string ShapeString() const;
};

// How a new array is stored: chunked along axis 0, whole along the other
// axes, filters applied to every chunk. Extents are fixed (axis 0 is unlimited
// only in an empty array, which HDF5 cannot chunk otherwise).
struct ArrayLayout {
  int64_t chunk_rows = 256;  // Rows per chunk; clamped to [1, rows] and to kMaxChunkBytes.
  bool shuffle = true;       // Byte shuffle before deflate (helps float data).
  int deflate_level = 4;     // 0 turns deflate off; 1..9 zlib levels.
  bool fletcher32 = true;    // Checksum per chunk, verified on every read.
};

// One open HDF5 dataset (called "array" here to keep "dataset" for the dsag
// file). Keeps a pointer to its File, which must outlive it.
class Array {
 public:
  // Opens `path`; throws InputError if it is missing or not a dataset.
  static Array Open(const File& file, const std::string& path);
  // Creates a numeric array of type T (float, double, int32_t, int64_t, uint8_t).
  template <typename T>
  static Array Create(File& file, const std::string& path, const std::vector<int64_t>& dims,
                      const ArrayLayout& layout);
  // Creates a 1-D array of `rows` variable-length UTF-8 strings. HDF5 filters
  // no variable-length data, so only chunk_rows of `layout` applies.
  static Array CreateStrings(File& file, const std::string& path, int64_t rows,
                             const ArrayLayout& layout);

  Array(Array&&) noexcept = default;
  Array& operator=(Array&&) noexcept = default;

  const std::string& path() const { return path_; }
  const ArrayInfo& info() const { return info_; }
  // Empty when the array may be read (supported layout and filters, sizes
  // bounded by the file size); otherwise why not. Every read throws it.
  const std::string& unreadable_reason() const { return unreadable_; }
  // Bytes of one row (product of dims[1..] times the element size of T).
  template <typename T>
  int64_t RowBytes() const;

  // Writes rows [row_begin, row_begin + num_rows) from C-order `data`.
  template <typename T>
  void WriteRows(int64_t row_begin, int64_t num_rows, const T* data);
  void WriteStrings(const std::vector<std::string>& values);

  // Reads rows [row_begin, row_begin + num_rows) into C-order `out`, converting
  // to T. Where the file type is T and the chunks use only shuffle, deflate and
  // fletcher32, chunks are fetched raw and decoded in parallel, outside the
  // lock; otherwise HDF5 reads them. Checksum failures throw InputError with
  // "checksum" in the message.
  template <typename T>
  void ReadRows(int64_t row_begin, int64_t num_rows, T* out) const;
  template <typename T>
  std::vector<T> ReadAll() const;
  std::vector<std::string> ReadStrings() const;

 private:
  Array(const File* file, std::string path, DatasetId id);
  void Inspect();
  template <typename T>
  void ReadRowsByHdf5(int64_t row_begin, int64_t num_rows, T* out) const;
  template <typename T>
  bool ReadRowsDirect(int64_t row_begin, int64_t num_rows, T* out) const;
  void CheckRows(int64_t row_begin, int64_t num_rows, const char* what) const;
  // Checks the heap references of strings [row_begin, row_begin + num_rows)
  // before HDF5 follows them.
  void CheckStringReferences(int64_t row_begin, int64_t num_rows) const;

  const File* file_ = nullptr;
  std::string path_;
  DatasetId id_;
  ArrayInfo info_;
  std::string unreadable_;
  int layout_ = -1;         // H5D_layout_t of the array.
  bool direct_ok_ = false;  // Chunk layout and filters the direct path decodes.
  unsigned shuffle_element_size_ = 0;
};

// Creates `path` and writes `data` (C order, size = product of dims).
template <typename T>
void WriteArray(File& file, const std::string& path, const std::vector<int64_t>& dims,
                const std::vector<T>& data, const ArrayLayout& layout);
void WriteStringArray(File& file, const std::string& path, const std::vector<std::string>& values,
                      const ArrayLayout& layout);

}  // namespace dsag::formats::h5
