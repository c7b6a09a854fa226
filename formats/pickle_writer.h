// Writing Python objects the way joblib.dump writes them (PROTOCOL.md §2).
//
// The value model is the subset VIBE-style files use: None, bool, int, float,
// str, list, tuple, dict (insertion order, any of these as keys) and NumPy
// arrays. An array is written as joblib does, not as pickle would: a
// `joblib.numpy_pickle.NumpyArrayWrapper` object (NEWOBJ) whose state dict
// holds subclass (the numpy.ndarray GLOBAL), shape, order ('C' | 'F'), dtype
// (numpy.dtype GLOBAL + REDUCE + BUILD of its state tuple, as NumPy pickles
// dtypes), allow_mmap and, for joblib >= 1.2, numpy_array_alignment_bytes;
// right after the wrapper's BUILD come the raw element bytes (for the aligned
// variant preceded by one pad-length byte p and p bytes 0xFF so that the data
// starts at a multiple of 16). Such files are not plain pickles: only
// joblib.load reads them.
//
// The opcode stream follows CPython's pickle.py for the two protocols joblib
// users meet: memo entries (BINPUT / LONG_BINPUT, or MEMOIZE in protocol 4)
// for every str, tuple, list, dict, global and dtype; SETITEMS / APPENDS in
// batches of 1000; protocol 4 frames of about 64 KiB, closed before every
// array's bytes as joblib forces. Equal strings, equal globals and equal
// dtypes are written once and referenced by GET afterwards, as CPython does
// for interned strings and NumPy's singleton dtypes (the descr string NumPy
// builds afresh when reducing a dtype is the exception, and is treated so);
// for the objects VIBE writes the result is byte for byte what joblib
// writes, compressed or not (tests/fixtures/pickle, made by
// scripts/make_pickle_fixtures.py).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "formats/npy.h"

namespace dsag::formats {

// One Python value. Copies are cheap for arrays (shared, immutable once
// wrapped) and deep for containers.
class PickleValue {
 public:
  enum class Kind { kNone, kBool, kInt, kFloat, kString, kList, kTuple, kDict, kArray };

  PickleValue() = default;  // None.
  static PickleValue None() { return PickleValue(); }
  static PickleValue Bool(bool value);
  static PickleValue Int(int64_t value);
  static PickleValue Float(double value);
  static PickleValue String(std::string utf8);
  static PickleValue List(std::vector<PickleValue> elements = {});
  static PickleValue Tuple(std::vector<PickleValue> elements = {});
  static PickleValue Dict();
  // Object-free dtypes only (NpyArray cannot hold objects): f4 f8 i4 i8 u1 b1
  // <U and |S. Fortran-ordered data is written with order 'F' unless the
  // array is also C-contiguous (at most one axis longer than 1, or empty),
  // where NumPy, and so joblib, reports 'C'.
  static PickleValue Array(NpyArray array);

  // Appends key: value to a dict, keeping insertion order as Python does.
  // Throws std::logic_error when this is not a dict or the key is already
  // there, or is neither None, bool, int, float, str nor tuple.
  PickleValue& Set(PickleValue key, PickleValue value);
  // Appends to a list. Throws std::logic_error when this is not a list.
  PickleValue& Append(PickleValue element);

  Kind kind() const { return kind_; }
  bool bool_value() const { return bool_; }
  int64_t int_value() const { return int_; }
  double float_value() const { return float_; }
  const std::string& string_value() const { return string_; }
  // List and tuple elements.
  const std::vector<PickleValue>& elements() const { return elements_; }
  // Dict entries in insertion order.
  size_t dict_size() const { return keys_.size(); }
  const PickleValue& dict_key(size_t i) const { return keys_[i]; }
  const PickleValue& dict_value(size_t i) const { return elements_[i]; }
  // The value stored under a string key, or nullptr.
  const PickleValue* Find(const std::string& key) const;
  const NpyArray& array() const { return *array_; }

 private:
  Kind kind_ = Kind::kNone;
  bool bool_ = false;
  int64_t int_ = 0;
  double float_ = 0;
  std::string string_;
  std::vector<PickleValue> keys_;      // Dict keys.
  std::vector<PickleValue> elements_;  // List/tuple elements, dict values.
  std::shared_ptr<const NpyArray> array_;
};

// joblib.dump's compress argument. A compressed file is the zlib (or gzip)
// stream of exactly the bytes an uncompressed dump would have, so readers
// tell them apart by the first bytes (0x78 for zlib, 1f 8b for gzip, 0x80
// for a plain pickle).
enum class JoblibCompression { kNone, kZlib, kGzip };

struct JoblibWriteOptions {
  // Pickle protocol: 3 (Python 3.0-3.7's default, what joblib 0.14 under
  // Python 3.7 wrote) or 4 (Python >= 3.8's default: frames, MEMOIZE,
  // SHORT_BINUNICODE, STACK_GLOBAL).
  int protocol = 3;
  // joblib >= 1.2: wrappers carry numpy_array_alignment_bytes = 16 and the
  // array bytes are padded to a multiple of 16 in the file. Off: the older
  // layout without that key or any padding.
  bool align_arrays = false;
  // compress=0, compress=("zlib", level) or compress=("gzip", level).
  JoblibCompression compression = JoblibCompression::kNone;
  int compression_level = 3;  // 1..9; 3 is joblib's level for compress=True.
  // A plain pickle, as pickle.dump writes it (what pyskl and mmaction2 read
  // with pickle.load / mmcv.load): arrays reduced as NumPy reduces them,
  // numpy.core.multiarray._reconstruct(ndarray, (0,), b'b') then BUILD with
  // (1, shape, dtype, is_fortran, the bytes), no joblib wrapper. Protocol 3
  // only (frames would split the bytes), uncompressed.
  bool plain_pickle = false;

  // Empty when valid, else the reason.
  std::string Check() const;

  // What VIBE's pinned joblib 0.14 wrote on Python 3.7 (the default here).
  static JoblibWriteOptions Joblib014();
  // What joblib >= 1.2 writes on Python >= 3.8.
  static JoblibWriteOptions Joblib12();
  // pickle.dump(obj, f, protocol=3) of NumPy arrays (see plain_pickle).
  static JoblibWriteOptions PlainPickle();
};

// The whole file. Throws std::invalid_argument for invalid options and
// std::logic_error for an array whose data size does not match its shape and
// dtype.
std::vector<uint8_t> SerializeJoblib(const PickleValue& value,
                                     const JoblibWriteOptions& options = JoblibWriteOptions());

// Writes SerializeJoblib's bytes to `path` atomically (temp file + rename).
void WriteJoblib(const std::string& path, const PickleValue& value,
                 const JoblibWriteOptions& options = JoblibWriteOptions());

// NumPy sets both contiguity flags when at most one axis is longer than 1 or
// the array is empty; joblib (and this writer) then write order 'C' even for
// an array held in Fortran order.
bool AlsoCContiguous(const NpyArray& array);

}  // namespace dsag::formats
