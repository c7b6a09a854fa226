// NumPy .npy and .npz reading and writing (PROTOCOL.md §2).
//
// Parsers take bytes plus a source name used in error messages; the path
// overloads only open the file. Every count read from a file is checked against
// the bytes left before anything is allocated. Bad input throws
// core::InputError naming the source, the field and what was expected.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/file_io.h"
#include "formats/zip.h"

namespace dsag::formats {

// The element types we read and write (descr kinds f4 f8 i4 i8 u1 b1 <U |S).
enum class DType { kFloat32, kFloat64, kInt32, kInt64, kUInt8, kBool, kUnicode, kBytes };

// Bytes per element of a numeric dtype; 0 for kUnicode and kBytes, whose
// size is the array's own itemsize.
size_t FixedItemsize(DType dtype);

struct NpyArray {
  DType dtype = DType::kFloat64;
  size_t itemsize = 8;  // Bytes per element (for kUnicode: 4 * characters).
  std::vector<int64_t> shape;
  bool fortran_order = false;
  // Raw element bytes in file order (C or Fortran), converted to little-endian.
  std::vector<uint8_t> data;

  int64_t size() const;  // Product of shape (1 for a 0-d array).
  // Values converted to the requested type, always in C (row-major) order.
  // Numeric dtypes only; strings throw InputError.
  std::vector<double> ToDouble() const;
  std::vector<float> ToFloat() const;
  std::vector<int64_t> ToInt64() const;
  // kUnicode / kBytes elements in C order, trailing NULs removed (UTF-8 output).
  std::vector<std::string> ToStrings() const;

  static NpyArray FromDouble(std::vector<int64_t> shape, const std::vector<double>& values);
  static NpyArray FromFloat(std::vector<int64_t> shape, const std::vector<float>& values);
  static NpyArray FromInt64(std::vector<int64_t> shape, const std::vector<int64_t>& values);
  static NpyArray FromInt32(std::vector<int64_t> shape, const std::vector<int32_t>& values);
  static NpyArray FromUInt8(std::vector<int64_t> shape, const std::vector<uint8_t>& values);
  static NpyArray FromStrings(std::vector<int64_t> shape, const std::vector<std::string>& values);
};

// What a .npy header says, before any element is read.
struct NpyHeader {
  int major_version = 1;  // 1, 2 or 3 (3: UTF-8 header text).
  DType dtype = DType::kFloat64;
  size_t itemsize = 8;
  bool big_endian = false;  // Elements on disk are big-endian ('>').
  bool fortran_order = false;
  std::vector<int64_t> shape;
  size_t data_offset = 0;  // Bytes before the first element.
};

// .npy
// Checks magic, version, header dict and that the data fits in `size` bytes.
// Object ('|O') and structured dtypes throw InputError: they need unpickling
// or field layouts this reader does not support.
// A number type (float, integer or bool), as opposed to strings.
inline bool IsNumericDType(DType d) {
  return d == DType::kFloat32 || d == DType::kFloat64 || d == DType::kInt32 || d == DType::kInt64 ||
         d == DType::kUInt8 || d == DType::kBool;
}

// NumPy's repr of a shape, for messages: "()", "(3,)", "(2, 3)"; a negative
// length (a wildcard of an expected shape) prints as N: "(N, 72)".
std::string ShapeRepr(const std::vector<int64_t>& shape);

NpyHeader ParseNpyHeader(const uint8_t* bytes, size_t size, const std::string& source);
NpyArray ParseNpy(const uint8_t* bytes, size_t size, const std::string& source);
NpyArray ReadNpy(const std::string& path);
std::vector<uint8_t> SerializeNpy(const NpyArray& array);  // Version 1.0 header (2.0 if needed).
void WriteNpy(const std::string& path, const NpyArray& array);  // Atomic: temp + rename.

// .npz: a zip of "<key>.npy" members, STORED (np.savez) or DEFLATED
// (np.savez_compressed). Keys are returned without the ".npy" suffix.
using NpzArchive = std::map<std::string, NpyArray>;
NpzArchive ParseNpz(const uint8_t* bytes, size_t size, const std::string& source);
NpzArchive ReadNpz(const std::string& path);
std::vector<uint8_t> SerializeNpz(const NpzArchive& archive, bool compressed);
void WriteNpz(const std::string& path, const NpzArchive& archive, bool compressed);

struct NpzReadOptions {
  // Leave out members holding object arrays (e.g. ExPose's 0-d v_shaped)
  // instead of failing; reading them would need unpickling.
  bool skip_object_arrays = false;
  // Largest uncompressed member accepted, in bytes (at most kZipMaxMemberBytes, 64 GiB).
  uint64_t max_member_bytes = kZipMaxMemberBytes;

  // Empty when valid, else the reason.
  std::string Check() const;
};
NpzArchive ParseNpz(const uint8_t* bytes, size_t size, const std::string& source,
                    const NpzReadOptions& options);
NpzArchive ReadNpz(const std::string& path, const NpzReadOptions& options);
// Same members, with zip options (e.g. ZIP64 records even for small archives).
std::vector<uint8_t> SerializeNpz(const NpzArchive& archive, const ZipWriteOptions& options);

// Keys of an archive in central directory order, read from the directory
// alone: nothing is inflated.
std::vector<std::string> ListNpzKeys(const uint8_t* bytes, size_t size, const std::string& source);
std::vector<std::string> ListNpzKeys(const std::string& path);
// One member by key (without ".npy"); only that member is inflated. Throws
// InputError naming the key when the archive has no such member.
NpyArray ParseNpzMember(const uint8_t* bytes, size_t size, const std::string& source,
                        const std::string& key);
NpyArray ReadNpzMember(const std::string& path, const std::string& key);
// The inflated bytes of one member (a whole .npy file), for readers of what
// ParseNpy refuses (object arrays: formats/pickle_reader.h
// ParseNpyObjectArray); *member_source, when given, names it for messages.
std::vector<uint8_t> ExtractNpzMember(const uint8_t* bytes, size_t size, const std::string& source,
                                      const std::string& key, std::string* member_source = nullptr);

// The header of a .npy holding an object array (descr '|O', C order): its
// shape and where the pickle of the array begins. InputError for any other
// header.
struct NpyObjectHeader {
  std::vector<int64_t> shape;
  size_t data_offset = 0;
};
NpyObjectHeader ParseNpyObjectHeader(const uint8_t* bytes, size_t size, const std::string& source);

// Reads a whole file into memory; throws InputError when it cannot.
std::vector<uint8_t> ReadFileBytes(const std::string& path);
// Atomic writes (core/file_io.h), here too for the writers of this folder.
using core::WriteFileAtomic;

}  // namespace dsag::formats
