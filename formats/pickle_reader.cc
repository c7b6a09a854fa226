#include "formats/pickle_reader.h"

#include "formats/input_limits.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include "core/error.h"

// Element bytes are kept little-endian, as NpyArray documents.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "dsag assumes a little-endian host");

namespace dsag::formats {

// --- UnpickledValue ---

struct UnpickledValue::Rep {
  Kind kind = Kind::kNone;
  bool boolean = false;
  int64_t integer = 0;
  double real = 0;
  std::string text;                   // kString, kBytes.
  std::vector<UnpickledValue> items;  // kList, kTuple; dict values.
  std::vector<UnpickledValue> keys;   // Dict keys.
  std::shared_ptr<const NpyArray> array;
};

namespace {

using core::InputError;

// Renders bytes for an error message: printable ASCII kept, the rest escaped.
std::string Quote(std::string_view s, size_t max_len = 60) {
  return core::QuoteForError(s, max_len);
}

std::string DescrName(DType dtype, size_t itemsize) {
  switch (dtype) {
    case DType::kFloat32:
      return "f4";
    case DType::kFloat64:
      return "f8";
    case DType::kInt32:
      return "i4";
    case DType::kInt64:
      return "i8";
    case DType::kUInt8:
      return "u1";
    case DType::kBool:
      return "b1";
    case DType::kUnicode:
      return "U" + std::to_string(itemsize / 4);
    case DType::kBytes:
      return "S" + std::to_string(itemsize);
  }
  return "?";
}

bool SameArray(const NpyArray& a, const NpyArray& b) {
  return a.dtype == b.dtype && a.itemsize == b.itemsize && a.shape == b.shape &&
         a.fortran_order == b.fortran_order && a.data == b.data;
}

}  // namespace

UnpickledValue UnpickledValue::Bool(bool value) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kBool;
  rep->boolean = value;
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::Int(int64_t value) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kInt;
  rep->integer = value;
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::Float(double value) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kFloat;
  rep->real = value;
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::String(std::string utf8) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kString;
  rep->text = std::move(utf8);
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::Bytes(std::string bytes) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kBytes;
  rep->text = std::move(bytes);
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::List(std::vector<UnpickledValue> elements) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kList;
  rep->items = std::move(elements);
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::Tuple(std::vector<UnpickledValue> elements) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kTuple;
  rep->items = std::move(elements);
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::Dict(std::vector<UnpickledValue> keys,
                                    std::vector<UnpickledValue> values) {
  if (keys.size() != values.size())
    throw std::invalid_argument("UnpickledValue::Dict: keys and values differ in number");
  std::set<int64_t> ints;
  std::set<std::string> strings;
  for (const UnpickledValue& k : keys) {
    bool fresh = false;
    if (k.kind() == Kind::kInt) {
      fresh = ints.insert(k.int_value()).second;
    } else if (k.kind() == Kind::kString) {
      fresh = strings.insert(k.string_value()).second;
    } else {
      throw std::invalid_argument("UnpickledValue::Dict: keys must be int or str, found " +
                                  k.Describe());
    }
    if (!fresh) throw std::invalid_argument("UnpickledValue::Dict: duplicate key " + k.Describe());
  }
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kDict;
  rep->keys = std::move(keys);
  rep->items = std::move(values);
  return UnpickledValue(std::move(rep));
}

UnpickledValue UnpickledValue::Array(NpyArray array) {
  auto rep = std::make_shared<Rep>();
  rep->kind = Kind::kArray;
  rep->array = std::make_shared<const NpyArray>(std::move(array));
  return UnpickledValue(std::move(rep));
}

UnpickledValue::Kind UnpickledValue::kind() const { return rep_ ? rep_->kind : Kind::kNone; }

const UnpickledValue::Rep& UnpickledValue::Checked(Kind kind, const char* accessor) const {
  if (this->kind() != kind)
    throw std::logic_error(std::string("UnpickledValue::") + accessor + " on " + Describe());
  return *rep_;
}

bool UnpickledValue::bool_value() const { return Checked(Kind::kBool, "bool_value").boolean; }
int64_t UnpickledValue::int_value() const { return Checked(Kind::kInt, "int_value").integer; }
double UnpickledValue::float_value() const { return Checked(Kind::kFloat, "float_value").real; }

const std::string& UnpickledValue::string_value() const {
  if (kind() == Kind::kBytes) return rep_->text;
  return Checked(Kind::kString, "string_value").text;
}

const std::vector<UnpickledValue>& UnpickledValue::elements() const {
  if (kind() == Kind::kTuple) return rep_->items;
  return Checked(Kind::kList, "elements").items;
}

size_t UnpickledValue::dict_size() const { return Checked(Kind::kDict, "dict_size").keys.size(); }

const UnpickledValue& UnpickledValue::dict_key(size_t i) const {
  return Checked(Kind::kDict, "dict_key").keys.at(i);
}

const UnpickledValue& UnpickledValue::dict_value(size_t i) const {
  return Checked(Kind::kDict, "dict_value").items.at(i);
}

const UnpickledValue* UnpickledValue::Find(const std::string& key) const {
  const Rep& rep = Checked(Kind::kDict, "Find");
  for (size_t i = 0; i < rep.keys.size(); ++i)
    if (rep.keys[i].kind() == Kind::kString && rep.keys[i].string_value() == key)
      return &rep.items[i];
  return nullptr;
}

const UnpickledValue* UnpickledValue::Find(int64_t key) const {
  const Rep& rep = Checked(Kind::kDict, "Find");
  for (size_t i = 0; i < rep.keys.size(); ++i)
    if (rep.keys[i].kind() == Kind::kInt && rep.keys[i].int_value() == key) return &rep.items[i];
  return nullptr;
}

const NpyArray& UnpickledValue::array() const { return *Checked(Kind::kArray, "array").array; }

const char* UnpickledValue::KindName(Kind kind) {
  switch (kind) {
    case Kind::kNone:
      return "None";
    case Kind::kBool:
      return "bool";
    case Kind::kInt:
      return "int";
    case Kind::kFloat:
      return "float";
    case Kind::kString:
      return "str";
    case Kind::kBytes:
      return "bytes";
    case Kind::kList:
      return "list";
    case Kind::kTuple:
      return "tuple";
    case Kind::kDict:
      return "dict";
    case Kind::kArray:
      return "ndarray";
  }
  return "?";
}

std::string UnpickledValue::Describe() const {
  switch (kind()) {
    case Kind::kNone:
      return "None";
    case Kind::kBool:
      return rep_->boolean ? "True" : "False";
    case Kind::kInt:
      return "int " + std::to_string(rep_->integer);
    case Kind::kFloat: {
      char buf[40];
      std::snprintf(buf, sizeof(buf), "float %.17g", rep_->real);
      return buf;
    }
    case Kind::kString:
      return "str " + Quote(rep_->text);
    case Kind::kBytes:
      return "bytes of length " + std::to_string(rep_->text.size());
    case Kind::kList:
    case Kind::kTuple:
      return std::string(KindName(kind())) + " of " + std::to_string(rep_->items.size());
    case Kind::kDict:
      return "dict of " + std::to_string(rep_->keys.size());
    case Kind::kArray:
      return "ndarray " + DescrName(rep_->array->dtype, rep_->array->itemsize) + " " +
             ShapeRepr(rep_->array->shape);
  }
  return "?";
}

bool UnpickledValue::operator==(const UnpickledValue& other) const {
  if (kind() != other.kind()) return false;
  if (rep_ == other.rep_) return true;
  const Rep& a = *rep_;
  const Rep& b = *other.rep_;
  switch (a.kind) {
    case Kind::kNone:
      return true;
    case Kind::kBool:
      return a.boolean == b.boolean;
    case Kind::kInt:
      return a.integer == b.integer;
    case Kind::kFloat:
      return std::memcmp(&a.real, &b.real, sizeof(double)) == 0;
    case Kind::kString:
    case Kind::kBytes:
      return a.text == b.text;
    case Kind::kList:
    case Kind::kTuple:
      return a.items == b.items;
    case Kind::kDict:
      return a.keys == b.keys && a.items == b.items;
    case Kind::kArray:
      return SameArray(*a.array, *b.array);
  }
  return false;
}

// --- UnpickledRef ---

UnpickledRef::UnpickledRef(UnpickledValue value, std::string source, std::string path)
    : value_(std::move(value)), source_(std::move(source)), path_(std::move(path)) {}

std::string UnpickledRef::Field() const { return path_.empty() ? "<root>" : path_; }

void UnpickledRef::Fail(const std::string& message) const {
  throw InputError(source_, Field(), message);
}

const UnpickledValue& UnpickledRef::Expect(UnpickledValue::Kind kind) const {
  if (value_.kind() != kind) {
    const std::string article = kind == UnpickledValue::Kind::kArray ? "an " : "a ";
    Fail("expected " + article + UnpickledValue::KindName(kind) + ", found " + value_.Describe());
  }
  return value_;
}

bool UnpickledRef::Has(const std::string& key) const {
  return Expect(UnpickledValue::Kind::kDict).Find(key) != nullptr;
}

namespace {

std::string KeyList(const UnpickledValue& dict) {
  std::string out = "[";
  const size_t shown = std::min<size_t>(dict.dict_size(), 12);
  for (size_t i = 0; i < shown; ++i) {
    if (i > 0) out += ", ";
    const UnpickledValue& k = dict.dict_key(i);
    out += k.kind() == UnpickledValue::Kind::kString ? Quote(k.string_value())
                                                     : std::to_string(k.int_value());
  }
  if (dict.dict_size() > shown) out += ", ...";
  return out + "]";
}

}  // namespace

UnpickledRef UnpickledRef::Key(const std::string& key) const {
  const UnpickledValue& dict = Expect(UnpickledValue::Kind::kDict);
  const UnpickledValue* found = dict.Find(key);
  const std::string path = path_ + "[" + Quote(key) + "]";
  if (found == nullptr)
    throw InputError(source_, path, "missing key; the dict has keys " + KeyList(dict));
  return UnpickledRef(*found, source_, path);
}

UnpickledRef UnpickledRef::Key(int64_t key) const {
  const UnpickledValue& dict = Expect(UnpickledValue::Kind::kDict);
  const UnpickledValue* found = dict.Find(key);
  const std::string path = path_ + "[" + std::to_string(key) + "]";
  if (found == nullptr)
    throw InputError(source_, path, "missing key; the dict has keys " + KeyList(dict));
  return UnpickledRef(*found, source_, path);
}

UnpickledRef UnpickledRef::Index(size_t i) const {
  if (value_.kind() != UnpickledValue::Kind::kList &&
      value_.kind() != UnpickledValue::Kind::kTuple) {
    Fail("expected a list or tuple, found " + value_.Describe());
  }
  const std::string path = path_ + "[" + std::to_string(i) + "]";
  if (i >= value_.elements().size()) {
    throw InputError(source_, path, "index out of range for a " + value_.Describe());
  }
  return UnpickledRef(value_.elements()[i], source_, path);
}

size_t UnpickledRef::size() const {
  switch (value_.kind()) {
    case UnpickledValue::Kind::kList:
    case UnpickledValue::Kind::kTuple:
      return value_.elements().size();
    case UnpickledValue::Kind::kDict:
      return value_.dict_size();
    default:
      Fail("expected a list, tuple or dict, found " + value_.Describe());
  }
}

std::vector<int64_t> UnpickledRef::IntKeys() const {
  const UnpickledValue& dict = Expect(UnpickledValue::Kind::kDict);
  std::vector<int64_t> keys;
  keys.reserve(dict.dict_size());
  for (size_t i = 0; i < dict.dict_size(); ++i) {
    if (dict.dict_key(i).kind() != UnpickledValue::Kind::kInt)
      Fail("expected int keys, found key " + dict.dict_key(i).Describe());
    keys.push_back(dict.dict_key(i).int_value());
  }
  return keys;
}

std::vector<std::string> UnpickledRef::StringKeys() const {
  const UnpickledValue& dict = Expect(UnpickledValue::Kind::kDict);
  std::vector<std::string> keys;
  keys.reserve(dict.dict_size());
  for (size_t i = 0; i < dict.dict_size(); ++i) {
    if (dict.dict_key(i).kind() != UnpickledValue::Kind::kString)
      Fail("expected str keys, found key " + dict.dict_key(i).Describe());
    keys.push_back(dict.dict_key(i).string_value());
  }
  return keys;
}

bool UnpickledRef::Bool() const { return Expect(UnpickledValue::Kind::kBool).bool_value(); }

int64_t UnpickledRef::Int() const {
  if (value_.kind() == UnpickledValue::Kind::kArray) {
    const NpyArray& a = value_.array();
    if (a.shape.empty() &&
        (a.dtype == DType::kInt32 || a.dtype == DType::kInt64 || a.dtype == DType::kUInt8))
      return a.ToInt64()[0];
    Fail("expected an int or a NumPy integer scalar, found " + value_.Describe());
  }
  return Expect(UnpickledValue::Kind::kInt).int_value();
}

double UnpickledRef::Number() const {
  switch (value_.kind()) {
    case UnpickledValue::Kind::kInt:
      return static_cast<double>(value_.int_value());
    case UnpickledValue::Kind::kFloat:
      return value_.float_value();
    case UnpickledValue::Kind::kArray: {
      const NpyArray& a = value_.array();
      if (a.shape.empty() && a.dtype != DType::kUnicode && a.dtype != DType::kBytes &&
          a.dtype != DType::kBool)
        return a.ToDouble()[0];
      break;
    }
    default:
      break;
  }
  Fail("expected a number (int, float or NumPy scalar), found " + value_.Describe());
}

const std::string& UnpickledRef::String() const {
  return Expect(UnpickledValue::Kind::kString).string_value();
}

const std::string& UnpickledRef::Bytes() const {
  return Expect(UnpickledValue::Kind::kBytes).string_value();
}

const NpyArray& UnpickledRef::Array() const { return Expect(UnpickledValue::Kind::kArray).array(); }

const NpyArray& UnpickledRef::Array(const std::vector<int64_t>& shape) const {
  const NpyArray& a = Array();
  bool match = a.shape.size() == shape.size();
  for (size_t i = 0; match && i < shape.size(); ++i) match = shape[i] < 0 || shape[i] == a.shape[i];
  if (!match)
    Fail("expected an ndarray of shape " + ShapeRepr(shape) + ", found " + value_.Describe());
  return a;
}

// --- Options ---

std::string PickleReadOptions::Check() const {
  // The result is converted recursively, one call per level.
  if (max_depth < 1 || max_depth > 10000)
    return "max_depth must be in [1, 10000], got " + std::to_string(max_depth);
  if (max_stack < 1) return "max_stack must be at least 1";
  if (max_memo < 1) return "max_memo must be at least 1";
  if (max_objects < 1 || max_objects > std::numeric_limits<uint32_t>::max() - 8)
    return "max_objects must be in [1, 2^32 - 9], got " + std::to_string(max_objects);
  if (max_decompressed_bytes < 1) return "max_decompressed_bytes must be at least 1";
  return "";
}

// --- The machine ---

namespace {

// Opcodes (CPython Lib/pickle.py) that the reader interprets.
enum Opcode : uint8_t {
  kMark = '(',
  kStop = '.',
  kBinInt = 'J',
  kBinInt1 = 'K',
  kBinInt2 = 'M',
  kNone = 'N',
  kReduce = 'R',
  kBinUnicode = 'X',
  kAppend = 'a',
  kBuild = 'b',
  kGlobal = 'c',
  kAppends = 'e',
  kGet = 'g',
  kBinGet = 'h',
  kLongBinGet = 'j',
  kEmptyList = ']',
  kPut = 'p',
  kBinPut = 'q',
  kLongBinPut = 'r',
  kSetItem = 's',
  kTuple = 't',
  kSetItems = 'u',
  kEmptyDict = '}',
  kEmptyTuple = ')',
  kBinFloat = 'G',
  kBinBytes = 'B',
  kShortBinBytes = 'C',
  kProto = 0x80,
  kNewObj = 0x81,
  kTuple1 = 0x85,
  kTuple2 = 0x86,
  kTuple3 = 0x87,
  kNewTrue = 0x88,
  kNewFalse = 0x89,
  kLong1 = 0x8a,
  kShortBinUnicode = 0x8c,
  kBinUnicode8 = 0x8d,
  kBinBytes8 = 0x8e,
  kStackGlobal = 0x93,
  kMemoize = 0x94,
  kFrame = 0x95,
  kByteArray8 = 0x96,
};

// Every opcode pickle.py defines, for messages: a file using one we do not
// interpret is told its name.
struct OpcodeInfo {
  uint8_t op;
  const char* name;
};

constexpr OpcodeInfo kOpcodeNames[] = {
    {'(', "MARK"},
    {'.', "STOP"},
    {'0', "POP"},
    {'1', "POP_MARK"},
    {'2', "DUP"},
    {'F', "FLOAT"},
    {'I', "INT"},
    {'J', "BININT"},
    {'K', "BININT1"},
    {'L', "LONG"},
    {'M', "BININT2"},
    {'N', "NONE"},
    {'P', "PERSID"},
    {'Q', "BINPERSID"},
    {'R', "REDUCE"},
    {'S', "STRING"},
    {'T', "BINSTRING"},
    {'U', "SHORT_BINSTRING"},
    {'V', "UNICODE"},
    {'X', "BINUNICODE"},
    {'a', "APPEND"},
    {'b', "BUILD"},
    {'c', "GLOBAL"},
    {'d', "DICT"},
    {'}', "EMPTY_DICT"},
    {'e', "APPENDS"},
    {'g', "GET"},
    {'h', "BINGET"},
    {'i', "INST"},
    {'j', "LONG_BINGET"},
    {'l', "LIST"},
    {']', "EMPTY_LIST"},
    {'o', "OBJ"},
    {'p', "PUT"},
    {'q', "BINPUT"},
    {'r', "LONG_BINPUT"},
    {'s', "SETITEM"},
    {'t', "TUPLE"},
    {')', "EMPTY_TUPLE"},
    {'u', "SETITEMS"},
    {'G', "BINFLOAT"},
    {'B', "BINBYTES"},
    {'C', "SHORT_BINBYTES"},
    {0x80, "PROTO"},
    {0x81, "NEWOBJ"},
    {0x82, "EXT1"},
    {0x83, "EXT2"},
    {0x84, "EXT4"},
    {0x85, "TUPLE1"},
    {0x86, "TUPLE2"},
    {0x87, "TUPLE3"},
    {0x88, "NEWTRUE"},
    {0x89, "NEWFALSE"},
    {0x8a, "LONG1"},
    {0x8b, "LONG4"},
    {0x8c, "SHORT_BINUNICODE"},
    {0x8d, "BINUNICODE8"},
    {0x8e, "BINBYTES8"},
    {0x8f, "EMPTY_SET"},
    {0x90, "ADDITEMS"},
    {0x91, "FROZENSET"},
    {0x92, "NEWOBJ_EX"},
    {0x93, "STACK_GLOBAL"},
    {0x94, "MEMOIZE"},
    {0x95, "FRAME"},
    {0x96, "BYTEARRAY8"},
    {0x97, "NEXT_BUFFER"},
    {0x98, "READONLY_BUFFER"},
};

const char* OpcodeName(uint8_t op) {
  for (const OpcodeInfo& info : kOpcodeNames)
    if (info.op == op) return info.name;
  return nullptr;
}

// The only callables and classes a pickle may name.
enum class Global {
  kArrayWrapper,  // joblib.numpy_pickle.NumpyArrayWrapper: NEWOBJ, then BUILD.
  kNdarray,       // numpy.ndarray: only as a class argument.
  kDtype,         // numpy.dtype(descr, align, copy), then BUILD.
  kReconstruct,   // numpy.core.multiarray._reconstruct(ndarray, shape, b'b'), then BUILD.
  kScalar,        // numpy.core.multiarray.scalar(dtype, bytes).
  kFromBuffer,    // numpy.core.numeric._frombuffer(buffer, dtype, shape, order).
  kCodecsEncode,  // _codecs.encode(str, 'latin1'): protocol 2's bytes.
  kBytes,         // builtins.bytes(): protocol 2's empty bytes.
};

struct AllowedGlobal {
  const char* module;
  const char* name;
  Global global;
};

constexpr AllowedGlobal kAllowedGlobals[] = {
    {"joblib.numpy_pickle", "NumpyArrayWrapper", Global::kArrayWrapper},
    {"numpy", "ndarray", Global::kNdarray},
    {"numpy", "dtype", Global::kDtype},
    {"numpy.core.multiarray", "_reconstruct", Global::kReconstruct},
    {"numpy._core.multiarray", "_reconstruct", Global::kReconstruct},
    {"numpy.core.multiarray", "scalar", Global::kScalar},
    {"numpy._core.multiarray", "scalar", Global::kScalar},
    {"numpy.core.numeric", "_frombuffer", Global::kFromBuffer},
    {"numpy._core.numeric", "_frombuffer", Global::kFromBuffer},
    {"_codecs", "encode", Global::kCodecsEncode},
    {"__builtin__", "bytes", Global::kBytes},
    {"builtins", "bytes", Global::kBytes},
};

std::string GlobalName(Global g) {
  for (const AllowedGlobal& a : kAllowedGlobals)
    if (a.global == g) return std::string(a.module) + "." + a.name;
  return "?";
}

// What numpy.dtype's REDUCE + BUILD described.
struct DtypeInfo {
  DType dtype = DType::kFloat64;
  size_t itemsize = 8;
  bool flexible = false;  // U and S: the size is part of the type.
  bool object = false;    // 'O' (PickleReadOptions::object_arrays): elements are values.
  char byteorder = '=';   // '<', '>', '|' or '=' (native, little here).
  std::string descr;
};

using NodeId = uint32_t;

enum class NodeKind : uint8_t {
  kNone,
  kBool,
  kInt,
  kFloat,
  kString,
  kBytes,
  kList,
  kTuple,
  kDict,
  kArray,
  kGlobal,   // value: Global.
  kDtype,    // ref: dtypes_.
  kWrapper,  // A NumpyArrayWrapper awaiting its BUILD.
  kPending,  // An ndarray from _reconstruct awaiting its BUILD.
};

// 16 bytes per value: payloads live in side tables indexed by `ref`.
struct Node {
  NodeKind kind;
  uint32_t ref;
  int64_t value;  // kBool, kInt, kGlobal; the bits of a kFloat.
};

struct Container {
  std::vector<NodeId> items;  // List/tuple elements; dict values.
  std::vector<NodeId> keys;   // Dict keys (kInt or kString nodes).
  // Dict key -> position, so SETITEM replaces like Python instead of adding.
  std::unordered_map<int64_t, uint32_t> int_keys;
  std::unordered_map<std::string, uint32_t> string_keys;
};

bool ValidUtf8(const uint8_t* s, size_t n) {
  // Python pickles str with 'surrogatepass', so encoded surrogates are valid.
  size_t i = 0;
  while (i < n) {
    const uint8_t c = s[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    size_t len;
    uint32_t cp;
    if ((c & 0xe0) == 0xc0) {
      len = 2;
      cp = c & 0x1f;
    } else if ((c & 0xf0) == 0xe0) {
      len = 3;
      cp = c & 0x0f;
    } else if ((c & 0xf8) == 0xf0) {
      len = 4;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (n - i < len) return false;
    for (size_t k = 1; k < len; ++k) {
      if ((s[i + k] & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (s[i + k] & 0x3f);
    }
    const uint32_t min = len == 2 ? 0x80 : len == 3 ? 0x800 : 0x10000;
    if (cp < min || cp > 0x10ffff) return false;
    i += len;
  }
  return true;
}

// Decodes UTF-8 (already validated) into Latin-1 bytes; false when a code
// point is above 255, as str.encode('latin1') would fail.
bool Utf8ToLatin1(const std::string& s, std::string* out) {
  out->clear();
  for (size_t i = 0; i < s.size();) {
    const uint8_t c = static_cast<uint8_t>(s[i]);
    if (c < 0x80) {
      out->push_back(static_cast<char>(c));
      ++i;
    } else if ((c & 0xe0) == 0xc0 && i + 1 < s.size()) {
      const uint32_t cp = ((c & 0x1fu) << 6) | (static_cast<uint8_t>(s[i + 1]) & 0x3fu);
      if (cp > 0xff) return false;
      out->push_back(static_cast<char>(cp));
      i += 2;
    } else {
      return false;
    }
  }
  return true;
}

uint64_t LoadLe(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

class Machine {
 public:
  Machine(const uint8_t* data, size_t size, const std::string& source,
          const PickleReadOptions& options)
      : data_(data), size_(size), source_(source), options_(options) {
    // Shared singletons: None, True and False need no node of their own.
    nodes_.push_back({NodeKind::kNone, 0, 0});
    nodes_.push_back({NodeKind::kBool, 0, 1});
    nodes_.push_back({NodeKind::kBool, 0, 0});
  }

  UnpickledValue Run() {
    if (size_ == 0) throw InputError(source_, "", "empty file: expected a pickle");
    for (;;) {
      op_pos_ = pos_;
      op_read_ = false;
      if (!InFrame() && pos_ == size_) Fail("truncated: the pickle ends before its STOP opcode");
      op_ = *Read(1);
      op_read_ = true;
      if (Step()) break;
    }
    return ConvertRoot(stack_.back());
  }

 private:
  static constexpr NodeId kNoneNode = 0;
  static constexpr NodeId kTrueNode = 1;
  static constexpr NodeId kFalseNode = 2;
  static constexpr size_t kMaxDims = 64;  // NumPy 2's NPY_MAXDIMS (1.x: 32).
  static constexpr size_t kMaxLine = 4096;

  // --- errors ---

  [[noreturn]] void Fail(const std::string& message) const {
    const char* name = OpcodeName(op_);
    char field[64];
    if (!op_read_)
      std::snprintf(field, sizeof(field), "byte %zu", op_pos_);
    else if (name != nullptr)
      std::snprintf(field, sizeof(field), "byte %zu (%s)", op_pos_, name);
    else
      std::snprintf(field, sizeof(field), "byte %zu (opcode 0x%02x)", op_pos_, op_);
    throw InputError(source_, field, message);
  }

  // --- input ---

  bool InFrame() const { return pos_ < frame_end_; }

  // n bytes from the open frame or, once it is used up, from the file; a read
  // that straddles a frame's end is corrupt, as pickle.py's _Unframer says.
  const uint8_t* Read(uint64_t n) {
    const size_t limit = InFrame() ? frame_end_ : size_;
    if (n > limit - pos_) {
      if (InFrame()) Fail("pickle exhausted before the end of its frame");
      Fail("truncated: needs " + std::to_string(n) + " more bytes, " +
           std::to_string(size_ - pos_) + " left");
    }
    const uint8_t* p = data_ + pos_;
    pos_ += static_cast<size_t>(n);
    return p;
  }

  // A newline-terminated argument (GLOBAL, PUT, GET), without the newline.
  std::string ReadLine() {
    const size_t limit = std::min(InFrame() ? frame_end_ : size_, pos_ + kMaxLine);
    const void* nl = std::memchr(data_ + pos_, '\n', limit - pos_);
    if (nl == nullptr)
      Fail("expected a newline-terminated argument within " + std::to_string(limit - pos_) +
           " bytes");
    const size_t end = static_cast<const uint8_t*>(nl) - data_;
    std::string line(reinterpret_cast<const char*>(data_ + pos_), end - pos_);
    pos_ = end + 1;
    return line;
  }

  // --- values ---

  NodeId NewNode(NodeKind kind, uint32_t ref = 0, int64_t value = 0) {
    if (nodes_.size() >= options_.max_objects)
      Fail("more than " + std::to_string(options_.max_objects) +
           " objects (PickleReadOptions::max_objects)");
    nodes_.push_back({kind, ref, value});
    return static_cast<NodeId>(nodes_.size() - 1);
  }

  NodeId NewText(NodeKind kind, const uint8_t* p, size_t n) {
    if (kind == NodeKind::kString && !ValidUtf8(p, n)) Fail("str is not valid UTF-8");
    texts_.emplace_back(reinterpret_cast<const char*>(p), n);
    return NewNode(kind, static_cast<uint32_t>(texts_.size() - 1));
  }

  NodeId NewContainer(NodeKind kind, std::vector<NodeId> items = {}) {
    containers_.emplace_back();
    containers_.back().items = std::move(items);
    return NewNode(kind, static_cast<uint32_t>(containers_.size() - 1));
  }

  uint32_t AddArray(NpyArray array) {
    arrays_.push_back(std::move(array));
    return static_cast<uint32_t>(arrays_.size() - 1);
  }

  const Node& At(NodeId id) const { return nodes_[id]; }

  // How a stack value is named in messages.
  std::string What(NodeId id) const {
    const Node& n = At(id);
    switch (n.kind) {
      case NodeKind::kNone:
        return "None";
      case NodeKind::kBool:
        return n.value ? "True" : "False";
      case NodeKind::kInt:
        return "int " + std::to_string(n.value);
      case NodeKind::kFloat:
        return "float";
      case NodeKind::kString:
        return "str " + Quote(texts_[n.ref]);
      case NodeKind::kBytes:
        return "bytes of length " + std::to_string(texts_[n.ref].size());
      case NodeKind::kList:
        return "list of " + std::to_string(containers_[n.ref].items.size());
      case NodeKind::kTuple:
        return "tuple of " + std::to_string(containers_[n.ref].items.size());
      case NodeKind::kDict:
        return "dict of " + std::to_string(containers_[n.ref].keys.size());
      case NodeKind::kArray:
        return "ndarray " + DescrName(arrays_[n.ref].dtype, arrays_[n.ref].itemsize) + " " +
               ShapeRepr(arrays_[n.ref].shape);
      case NodeKind::kGlobal:
        return "global " + GlobalName(static_cast<Global>(n.value));
      case NodeKind::kDtype:
        return "numpy.dtype " + Quote(dtypes_[n.ref].descr);
      case NodeKind::kWrapper:
        return "a NumpyArrayWrapper before its BUILD";
      case NodeKind::kPending:
        return "an ndarray before its BUILD";
    }
    return "?";
  }

  // --- stack and memo ---

  size_t Base() const { return marks_.empty() ? 0 : marks_.back(); }

  void Push(NodeId id) {
    if (stack_.size() + marks_.size() >= options_.max_stack)
      Fail("stack deeper than " + std::to_string(options_.max_stack) +
           " entries (PickleReadOptions::max_stack)");
    stack_.push_back(id);
  }

  NodeId Pop() {
    if (stack_.size() <= Base()) Fail("stack underflow");
    const NodeId id = stack_.back();
    stack_.pop_back();
    return id;
  }

  NodeId Top() {
    if (stack_.size() <= Base()) Fail("stack underflow");
    return stack_.back();
  }

  std::vector<NodeId> PopMark() {
    if (marks_.empty()) Fail("no MARK to pop to");
    const size_t base = marks_.back();
    marks_.pop_back();
    std::vector<NodeId> items(stack_.begin() + base, stack_.end());
    stack_.resize(base);
    return items;
  }

  void MemoPut(uint64_t index) {
    const NodeId top = Top();
    auto it = memo_.find(index);
    if (it != memo_.end()) {
      it->second = top;
      return;
    }
    if (memo_.size() >= options_.max_memo)
      Fail("more than " + std::to_string(options_.max_memo) +
           " memo entries (PickleReadOptions::max_memo)");
    memo_.emplace(index, top);
  }

  void MemoGet(uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end()) Fail("memo entry " + std::to_string(index) + " was never stored");
    Push(it->second);
  }

  uint64_t ParseDecimal(const std::string& line) {
    if (line.empty() || line.size() > 19 ||
        !std::all_of(line.begin(), line.end(), [](char c) { return c >= '0' && c <= '9'; }))
      Fail("expected a decimal memo index, found " + Quote(line));
    return std::stoull(line);
  }

  // --- typed views of stack values ---

  const Container& TupleOf(NodeId id, const char* what) {
    if (At(id).kind != NodeKind::kTuple)
      Fail(std::string("expected a tuple for ") + what + ", found " + What(id));
    return containers_[At(id).ref];
  }

  int64_t IntOf(NodeId id, const char* what) {
    if (At(id).kind != NodeKind::kInt)
      Fail(std::string("expected an int for ") + what + ", found " + What(id));
    return At(id).value;
  }

  const std::string& StringOf(NodeId id, const char* what) {
    if (At(id).kind != NodeKind::kString)
      Fail(std::string("expected a str for ") + what + ", found " + What(id));
    return texts_[At(id).ref];
  }

  const std::string& BytesOf(NodeId id, const char* what) {
    if (At(id).kind != NodeKind::kBytes)
      Fail(std::string("expected bytes for ") + what + ", found " + What(id));
    return texts_[At(id).ref];
  }

  const DtypeInfo& DtypeOf(NodeId id, const char* what) {
    if (At(id).kind != NodeKind::kDtype)
      Fail(std::string("expected a numpy.dtype for ") + what + ", found " + What(id));
    return dtypes_[At(id).ref];
  }

  bool TruthOf(NodeId id, const char* what) {
    const Node& n = At(id);
    if (n.kind == NodeKind::kBool || n.kind == NodeKind::kInt) return n.value != 0;
    Fail(std::string("expected a bool for ") + what + ", found " + What(id));
  }

  std::vector<int64_t> ShapeOf(NodeId id) {
    const Container& t = TupleOf(id, "an array shape");
    if (t.items.size() > kMaxDims)
      Fail("array of " + std::to_string(t.items.size()) + " dimensions (at most " +
           std::to_string(kMaxDims) + ")");
    std::vector<int64_t> shape;
    for (NodeId d : t.items) {
      const int64_t n = IntOf(d, "an array dimension");
      if (n < 0) Fail("negative array dimension " + std::to_string(n));
      shape.push_back(n);
    }
    return shape;
  }

  // Bytes an array of this shape and dtype holds, or a failure on overflow.
  uint64_t ByteCount(const std::vector<int64_t>& shape, const DtypeInfo& dtype) {
    uint64_t count = 1;
    for (int64_t d : shape)
      if (__builtin_mul_overflow(count, static_cast<uint64_t>(d), &count))
        Fail("array shape " + ShapeRepr(shape) + " overflows 64 bits");
    uint64_t bytes = 0;
    if (__builtin_mul_overflow(count, static_cast<uint64_t>(dtype.itemsize), &bytes))
      Fail("array shape " + ShapeRepr(shape) + " of " + dtype.descr + " overflows 64 bits");
    return bytes;
  }

  NpyArray MakeArray(const DtypeInfo& dtype, std::vector<int64_t> shape, bool fortran,
                     const uint8_t* bytes, size_t n) {
    NpyArray a;
    a.dtype = dtype.dtype;
    a.itemsize = dtype.itemsize;
    a.shape = std::move(shape);
    a.fortran_order = fortran;
    a.data.assign(bytes, bytes + n);
    if (dtype.byteorder == '>') {
      const size_t width = dtype.dtype == DType::kUnicode ? 4
                           : dtype.dtype == DType::kBytes ? 1
                                                          : dtype.itemsize;
      if (width > 1)
        for (size_t i = 0; i + width <= a.data.size(); i += width)
          std::reverse(a.data.begin() + i, a.data.begin() + i + width);
    }
    return a;
  }

  // --- NumPy and joblib objects ---

  // numpy.dtype(descr, align, copy): the type comes from descr; byte order
  // and flexible sizes may be refined by the BUILD that follows.
  DtypeInfo ParseDescr(const std::string& descr) {
    DtypeInfo info;
    info.descr = descr;
    size_t i = 0;
    if (!descr.empty() && std::strchr("<>|=", descr[0]) != nullptr) info.byteorder = descr[i++];
    const char kind = i < descr.size() ? descr[i++] : '\0';
    const std::string digits = descr.substr(std::min(i, descr.size()));
    const bool numeric =
        !digits.empty() && digits.size() <= 9 &&
        std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
    const uint64_t n = numeric ? std::stoull(digits) : 0;
    if (kind == 'O') {
      if (!options_.object_arrays || !(digits.empty() || digits == "8"))
        Fail("object arrays (dtype " + Quote(descr) +
             ") are not supported here: their elements are pickled Python objects, which only "
             "the importers that need them read (docs/FORMAT.md, \"Pickles\")");
      info.object = true;
      info.itemsize = 8;
      return info;
    }
    auto fixed = [&](DType t, size_t size) {
      info.dtype = t;
      info.itemsize = size;
      return info;
    };
    if (kind == 'f' && n == 4) return fixed(DType::kFloat32, 4);
    if (kind == 'f' && n == 8) return fixed(DType::kFloat64, 8);
    if (kind == 'i' && n == 4) return fixed(DType::kInt32, 4);
    if (kind == 'i' && n == 8) return fixed(DType::kInt64, 8);
    if (kind == 'u' && n == 1) return fixed(DType::kUInt8, 1);
    if (kind == 'b' && n == 1) return fixed(DType::kBool, 1);
    if (kind == '?' && digits.empty()) return fixed(DType::kBool, 1);
    if ((kind == 'U' || kind == 'S') && (numeric || digits.empty())) {
      info.flexible = true;
      info.dtype = kind == 'U' ? DType::kUnicode : DType::kBytes;
      info.itemsize = static_cast<size_t>(kind == 'U' ? 4 * n : n);  // 0: from BUILD.
      return info;
    }
    Fail("dtype " + Quote(descr) + " is not supported (supported: f4 f8 i4 i8 u1 b1 U<n> S<n>)");
  }

  // dtype.__setstate__: (version, byteorder, subarray, names, fields,
  // elsize, alignment, flags[, metadata]).
  void BuildDtype(NodeId target, NodeId state) {
    const Container& t = TupleOf(state, "a dtype state");
    if (t.items.size() != 8 && t.items.size() != 9)
      Fail("expected a dtype state of 8 or 9 items, found " + What(state));
    DtypeInfo& info = dtypes_[At(target).ref];
    const int64_t version = IntOf(t.items[0], "the dtype state version");
    if (version < 3 || version > 4)
      Fail("dtype state version " + std::to_string(version) + " is not supported (3 or 4)");
    const std::string& order = StringOf(t.items[1], "the dtype byte order");
    if (order.size() != 1 || std::strchr("<>|=", order[0]) == nullptr)
      Fail("expected a byte order '<', '>', '|' or '=', found " + Quote(order));
    for (size_t i = 2; i <= 4; ++i)
      if (At(t.items[i]).kind != NodeKind::kNone)
        Fail("structured and subarray dtypes are not supported, found " + What(t.items[i]) +
             " in the state of dtype " + Quote(info.descr));
    if (t.items.size() == 9 && At(t.items[8]).kind != NodeKind::kNone)
      Fail("dtypes with metadata are not supported (dtype " + Quote(info.descr) + ")");
    const int64_t elsize = IntOf(t.items[5], "the dtype element size");
    if (info.flexible) {
      if (elsize <= 0 || (info.itemsize != 0 && static_cast<uint64_t>(elsize) != info.itemsize) ||
          (info.dtype == DType::kUnicode && elsize % 4 != 0) || elsize > (int64_t{1} << 40))
        Fail("element size " + std::to_string(elsize) + " does not fit dtype " + Quote(info.descr));
      info.itemsize = static_cast<size_t>(elsize);
    } else if (elsize != -1 && static_cast<uint64_t>(elsize) != info.itemsize) {
      Fail("element size " + std::to_string(elsize) + " does not fit dtype " + Quote(info.descr));
    }
    info.byteorder = order[0];
  }

  const DtypeInfo& UsableDtype(NodeId id, const char* what, bool object_ok = false) {
    const DtypeInfo& info = DtypeOf(id, what);
    if (info.object && !object_ok)
      Fail(std::string("an object dtype is only read as an ndarray's state, not for ") + what);
    if (info.itemsize == 0)
      Fail("dtype " + Quote(info.descr) +
           " has no element size (zero-length strings are not "
           "supported)");
    return info;
  }

  void Reduce() {
    const NodeId args = Pop();
    const NodeId callable = Pop();
    if (At(callable).kind != NodeKind::kGlobal)
      Fail("REDUCE of " + What(callable) + ": only allowed NumPy callables are interpreted");
    const Container& a = TupleOf(args, "REDUCE arguments");
    const std::vector<NodeId> items = a.items;  // Copied: new nodes may grow containers_.
    const Global g = static_cast<Global>(At(callable).value);
    switch (g) {
      case Global::kDtype: {
        if (items.empty() || items.size() > 3)
          Fail("numpy.dtype takes 1 to 3 arguments, found " + What(args));
        DtypeInfo info = ParseDescr(StringOf(items[0], "the dtype descr"));
        dtypes_.push_back(std::move(info));
        Push(NewNode(NodeKind::kDtype, static_cast<uint32_t>(dtypes_.size() - 1)));
        return;
      }
      case Global::kReconstruct: {
        if (items.size() != 3) Fail("_reconstruct takes 3 arguments, found " + What(args));
        if (At(items[0]).kind != NodeKind::kGlobal ||
            static_cast<Global>(At(items[0]).value) != Global::kNdarray)
          Fail("_reconstruct of " + What(items[0]) + ": only numpy.ndarray is supported");
        Push(NewNode(NodeKind::kPending));
        return;
      }
      case Global::kScalar: {
        if (items.size() != 2) Fail("numpy scalar takes 2 arguments, found " + What(args));
        const DtypeInfo dtype = UsableDtype(items[0], "a NumPy scalar");
        const std::string& bytes = BytesOf(items[1], "a NumPy scalar's value");
        if (bytes.size() != dtype.itemsize)
          Fail("NumPy scalar of dtype " + Quote(dtype.descr) + " needs " +
               std::to_string(dtype.itemsize) + " bytes, found " + std::to_string(bytes.size()));
        const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes.data());
        Push(NewNode(NodeKind::kArray, AddArray(MakeArray(dtype, {}, false, p, bytes.size()))));
        return;
      }
      case Global::kFromBuffer: {
        if (items.size() != 4) Fail("_frombuffer takes 4 arguments, found " + What(args));
        const std::string& buffer = BytesOf(items[0], "an array buffer");
        const DtypeInfo dtype = UsableDtype(items[1], "an array");
        std::vector<int64_t> shape = ShapeOf(items[2]);
        const std::string& order = StringOf(items[3], "an array order");
        if (order != "C" && order != "F") Fail("expected order 'C' or 'F', found " + Quote(order));
        if (ByteCount(shape, dtype) != buffer.size())
          Fail("array " + ShapeRepr(shape) + " of " + Quote(dtype.descr) + " needs " +
               std::to_string(ByteCount(shape, dtype)) + " bytes, the buffer has " +
               std::to_string(buffer.size()));
        const uint8_t* p = reinterpret_cast<const uint8_t*>(buffer.data());
        Push(NewNode(NodeKind::kArray,
                     AddArray(MakeArray(dtype, std::move(shape), order == "F", p, buffer.size()))));
        return;
      }
      case Global::kCodecsEncode: {
        if (items.size() != 2) Fail("_codecs.encode takes 2 arguments here, found " + What(args));
        const std::string& encoding = StringOf(items[1], "the encoding");
        if (encoding != "latin1" && encoding != "latin-1")
          Fail("_codecs.encode is only read with 'latin1', found " + Quote(encoding));
        std::string latin1;
        if (!Utf8ToLatin1(StringOf(items[0], "the text to encode"), &latin1))
          Fail("text has characters above U+00FF: it is not latin-1 encoded bytes");
        texts_.push_back(std::move(latin1));
        Push(NewNode(NodeKind::kBytes, static_cast<uint32_t>(texts_.size() - 1)));
        return;
      }
      case Global::kBytes: {
        if (!items.empty()) Fail("bytes() is only read without arguments, found " + What(args));
        texts_.emplace_back();
        Push(NewNode(NodeKind::kBytes, static_cast<uint32_t>(texts_.size() - 1)));
        return;
      }
      case Global::kArrayWrapper:
      case Global::kNdarray:
        break;
    }
    Fail("REDUCE of " + GlobalName(g) + " is not supported");
  }

  void NewObj() {
    const NodeId args = Pop();
    const NodeId cls = Pop();
    if (At(cls).kind != NodeKind::kGlobal ||
        static_cast<Global>(At(cls).value) != Global::kArrayWrapper)
      Fail("NEWOBJ of " + What(cls) + ": only joblib's NumpyArrayWrapper is created this way");
    if (!TupleOf(args, "NEWOBJ arguments").items.empty())
      Fail("NumpyArrayWrapper takes no NEWOBJ arguments, found " + What(args));
    Push(NewNode(NodeKind::kWrapper));
  }

  // ndarray.__setstate__: (version, shape, dtype, is_fortran, rawdata), the
  // version being optional.
  void BuildArray(NodeId target, NodeId state) {
    const Container& t = TupleOf(state, "an ndarray state");
    std::vector<NodeId> items = t.items;
    if (items.size() == 5) {
      if (IntOf(items[0], "the ndarray state version") != 1)
        Fail("ndarray state version " + std::to_string(At(items[0]).value) +
             " is not supported (1)");
      items.erase(items.begin());
    }
    if (items.size() != 4) Fail("expected an ndarray state of 4 or 5 items, found " + What(state));
    std::vector<int64_t> shape = ShapeOf(items[0]);
    const DtypeInfo dtype = UsableDtype(items[1], "an ndarray", /*object_ok=*/true);
    const bool fortran = TruthOf(items[2], "is_fortran");
    if (dtype.object) {
      // The state holds the elements as a list of values.
      if (shape.size() > 1)
        Fail("object arrays of rank " + std::to_string(shape.size()) + " are not supported (0 or 1)");
      if (At(items[3]).kind != NodeKind::kList)
        Fail("expected the elements of an object array as a list, found " + What(items[3]));
      const Container& elements = containers_[At(items[3]).ref];
      const size_t n = shape.empty() ? 1 : static_cast<size_t>(shape[0]);
      if (elements.items.size() != n)
        Fail("object array " + ShapeRepr(shape) + " holds " + std::to_string(elements.items.size()) +
             " elements");
      nodes_[target] = shape.empty() ? nodes_[elements.items[0]] : nodes_[items[3]];
      return;
    }
    const std::string& raw = BytesOf(items[3], "the ndarray data");
    const uint64_t n = ByteCount(shape, dtype);
    if (n != raw.size())
      Fail("array " + ShapeRepr(shape) + " of " + Quote(dtype.descr) + " needs " +
           std::to_string(n) + " bytes, found " + std::to_string(raw.size()));
    const uint8_t* p = reinterpret_cast<const uint8_t*>(raw.data());
    const uint32_t ref = AddArray(MakeArray(dtype, std::move(shape), fortran, p, raw.size()));
    nodes_[target] = {NodeKind::kArray, ref, 0};
  }

  // joblib's NumpyArrayWrapper.read_array: the state names the array, whose
  // bytes follow in the stream (after the alignment padding of joblib >= 1.2).
  void BuildWrapper(NodeId target, NodeId state) {
    if (At(state).kind != NodeKind::kDict)
      Fail("expected a dict as NumpyArrayWrapper state, found " + What(state));
    const Container& d = containers_[At(state).ref];
    bool have_subclass = false, have_shape = false, have_order = false, have_dtype = false;
    std::vector<int64_t> shape;
    bool fortran = false;
    DtypeInfo dtype;
    bool padded = false;
    for (size_t i = 0; i < d.keys.size(); ++i) {
      if (At(d.keys[i]).kind != NodeKind::kString)
        Fail("NumpyArrayWrapper state key " + What(d.keys[i]) + " is not a str");
      const std::string& key = texts_[At(d.keys[i]).ref];
      const NodeId value = d.items[i];
      if (key == "subclass") {
        if (At(value).kind != NodeKind::kGlobal ||
            static_cast<Global>(At(value).value) != Global::kNdarray)
          Fail("NumpyArrayWrapper of " + What(value) + ": only numpy.ndarray is supported");
        have_subclass = true;
      } else if (key == "shape") {
        shape = ShapeOf(value);
        have_shape = true;
      } else if (key == "order") {
        const std::string& order = StringOf(value, "the array order");
        if (order != "C" && order != "F") Fail("expected order 'C' or 'F', found " + Quote(order));
        fortran = order == "F";
        have_order = true;
      } else if (key == "dtype") {
        dtype = UsableDtype(value, "a NumpyArrayWrapper");
        have_dtype = true;
      } else if (key == "allow_mmap") {
        TruthOf(value, "allow_mmap");
      } else if (key == "numpy_array_alignment_bytes") {
        if (At(value).kind != NodeKind::kNone) {
          const int64_t align = IntOf(value, "numpy_array_alignment_bytes");
          if (align < 1 || align > 255)
            Fail("numpy_array_alignment_bytes must be in [1, 255], found " + std::to_string(align));
          padded = true;
        }
      } else {
        Fail("unexpected NumpyArrayWrapper attribute " + Quote(key) +
             " (known: subclass, shape, order, dtype, allow_mmap, numpy_array_alignment_bytes)");
      }
    }
    if (!have_subclass || !have_shape || !have_order || !have_dtype)
      Fail("NumpyArrayWrapper state lacks one of subclass, shape, order, dtype: found " +
           What(state));
    // joblib reads the bytes from the file itself, past any frame; a frame
    // still holding opcodes here means the file was not written by joblib.
    if (InFrame()) Fail("array data would start inside an unfinished frame");
    if (padded) {
      const uint8_t pad = *Read(1);
      const uint8_t* fill = Read(pad);
      for (size_t i = 0; i < pad; ++i)
        if (fill[i] != 0xff) Fail("alignment padding byte " + std::to_string(i) + " is not 0xFF");
    }
    const uint64_t n = ByteCount(shape, dtype);
    if (n > size_ - pos_)
      Fail("array " + ShapeRepr(shape) + " of " + Quote(dtype.descr) + " needs " +
           std::to_string(n) + " bytes, " + std::to_string(size_ - pos_) + " left");
    const uint8_t* p = Read(n);
    const uint32_t ref = AddArray(MakeArray(dtype, std::move(shape), fortran, p, n));
    nodes_[target] = {NodeKind::kArray, ref, 0};
  }

  void Build() {
    const NodeId state = Pop();
    const NodeId target = Top();
    switch (At(target).kind) {
      case NodeKind::kDtype:
        BuildDtype(target, state);
        return;
      case NodeKind::kPending:
        BuildArray(target, state);
        return;
      case NodeKind::kWrapper:
        BuildWrapper(target, state);
        return;
      default:
        Fail("BUILD of " + What(target) + " is not supported");
    }
  }

  void LoadGlobal(const std::string& module, const std::string& name) {
    for (const AllowedGlobal& a : kAllowedGlobals) {
      if (module == a.module && name == a.name) {
        Push(NewNode(NodeKind::kGlobal, 0, static_cast<int64_t>(a.global)));
        return;
      }
    }
    Fail("global " + Quote(module + "." + name) +
         " is not allowed: dsag reads only NumPy arrays, dtypes and scalars and joblib's array "
         "wrappers, and never imports or calls what a pickle names");
  }

  // --- containers ---

  void SetItem(NodeId dict, NodeId key, NodeId value) {
    if (At(dict).kind != NodeKind::kDict) Fail("SETITEM on " + What(dict) + ", not a dict");
    Container& c = containers_[At(dict).ref];
    const Node& k = At(key);
    uint32_t* slot = nullptr;
    if (k.kind == NodeKind::kInt) {
      const auto [it, fresh] = c.int_keys.emplace(k.value, static_cast<uint32_t>(c.keys.size()));
      if (!fresh) slot = &it->second;
    } else if (k.kind == NodeKind::kString) {
      const auto [it, fresh] =
          c.string_keys.emplace(texts_[k.ref], static_cast<uint32_t>(c.keys.size()));
      if (!fresh) slot = &it->second;
    } else {
      Fail("dict keys must be int or str, found " + What(key));
    }
    if (slot != nullptr) {
      c.items[*slot] = value;  // Python keeps the first position, the last value.
      return;
    }
    c.keys.push_back(key);
    c.items.push_back(value);
  }

  Container& ListOf(NodeId id) {
    if (At(id).kind != NodeKind::kList) Fail("APPEND to " + What(id) + ", not a list");
    return containers_[At(id).ref];
  }

  // --- one opcode; true at STOP ---

  bool Step() {
    switch (op_) {
      case kProto: {
        const uint8_t version = *Read(1);
        if (version > 5) Fail("pickle protocol " + std::to_string(version) + " is not supported");
        return false;
      }
      case kFrame: {
        const uint64_t n = LoadLe(Read(8), 8);
        if (InFrame()) Fail("a new frame begins before the end of the current one");
        if (n > size_ - pos_)
          Fail("frame of " + std::to_string(n) + " bytes, " + std::to_string(size_ - pos_) +
               " left");
        frame_end_ = pos_ + static_cast<size_t>(n);
        return false;
      }
      case kStop:
        Top();
        return true;
      case kMark:
        if (stack_.size() + marks_.size() >= options_.max_stack)
          Fail("stack deeper than " + std::to_string(options_.max_stack) +
               " entries (PickleReadOptions::max_stack)");
        marks_.push_back(stack_.size());
        return false;
      case kNone:
        Push(kNoneNode);
        return false;
      case kNewTrue:
        Push(kTrueNode);
        return false;
      case kNewFalse:
        Push(kFalseNode);
        return false;
      case kBinInt:
        Push(NewNode(NodeKind::kInt, 0,
                     static_cast<int32_t>(static_cast<uint32_t>(LoadLe(Read(4), 4)))));
        return false;
      case kBinInt1:
        Push(NewNode(NodeKind::kInt, 0, *Read(1)));
        return false;
      case kBinInt2:
        Push(NewNode(NodeKind::kInt, 0, static_cast<int64_t>(LoadLe(Read(2), 2))));
        return false;
      case kLong1: {
        const uint8_t n = *Read(1);
        const uint8_t* p = Read(n);
        int64_t v = 0;
        if (n > 0) {
          // Little-endian two's complement; bytes past the eighth must only
          // extend the sign.
          const size_t used = std::min<size_t>(n, 8);
          uint64_t u = LoadLe(p, static_cast<int>(used));
          const bool negative = (p[used - 1] & 0x80) != 0;
          if (used < 8 && negative) u |= ~uint64_t{0} << (8 * used);
          for (size_t i = 8; i < n; ++i)
            if (p[i] != (negative ? 0xff : 0x00)) Fail("integer does not fit in 64 bits");
          v = static_cast<int64_t>(u);
        }
        Push(NewNode(NodeKind::kInt, 0, v));
        return false;
      }
      case kBinFloat: {
        const uint8_t* p = Read(8);
        uint64_t bits = 0;
        for (int i = 0; i < 8; ++i) bits = (bits << 8) | p[i];  // Big-endian.
        Push(NewNode(NodeKind::kFloat, 0, static_cast<int64_t>(bits)));
        return false;
      }
      case kShortBinUnicode: {
        const uint8_t n = *Read(1);
        Push(NewText(NodeKind::kString, Read(n), n));
        return false;
      }
      case kBinUnicode: {
        const uint64_t n = LoadLe(Read(4), 4);
        Push(NewText(NodeKind::kString, Read(n), n));
        return false;
      }
      case kBinUnicode8: {
        const uint64_t n = LoadLe(Read(8), 8);
        Push(NewText(NodeKind::kString, Read(n), n));
        return false;
      }
      case kShortBinBytes: {
        const uint8_t n = *Read(1);
        Push(NewText(NodeKind::kBytes, Read(n), n));
        return false;
      }
      case kBinBytes: {
        const uint64_t n = LoadLe(Read(4), 4);
        Push(NewText(NodeKind::kBytes, Read(n), n));
        return false;
      }
      case kBinBytes8:
      case kByteArray8: {
        const uint64_t n = LoadLe(Read(8), 8);
        Push(NewText(NodeKind::kBytes, Read(n), n));
        return false;
      }
      case kEmptyList:
        Push(NewContainer(NodeKind::kList));
        return false;
      case kEmptyTuple:
        Push(NewContainer(NodeKind::kTuple));
        return false;
      case kEmptyDict:
        Push(NewContainer(NodeKind::kDict));
        return false;
      case kTuple:
        Push(NewContainer(NodeKind::kTuple, PopMark()));
        return false;
      case kTuple1:
      case kTuple2:
      case kTuple3: {
        const size_t n = op_ - kTuple1 + 1;
        if (stack_.size() - Base() < n) Fail("stack underflow");
        std::vector<NodeId> items(stack_.end() - n, stack_.end());
        stack_.resize(stack_.size() - n);
        Push(NewContainer(NodeKind::kTuple, std::move(items)));
        return false;
      }
      case kAppend: {
        const NodeId value = Pop();
        ListOf(Top()).items.push_back(value);
        return false;
      }
      case kAppends: {
        std::vector<NodeId> items = PopMark();
        Container& list = ListOf(Top());
        list.items.insert(list.items.end(), items.begin(), items.end());
        return false;
      }
      case kSetItem: {
        const NodeId value = Pop();
        const NodeId key = Pop();
        SetItem(Top(), key, value);
        return false;
      }
      case kSetItems: {
        const std::vector<NodeId> items = PopMark();
        if (items.size() % 2 != 0) Fail("SETITEMS with an odd number of items");
        const NodeId dict = Top();
        for (size_t i = 0; i < items.size(); i += 2) SetItem(dict, items[i], items[i + 1]);
        return false;
      }
      case kGlobal: {
        const std::string module = ReadLine();
        const std::string name = ReadLine();
        LoadGlobal(module, name);
        return false;
      }
      case kStackGlobal: {
        const NodeId name = Pop();
        const NodeId module = Pop();
        LoadGlobal(StringOf(module, "the STACK_GLOBAL module"),
                   StringOf(name, "the STACK_GLOBAL name"));
        return false;
      }
      case kReduce:
        Reduce();
        return false;
      case kNewObj:
        NewObj();
        return false;
      case kBuild:
        Build();
        return false;
      case kPut:
        MemoPut(ParseDecimal(ReadLine()));
        return false;
      case kBinPut:
        MemoPut(*Read(1));
        return false;
      case kLongBinPut:
        MemoPut(LoadLe(Read(4), 4));
        return false;
      case kMemoize:
        MemoPut(memo_.size());
        return false;
      case kGet:
        MemoGet(ParseDecimal(ReadLine()));
        return false;
      case kBinGet:
        MemoGet(*Read(1));
        return false;
      case kLongBinGet:
        MemoGet(LoadLe(Read(4), 4));
        return false;
      default:
        break;
    }
    if (OpcodeName(op_) != nullptr)
      Fail(std::string("opcode ") + OpcodeName(op_) +
           " is not supported (only the subset joblib and NumPy pickles use is read)");
    Fail("unknown opcode; this is not a pickle or it is corrupt");
  }

  // --- the result ---

  // Turns the node graph into values. Shared nodes are converted once and
  // shared; a container holding itself is rejected, and nesting is bounded
  // along every path so destroying or walking the result cannot overflow.
  UnpickledValue ConvertRoot(NodeId root) {
    op_pos_ = pos_ - 1;
    converted_.assign(nodes_.size(), UnpickledValue());
    state_.assign(nodes_.size(), 0);
    height_.assign(nodes_.size(), 0);
    expanded_.assign(nodes_.size(), 1);
    return Convert(root, 0);
  }

  UnpickledValue Convert(NodeId id, int depth) {
    if (state_[id] == 2) {
      if (depth + height_[id] > options_.max_depth) DepthFail();
      return converted_[id];
    }
    if (state_[id] == 1) Fail("recursive structure: a container holds itself");
    const Node n = At(id);
    UnpickledValue value;
    int height = 0;
    uint64_t expanded = 1;
    switch (n.kind) {
      case NodeKind::kNone:
        break;
      case NodeKind::kBool:
        value = UnpickledValue::Bool(n.value != 0);
        break;
      case NodeKind::kInt:
        value = UnpickledValue::Int(n.value);
        break;
      case NodeKind::kFloat: {
        double d;
        const uint64_t bits = static_cast<uint64_t>(n.value);
        std::memcpy(&d, &bits, sizeof(d));
        value = UnpickledValue::Float(d);
        break;
      }
      // Each node is converted once, so its payload can be moved out.
      case NodeKind::kString:
        value = UnpickledValue::String(std::move(texts_[n.ref]));
        break;
      case NodeKind::kBytes:
        value = UnpickledValue::Bytes(std::move(texts_[n.ref]));
        break;
      case NodeKind::kArray:
        value = UnpickledValue::Array(std::move(arrays_[n.ref]));
        break;
      case NodeKind::kList:
      case NodeKind::kTuple:
      case NodeKind::kDict: {
        if (depth + 1 > options_.max_depth) DepthFail();
        state_[id] = 1;
        const Container& c = containers_[n.ref];
        std::vector<UnpickledValue> items, keys;
        items.reserve(c.items.size());
        for (NodeId child : c.items) {
          items.push_back(Convert(child, depth + 1));
          height = std::max(height, height_[child]);
          expanded += expanded_[child];
        }
        for (NodeId key : c.keys) keys.push_back(Convert(key, depth + 1));
        expanded += c.keys.size();
        ++height;
        // Shared parts are counted once per reference, so that walking the
        // result as a tree (as most callers do) stays bounded too.
        if (expanded > options_.max_objects)
          Fail("the result, counting shared values once per reference, holds more than " +
               std::to_string(options_.max_objects) + " values (PickleReadOptions::max_objects)");
        value = n.kind == NodeKind::kList ? UnpickledValue::List(std::move(items))
                : n.kind == NodeKind::kTuple
                    ? UnpickledValue::Tuple(std::move(items))
                    : UnpickledValue::Dict(std::move(keys), std::move(items));
        break;
      }
      case NodeKind::kGlobal:
      case NodeKind::kDtype:
      case NodeKind::kWrapper:
      case NodeKind::kPending:
        Fail("the result holds " + What(id) + ", which is not a data value");
    }
    state_[id] = 2;
    height_[id] = height;
    expanded_[id] = expanded;
    converted_[id] = value;
    return value;
  }

  [[noreturn]] void DepthFail() const {
    Fail("containers nested deeper than " + std::to_string(options_.max_depth) +
         " (PickleReadOptions::max_depth)");
  }

  const uint8_t* data_;
  size_t size_;
  const std::string& source_;
  const PickleReadOptions& options_;
  size_t pos_ = 0;
  size_t frame_end_ = 0;
  size_t op_pos_ = 0;
  uint8_t op_ = 0;
  bool op_read_ = false;  // Whether op_ is the opcode at op_pos_ (for messages).

  std::vector<Node> nodes_;
  std::vector<std::string> texts_;
  std::vector<Container> containers_;
  std::vector<NpyArray> arrays_;
  std::vector<DtypeInfo> dtypes_;
  std::vector<NodeId> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, NodeId> memo_;

  std::vector<UnpickledValue> converted_;
  std::vector<uint8_t> state_;  // 0 not seen, 1 being converted, 2 done.
  std::vector<int> height_;
  std::vector<uint64_t> expanded_;  // Values in the subtree, shared ones repeated.
};

// --- compression ---

struct Magic {
  const char* bytes;
  size_t size;
  const char* name;
};

// joblib's compressor prefixes (joblib/compressor.py), in the order joblib
// tests them.
constexpr Magic kUnsupportedMagics[] = {
    {"ZF", 2, "joblib < 0.10 ('ZF' zlib file)"},
    {"BZ", 2, "bz2"},
    {"\x5d\x00", 2, "lzma"},
    {"\xfd\x37\x7a\x58\x5a", 5, "xz"},
    {"\x04\x22\x4d\x18", 4, "lz4"},
};

std::vector<uint8_t> Inflate(const uint8_t* bytes, size_t size, int window_bits, const char* format,
                             const std::string& source, const PickleReadOptions& options) {
  z_stream zs{};
  if (inflateInit2(&zs, window_bits) != Z_OK) throw std::bad_alloc();
  std::vector<uint8_t> out;
  // The cap: the option's, and no more than a stream of this size can
  // plausibly hold (formats/input_limits.h).
  const uint64_t cap = std::min<uint64_t>(options.max_decompressed_bytes, MaxInflatedBytes(size));
  // A guess at the ratio; the loop grows the buffer up to the cap.
  const uint64_t guess = std::min<uint64_t>(cap, std::max<uint64_t>(uint64_t{2} * size, 1 << 16));
  out.resize(static_cast<size_t>(guess));
  size_t in_pos = 0, out_pos = 0;
  int ret = Z_OK;
  std::string error;
  while (ret != Z_STREAM_END) {
    if (out_pos == out.size()) {
      if (out.size() >= cap) {
        error = cap < options.max_decompressed_bytes
                    ? CheckInflatedSize(size, out.size() + 1)
                    : "inflates to more than " + std::to_string(options.max_decompressed_bytes) +
                          " bytes (PickleReadOptions::max_decompressed_bytes)";
        break;
      }
      out.resize(static_cast<size_t>(std::min<uint64_t>(cap, uint64_t{2} * out.size())));
    }
    const size_t in_chunk = std::min<size_t>(size - in_pos, 1u << 30);
    const size_t out_chunk = std::min<size_t>(out.size() - out_pos, 1u << 30);
    zs.next_in = const_cast<Bytef*>(bytes + in_pos);
    zs.avail_in = static_cast<uInt>(in_chunk);
    zs.next_out = out.data() + out_pos;
    zs.avail_out = static_cast<uInt>(out_chunk);
    ret = inflate(&zs, Z_NO_FLUSH);
    const size_t consumed = in_chunk - zs.avail_in, produced = out_chunk - zs.avail_out;
    in_pos += consumed;
    out_pos += produced;
    if (ret == Z_STREAM_END) break;
    if (ret == Z_NEED_DICT || ret == Z_DATA_ERROR) {
      error =
          std::string("corrupt ") + format + " stream" + (zs.msg ? std::string(": ") + zs.msg : "");
      break;
    }
    if (ret == Z_MEM_ERROR) {
      inflateEnd(&zs);
      throw std::bad_alloc();
    }
    if (consumed == 0 && produced == 0 && zs.avail_out != 0) {
      // No input left to make progress with: the stream stops before its end.
      error = std::string("truncated ") + format + " stream after " + std::to_string(out_pos) +
              " inflated bytes";
      break;
    }
  }
  inflateEnd(&zs);
  if (!error.empty()) throw InputError(source, "compression", error);
  if (in_pos != size)
    throw InputError(
        source, "compression",
        std::to_string(size - in_pos) + " bytes follow the end of the " + format + " stream");
  out.resize(out_pos);  // Not shrunk: the buffer only lives while it is parsed.
  return out;
}

void CheckOptions(const PickleReadOptions& options) {
  const std::string reason = options.Check();
  if (!reason.empty()) throw std::invalid_argument("PickleReadOptions: " + reason);
}

}  // namespace

UnpickledValue ParsePickle(const uint8_t* bytes, size_t size, const std::string& source,
                           const PickleReadOptions& options) {
  CheckOptions(options);
  return Machine(bytes, size, source, options).Run();
}

UnpickledValue ParseNpyObjectArray(const uint8_t* bytes, size_t size, const std::string& source,
                                   PickleReadOptions options) {
  const NpyObjectHeader header = ParseNpyObjectHeader(bytes, size, source);
  if (header.shape.size() > 1)
    throw InputError(source, "shape",
                     "object arrays of rank " + std::to_string(header.shape.size()) +
                         " are not supported (0 or 1)");
  options.object_arrays = true;
  CheckOptions(options);
  const UnpickledValue v =
      Machine(bytes + header.data_offset, size - header.data_offset, source, options).Run();
  // The pickle must be of the array the header describes.
  const bool list = v.kind() == UnpickledValue::Kind::kList;
  if (!header.shape.empty() &&
      (!list || v.elements().size() != static_cast<size_t>(header.shape[0])))
    throw InputError(source, "data",
                     "the header says an object array " + ShapeRepr(header.shape) +
                         ", the pickle holds " + v.Describe());
  return v;
}

UnpickledValue ParseJoblib(const uint8_t* bytes, size_t size, const std::string& source,
                           const PickleReadOptions& options) {
  CheckOptions(options);
  if (size == 0) throw InputError(source, "", "empty file: expected a pickle");
  for (const Magic& m : kUnsupportedMagics) {
    if (size >= m.size && std::memcmp(bytes, m.bytes, m.size) == 0)
      throw InputError(source, "compression",
                       std::string(m.name) +
                           "-compressed joblib files are not supported (only zlib and gzip); "
                           "re-save with joblib.dump(..., compress=('zlib', 3))");
  }
  if (bytes[0] == 0x78) {
    const std::vector<uint8_t> raw = Inflate(bytes, size, 15, "zlib", source, options);
    return Machine(raw.data(), raw.size(), source, options).Run();
  }
  if (size >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b) {
    const std::vector<uint8_t> raw = Inflate(bytes, size, 31, "gzip", source, options);
    return Machine(raw.data(), raw.size(), source, options).Run();
  }
  return Machine(bytes, size, source, options).Run();
}

UnpickledValue ReadJoblib(const std::string& path, const PickleReadOptions& options) {
  CheckOptions(options);
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  return ParseJoblib(bytes.data(), bytes.size(), path, options);
}

PickleValue ToPickleValue(const UnpickledValue& v) {
  using Kind = UnpickledValue::Kind;
  switch (v.kind()) {
    case Kind::kNone:
      return PickleValue::None();
    case Kind::kBool:
      return PickleValue::Bool(v.bool_value());
    case Kind::kInt:
      return PickleValue::Int(v.int_value());
    case Kind::kFloat:
      return PickleValue::Float(v.float_value());
    case Kind::kString:
      return PickleValue::String(v.string_value());
    case Kind::kList:
    case Kind::kTuple: {
      std::vector<PickleValue> items;
      for (const UnpickledValue& e : v.elements()) items.push_back(ToPickleValue(e));
      return v.kind() == Kind::kList ? PickleValue::List(items) : PickleValue::Tuple(items);
    }
    case Kind::kDict: {
      PickleValue d = PickleValue::Dict();
      for (size_t i = 0; i < v.dict_size(); ++i)
        d.Set(ToPickleValue(v.dict_key(i)), ToPickleValue(v.dict_value(i)));
      return d;
    }
    case Kind::kArray:
      return PickleValue::Array(v.array());
    case Kind::kBytes:
      break;
  }
  throw core::UsageError("ToPickleValue: the pickle writer has no bytes kind");
}

}  // namespace dsag::formats
