// Reading joblib files and plain NumPy pickles without running Python
// (PROTOCOL.md §2).
//
// The reader is a pickle virtual machine for the opcode subset that
// joblib.dump and pickle.dump of NumPy data emit (protocols 2-5). It never
// imports or calls anything a pickle names: GLOBAL / STACK_GLOBAL are checked
// against a short allow-list (joblib's NumpyArrayWrapper, numpy.ndarray,
// numpy.dtype, numpy.core.multiarray._reconstruct and .scalar,
// numpy.core.numeric._frombuffer for protocol 5, their numpy._core twins of
// NumPy 2, and the two builtins protocol 2 uses to spell bytes) and REDUCE,
// NEWOBJ and BUILD are interpreted only for those, by C++ code that builds the
// array. Everything else, object arrays included, is rejected with
// core::InputError naming the file, the opcode's byte offset (in the inflated
// stream for compressed files) and what was found.
//
// joblib files are not plain pickles: after the BUILD of each
// NumpyArrayWrapper come the array's raw bytes (for joblib >= 1.2 preceded by
// one pad-length byte p and p bytes 0xFF), which the reader takes straight
// from the stream. zlib- and gzip-compressed joblib files are inflated first;
// the other compressors joblib knows (bz2, lzma, xz, lz4) are rejected by
// name.
//
// Every length read from the file is checked against the bytes left before
// anything is allocated; the stack, the memo, the number of objects, the
// nesting of the result and the inflated size are bounded by
// PickleReadOptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "formats/npy.h"
#include "formats/pickle_writer.h"

namespace dsag::formats {

// One value of a loaded pickle: None, bool, int (64-bit), float, str (UTF-8),
// bytes (bytearray too), list, tuple, dict (keys int or str, insertion order)
// or a NumPy array (NumPy scalars are 0-d arrays). Immutable; copies share
// their contents, so copying is cheap.
class UnpickledValue {
 public:
  enum class Kind { kNone, kBool, kInt, kFloat, kString, kBytes, kList, kTuple, kDict, kArray };

  UnpickledValue() = default;  // None.
  static UnpickledValue None() { return UnpickledValue(); }
  static UnpickledValue Bool(bool value);
  static UnpickledValue Int(int64_t value);
  static UnpickledValue Float(double value);
  static UnpickledValue String(std::string utf8);
  static UnpickledValue Bytes(std::string bytes);
  static UnpickledValue List(std::vector<UnpickledValue> elements);
  static UnpickledValue Tuple(std::vector<UnpickledValue> elements);
  // Keys must be int or str and distinct; throws std::invalid_argument otherwise.
  static UnpickledValue Dict(std::vector<UnpickledValue> keys, std::vector<UnpickledValue> values);
  static UnpickledValue Array(NpyArray array);

  Kind kind() const;
  bool is_none() const { return kind() == Kind::kNone; }

  // Accessors of the matching kind; on another kind they throw
  // std::logic_error (UnpickledRef checks kinds with errors naming the file).
  bool bool_value() const;
  int64_t int_value() const;
  double float_value() const;
  const std::string& string_value() const;              // kString (UTF-8) and kBytes (raw).
  const std::vector<UnpickledValue>& elements() const;  // kList and kTuple.
  size_t dict_size() const;
  const UnpickledValue& dict_key(size_t i) const;  // kInt or kString.
  const UnpickledValue& dict_value(size_t i) const;
  // The value under a str (or int) key of a dict, or nullptr. Linear in the
  // dict's size.
  const UnpickledValue* Find(const std::string& key) const;
  const UnpickledValue* Find(int64_t key) const;
  const NpyArray& array() const;

  // A short description for messages, e.g. "dict of 10", "ndarray f4 (3, 72)".
  std::string Describe() const;
  static const char* KindName(Kind kind);

  // Same kinds and contents all the way down; floats compare bit for bit (so
  // NaN equals itself) and arrays by dtype, shape, order and bytes.
  bool operator==(const UnpickledValue& other) const;
  bool operator!=(const UnpickledValue& other) const { return !(*this == other); }

 private:
  struct Rep;
  explicit UnpickledValue(std::shared_ptr<const Rep> rep) : rep_(std::move(rep)) {}
  const Rep& Checked(Kind kind, const char* accessor) const;

  std::shared_ptr<const Rep> rep_;  // Null for None.
};

// A value inside a loaded pickle together with the file it came from and the
// key path that led to it, so that lookups fail with core::InputError naming
// both, e.g. "vibe_output.pkl: [1]['pose']: expected an ndarray, found None".
class UnpickledRef {
 public:
  UnpickledRef(UnpickledValue value, std::string source, std::string path = "");

  const UnpickledValue& value() const { return value_; }
  const std::string& source() const { return source_; }
  // Python-style path from the root, e.g. "[1]['pose']"; empty at the root.
  const std::string& path() const { return path_; }
  UnpickledValue::Kind kind() const { return value_.kind(); }
  bool IsNone() const { return value_.is_none(); }

  // Dict lookups: InputError when this is not a dict or has no such key (the
  // message lists the keys it has).
  bool Has(const std::string& key) const;
  UnpickledRef Key(const std::string& key) const;
  UnpickledRef Key(int64_t key) const;
  // List or tuple element.
  UnpickledRef Index(size_t i) const;
  // Elements of a list or tuple, entries of a dict.
  size_t size() const;
  // The keys of a dict whose keys are all ints (VIBE's track ids), in file order.
  std::vector<int64_t> IntKeys() const;
  // The keys of a dict whose keys are all strs, in file order.
  std::vector<std::string> StringKeys() const;

  bool Bool() const;
  // An int, or a 0-d integer array (a NumPy integer scalar).
  int64_t Int() const;
  // An int or float, or a 0-d numeric array (a NumPy scalar).
  double Number() const;
  const std::string& String() const;
  const std::string& Bytes() const;
  const NpyArray& Array() const;
  // An array of rank shape.size() whose dimensions equal the non-negative
  // entries of `shape` (-1 matches any length).
  const NpyArray& Array(const std::vector<int64_t>& shape) const;

 private:
  [[noreturn]] void Fail(const std::string& message) const;
  const UnpickledValue& Expect(UnpickledValue::Kind kind) const;
  std::string Field() const;

  UnpickledValue value_;
  std::string source_;
  std::string path_;
};

struct PickleReadOptions {
  // Containers nested inside one another in the result (VIBE files need 2);
  // at most 10000.
  int max_depth = 100;
  // Entries on the machine's stack, marks included.
  size_t max_stack = size_t{1} << 20;
  // Memo entries (PUT / MEMOIZE).
  size_t max_memo = size_t{1} << 22;
  // Values created while loading, containers and scalars alike; also the
  // values of the result counted as a tree (a shared value once per
  // reference), so that walking the result recursively stays bounded.
  size_t max_objects = size_t{1} << 26;
  // Inflated size of a zlib- or gzip-compressed file, in bytes (64 GiB).
  uint64_t max_decompressed_bytes = uint64_t{64} << 30;
  // Read NumPy object arrays (dtype 'O') of rank 0 or 1 as their elements: a
  // 0-d array becomes its one element, a 1-d array a list. Their elements
  // are pickled values like any other, read by the same rules (nothing is
  // ever called). Off: they are refused. Only importers whose files are such
  // arrays turn it on (VideoPose3D's data_3d_h36m.npz).
  bool object_arrays = false;

  // Empty when valid, else the reason.
  std::string Check() const;
};

// One uncompressed pickle stream (plain pickle.dump output, or an
// uncompressed joblib.dump file). Bytes after STOP are ignored, as
// pickle.load does. Throws core::InputError on anything it does not accept
// and std::invalid_argument for invalid options.
UnpickledValue ParsePickle(const uint8_t* bytes, size_t size, const std::string& source,
                           const PickleReadOptions& options = PickleReadOptions());

// What joblib.load reads: ParsePickle, after inflating zlib- (first byte
// 0x78) or gzip-compressed (1f 8b) files. bz2, lzma, xz, lz4 and joblib <
// 0.10's 'ZF' files are rejected naming the compressor.
UnpickledValue ParseJoblib(const uint8_t* bytes, size_t size, const std::string& source,
                           const PickleReadOptions& options = PickleReadOptions());
UnpickledValue ReadJoblib(const std::string& path,
                          const PickleReadOptions& options = PickleReadOptions());

// An object array saved by np.save (a .npy whose data is a protocol-3
// pickle of the array), read with options.object_arrays on: the element of a
// 0-d array, the list of a 1-d one. InputError naming `source` for a header
// that is not an object array's, or a pickle the reader refuses.
UnpickledValue ParseNpyObjectArray(const uint8_t* bytes, size_t size, const std::string& source,
                                   PickleReadOptions options = PickleReadOptions());

// The same value for the writer (formats/pickle_writer.h), so what was read
// can be written again. Throws core::UsageError if it holds bytes, which the
// writer has no kind for.
PickleValue ToPickleValue(const UnpickledValue& value);

}  // namespace dsag::formats
