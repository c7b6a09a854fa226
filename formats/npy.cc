#include "formats/npy.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "core/error.h"

// Element bytes are kept little-endian in memory and copied straight into
// host values, which is only right on a little-endian host.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "dsag assumes a little-endian host");

namespace dsag::formats {
namespace {

using core::InputError;

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicLen = 6;
constexpr size_t kArrayAlign = 64;           // NumPy pads headers to this.
constexpr size_t kGrowthAxisMaxDigits = 21;  // NumPy's spare room for a growing axis.
constexpr int kMaxLiteralDepth = 32;
// Where conversion errors point when an array no longer knows its file.
constexpr char kArraySource[] = "npy array";

// Renders bytes for an error message: printable ASCII kept, the rest escaped.
std::string Quote(std::string_view s, size_t max_len = 80) {
  return core::QuoteForError(s, max_len);
}

// --- A Python literal subset: what ast.literal_eval accepts in NumPy headers ---

struct PyValue {
  enum class Kind { kStr, kInt, kBool, kNone, kTuple, kList, kDict };
  Kind kind = Kind::kNone;
  std::string str;
  int64_t integer = 0;
  bool boolean = false;
  std::vector<PyValue> items;     // Tuple and list elements; dict values.
  std::vector<std::string> keys;  // Dict keys (only string keys are accepted).
};

std::string Describe(const PyValue& v, int depth = 0) {
  switch (v.kind) {
    case PyValue::Kind::kStr:
      return Quote(v.str, 40);
    case PyValue::Kind::kInt:
      return std::to_string(v.integer);
    case PyValue::Kind::kBool:
      return v.boolean ? "True" : "False";
    case PyValue::Kind::kNone:
      return "None";
    case PyValue::Kind::kTuple:
    case PyValue::Kind::kList:
    case PyValue::Kind::kDict: {
      const bool tuple = v.kind == PyValue::Kind::kTuple;
      const bool dict = v.kind == PyValue::Kind::kDict;
      std::string out = tuple ? "(" : dict ? "{" : "[";
      for (size_t i = 0; i < v.items.size(); ++i) {
        if (i > 0) out += ", ";
        if (depth > 2 || i >= 8) {
          out += "...";
          break;
        }
        if (dict) out += Quote(v.keys[i], 40) + ": ";
        out += Describe(v.items[i], depth + 1);
      }
      if (tuple && v.items.size() == 1) out += ",";
      return out + (tuple ? ")" : dict ? "}" : "]");
    }
  }
  return "?";
}

class LiteralParser {
 public:
  // allow_long_suffix: accept Python 2's "3L" integers, as NumPy does for
  // version 1.0 and 2.0 headers.
  LiteralParser(std::string_view text, bool allow_long_suffix, const std::string& source)
      : text_(text), allow_long_(allow_long_suffix), source_(source) {}

  PyValue Parse() {
    PyValue v = Value(0);
    SkipSpace();
    if (pos_ != text_.size()) Fail("unexpected text after the dictionary");
    return v;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(source_, "header",
                     what + " at offset " + std::to_string(pos_) + " of " + Quote(text_, 120));
  }

  void SkipSpace() {
    while (pos_ < text_.size() &&
           (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n' ||
            text_[pos_] == '\r' || text_[pos_] == '\f')) {
      ++pos_;
    }
  }

  char Peek() {
    SkipSpace();
    if (pos_ >= text_.size()) Fail("unexpected end of header");
    return text_[pos_];
  }

  PyValue Value(int depth) {
    if (depth > kMaxLiteralDepth) Fail("nesting deeper than " + std::to_string(kMaxLiteralDepth));
    const char c = Peek();
    if (c == '\'' || c == '"') return String();
    if (c == '(' || c == '[') return Sequence(depth);
    if (c == '{') return Dict(depth);
    if (c == '-' || c == '+' || (c >= '0' && c <= '9')) return Int();
    if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') return Name();
    Fail("unexpected character " + Quote(std::string_view(&text_[pos_], 1)));
  }

  PyValue String() {
    const char quote = text_[pos_++];
    PyValue v;
    v.kind = PyValue::Kind::kStr;
    while (true) {
      if (pos_ >= text_.size()) Fail("unterminated string");
      const char c = text_[pos_++];
      if (c == quote) break;
      if (c == '\n') Fail("newline inside a string");
      if (c != '\\') {
        v.str += c;
        continue;
      }
      if (pos_ >= text_.size()) Fail("unterminated string");
      const char e = text_[pos_++];
      switch (e) {
        case '\\':
          v.str += '\\';
          break;
        case '\'':
          v.str += '\'';
          break;
        case '"':
          v.str += '"';
          break;
        case 'n':
          v.str += '\n';
          break;
        case 't':
          v.str += '\t';
          break;
        case 'r':
          v.str += '\r';
          break;
        case '0':
          v.str += '\0';
          break;
        default:
          Fail(std::string("unsupported escape \\") + e);
      }
    }
    return v;
  }

  PyValue Int() {
    bool negative = false;
    if (text_[pos_] == '-' || text_[pos_] == '+') {
      negative = text_[pos_] == '-';
      ++pos_;
      SkipSpace();  // Python allows "- 3".
    }
    if (pos_ >= text_.size() || text_[pos_] < '0' || text_[pos_] > '9') Fail("expected digits");
    uint64_t magnitude = 0;
    const uint64_t limit = negative ? uint64_t{1} << 63 : (uint64_t{1} << 63) - 1;
    while (pos_ < text_.size() && text_[pos_] >= '0' && text_[pos_] <= '9') {
      const uint64_t digit = static_cast<uint64_t>(text_[pos_] - '0');
      if (magnitude > (limit - digit) / 10) Fail("integer does not fit in 64 bits");
      magnitude = magnitude * 10 + digit;
      ++pos_;
    }
    if (allow_long_ && pos_ < text_.size() && text_[pos_] == 'L') ++pos_;
    if (pos_ < text_.size() && (std::isalnum(static_cast<unsigned char>(text_[pos_])) ||
                                text_[pos_] == '_' || text_[pos_] == '.')) {
      Fail("unsupported number syntax");
    }
    PyValue v;
    v.kind = PyValue::Kind::kInt;
    v.integer = negative ? static_cast<int64_t>(0 - magnitude) : static_cast<int64_t>(magnitude);
    return v;
  }

  PyValue Name() {
    const size_t start = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
      ++pos_;
    }
    const std::string_view name = text_.substr(start, pos_ - start);
    PyValue v;
    if (name == "True" || name == "False") {
      v.kind = PyValue::Kind::kBool;
      v.boolean = name == "True";
    } else if (name == "None") {
      v.kind = PyValue::Kind::kNone;
    } else {
      pos_ = start;
      Fail("unsupported name " + Quote(name, 40) + " (expected a literal)");
    }
    return v;
  }

  // "( )" is an empty tuple, "(x)" just x, "(x,)" and "(x, y)" tuples.
  PyValue Sequence(int depth) {
    const char open = text_[pos_++];
    const char close = open == '(' ? ')' : ']';
    PyValue v;
    v.kind = open == '(' ? PyValue::Kind::kTuple : PyValue::Kind::kList;
    bool saw_comma = false;
    while (true) {
      if (Peek() == close) {
        ++pos_;
        break;
      }
      v.items.push_back(Value(depth + 1));
      const char c = Peek();
      if (c == ',') {
        saw_comma = true;
        ++pos_;
      } else if (c == close) {
        ++pos_;
        break;
      } else {
        Fail(std::string("expected ',' or '") + close + "'");
      }
    }
    if (open == '(' && v.items.size() == 1 && !saw_comma) {
      PyValue inner = std::move(v.items[0]);
      return inner;
    }
    return v;
  }

  PyValue Dict(int depth) {
    ++pos_;
    PyValue v;
    v.kind = PyValue::Kind::kDict;
    while (true) {
      if (Peek() == '}') {
        ++pos_;
        break;
      }
      PyValue key = Value(depth + 1);
      if (key.kind != PyValue::Kind::kStr) Fail("dictionary key must be a string");
      if (std::find(v.keys.begin(), v.keys.end(), key.str) != v.keys.end()) {
        Fail("duplicate key " + Quote(key.str, 40));
      }
      if (Peek() != ':') Fail("expected ':'");
      ++pos_;
      v.keys.push_back(std::move(key.str));
      v.items.push_back(Value(depth + 1));
      const char c = Peek();
      if (c == ',') {
        ++pos_;
      } else if (c == '}') {
        ++pos_;
        break;
      } else {
        Fail("expected ',' or '}'");
      }
    }
    return v;
  }

  std::string_view text_;
  bool allow_long_;
  const std::string& source_;
  size_t pos_ = 0;
};

// --- dtypes ---

struct DTypeInfo {
  DType dtype;
  size_t itemsize;
  bool big_endian;
};

constexpr char kSupported[] = "supported: f4 f8 i4 i8 u1 b1 U<n> S<n>";

DTypeInfo ParseDescr(const std::string& descr, const std::string& source) {
  auto fail = [&](const std::string& why) -> DTypeInfo { throw InputError(source, "descr", why); };
  size_t i = 0;
  char order = '=';
  if (!descr.empty() && std::strchr("<>|=", descr[0]) != nullptr) order = descr[i++];
  if (i >= descr.size())
    return fail(std::string("an empty dtype is not supported (") + kSupported + ")");
  const char kind = descr[i++];
  const std::string digits = descr.substr(i);
  if (kind == 'O') {
    return fail("object arrays ('" + descr +
                "') are not supported: reading them needs unpickling, which dsag never does");
  }
  if (kind == 'V') {
    return fail("structured/void dtype " + Quote(descr) + " is not supported (" + kSupported + ")");
  }
  uint64_t n = 0;
  if (digits.empty() ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
      digits.size() > 12) {
    if (kind == '?' && digits.empty()) return {DType::kBool, 1, false};
    return fail("dtype " + Quote(descr) + " is not supported (" + kSupported + ")");
  }
  n = std::stoull(digits);
  const bool big = order == '>';
  if (kind == 'f' && n == 4) return {DType::kFloat32, 4, big};
  if (kind == 'f' && n == 8) return {DType::kFloat64, 8, big};
  if (kind == 'i' && n == 4) return {DType::kInt32, 4, big};
  if (kind == 'i' && n == 8) return {DType::kInt64, 8, big};
  if (kind == 'u' && n == 1) return {DType::kUInt8, 1, false};
  if (kind == 'b' && n == 1) return {DType::kBool, 1, false};
  if (kind == 'U' || kind == 'S' || kind == 'a') {
    if (n == 0) return fail("zero-length string dtype " + Quote(descr) + " is not supported");
    if (kind == 'U') return {DType::kUnicode, static_cast<size_t>(n) * 4, big};
    return {DType::kBytes, static_cast<size_t>(n), false};
  }
  return fail("dtype " + Quote(descr) + " is not supported (" + kSupported + ")");
}

std::string DescrOf(DType dtype, size_t itemsize) {
  switch (dtype) {
    case DType::kFloat32:
      return "<f4";
    case DType::kFloat64:
      return "<f8";
    case DType::kInt32:
      return "<i4";
    case DType::kInt64:
      return "<i8";
    case DType::kUInt8:
      return "|u1";
    case DType::kBool:
      return "|b1";
    case DType::kUnicode:
      return "<U" + std::to_string(itemsize / 4);
    case DType::kBytes:
      return "|S" + std::to_string(itemsize);
  }
  throw std::invalid_argument("unknown DType");
}

// Element count of a shape; false on a negative dimension or overflow.
bool ShapeProduct(const std::vector<int64_t>& shape, uint64_t* count) {
  if (std::any_of(shape.begin(), shape.end(), [](int64_t d) { return d < 0; })) return false;
  if (std::any_of(shape.begin(), shape.end(), [](int64_t d) { return d == 0; })) {
    *count = 0;
    return true;
  }
  uint64_t n = 1;
  for (int64_t d : shape) {
    if (__builtin_mul_overflow(n, static_cast<uint64_t>(d), &n)) return false;
  }
  if (n > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) return false;
  *count = n;
  return true;
}

// The raw header dict: NumPy's keys and value types checked, descr unresolved.
struct RawHeader {
  int major_version = 1;
  PyValue descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
  size_t data_offset = 0;
};

RawHeader ParseRawHeader(const uint8_t* bytes, size_t size, const std::string& source) {
  if (size < kMagicLen + 2 || std::memcmp(bytes, kMagic, kMagicLen) != 0) {
    const size_t n = std::min<size_t>(size, kMagicLen);
    throw InputError(source, "magic",
                     "expected \\x93NUMPY, found " +
                         Quote(std::string_view(reinterpret_cast<const char*>(bytes), n)) +
                         (size < kMagicLen + 2 ? " (file too short)" : ""));
  }
  RawHeader raw;
  const int major = bytes[6], minor = bytes[7];
  if ((major != 1 && major != 2 && major != 3) || minor != 0) {
    throw InputError(
        source, "version",
        "expected 1.0, 2.0 or 3.0, found " + std::to_string(major) + "." + std::to_string(minor));
  }
  raw.major_version = major;
  const size_t len_bytes = major == 1 ? 2 : 4;
  if (size < kMagicLen + 2 + len_bytes) {
    throw InputError(source, "header_len", "file ends inside the header length");
  }
  const uint8_t* p = bytes + kMagicLen + 2;
  const uint64_t header_len = major == 1 ? uint64_t{p[0]} | (uint64_t{p[1]} << 8)
                                         : uint64_t{p[0]} | (uint64_t{p[1]} << 8) |
                                               (uint64_t{p[2]} << 16) | (uint64_t{p[3]} << 24);
  const size_t header_start = kMagicLen + 2 + len_bytes;
  if (header_len > size - header_start) {
    throw InputError(source, "header_len",
                     "header declares " + std::to_string(header_len) + " bytes, only " +
                         std::to_string(size - header_start) + " follow");
  }
  const std::string_view text(reinterpret_cast<const char*>(bytes + header_start),
                              static_cast<size_t>(header_len));
  raw.data_offset = header_start + static_cast<size_t>(header_len);
  const PyValue dict = LiteralParser(text, major <= 2, source).Parse();
  if (dict.kind != PyValue::Kind::kDict) {
    throw InputError(source, "header", "expected a dictionary, found " + Describe(dict));
  }
  static const std::set<std::string> kExpected = {"descr", "fortran_order", "shape"};
  const std::set<std::string> keys(dict.keys.begin(), dict.keys.end());
  if (keys != kExpected) {
    std::string found;
    for (const std::string& k : dict.keys) found += (found.empty() ? "" : ", ") + Quote(k, 40);
    throw InputError(
        source, "header",
        "expected exactly the keys 'descr', 'fortran_order', 'shape', found [" + found + "]");
  }
  for (size_t i = 0; i < dict.keys.size(); ++i) {
    const std::string& key = dict.keys[i];
    const PyValue& value = dict.items[i];
    if (key == "descr") {
      raw.descr = value;
    } else if (key == "fortran_order") {
      if (value.kind != PyValue::Kind::kBool) {
        throw InputError(source, "fortran_order",
                         "expected True or False, found " + Describe(value));
      }
      raw.fortran_order = value.boolean;
    } else {
      if (value.kind != PyValue::Kind::kTuple ||
          !std::all_of(value.items.begin(), value.items.end(),
                       [](const PyValue& d) { return d.kind == PyValue::Kind::kInt; })) {
        throw InputError(source, "shape", "expected a tuple of integers, found " + Describe(value));
      }
      for (const PyValue& d : value.items) {
        if (d.integer < 0) {
          throw InputError(source, "shape", "negative dimension in " + Describe(value));
        }
        raw.shape.push_back(d.integer);
      }
    }
  }
  return raw;
}

bool IsObjectDescr(const PyValue& descr) {
  if (descr.kind != PyValue::Kind::kStr) return false;
  const std::string& s = descr.str;
  const size_t i = !s.empty() && std::strchr("<>|=", s[0]) != nullptr ? 1 : 0;
  return i < s.size() && s[i] == 'O';
}

NpyHeader ResolveHeader(const RawHeader& raw, size_t size, const std::string& source) {
  NpyHeader header;
  header.major_version = raw.major_version;
  header.fortran_order = raw.fortran_order;
  header.shape = raw.shape;
  header.data_offset = raw.data_offset;
  if (raw.descr.kind == PyValue::Kind::kList) {
    throw InputError(source, "descr",
                     "structured dtypes are not supported, found " + Describe(raw.descr));
  }
  if (raw.descr.kind != PyValue::Kind::kStr) {
    throw InputError(source, "descr", "expected a dtype string, found " + Describe(raw.descr));
  }
  const DTypeInfo info = ParseDescr(raw.descr.str, source);
  header.dtype = info.dtype;
  header.itemsize = info.itemsize;
  header.big_endian = info.big_endian;
  uint64_t count = 0;
  if (!ShapeProduct(raw.shape, &count)) {
    throw InputError(source, "shape",
                     "element count of " + ShapeRepr(raw.shape) + " overflows 64 bits");
  }
  uint64_t needed = 0;
  const uint64_t available = size - raw.data_offset;
  if (__builtin_mul_overflow(count, static_cast<uint64_t>(info.itemsize), &needed) ||
      needed > available) {
    throw InputError(source, "data",
                     "shape " + ShapeRepr(raw.shape) + " of " + raw.descr.str + " needs " +
                         (needed >= count ? std::to_string(count) + " x " +
                                                std::to_string(info.itemsize) + " bytes"
                                          : std::string("more than 2^64 bytes")) +
                         ", only " + std::to_string(available) + " follow the header");
  }
  return header;
}

void ByteSwap(std::vector<uint8_t>* data, size_t width) {
  if (width <= 1) return;
  for (size_t i = 0; i + width <= data->size(); i += width)
    std::reverse(data->begin() + i, data->begin() + i + width);
}

void CheckConsistent(const NpyArray& a) {
  uint64_t count = 0;
  if (!ShapeProduct(a.shape, &count)) throw std::invalid_argument("NpyArray: invalid shape");
  if (a.itemsize == 0) throw std::invalid_argument("NpyArray: itemsize is 0");
  const size_t fixed = FixedItemsize(a.dtype);
  if (fixed != 0 && a.itemsize != fixed) {
    throw std::invalid_argument("NpyArray: itemsize " + std::to_string(a.itemsize) +
                                " does not match the dtype (" + std::to_string(fixed) + ")");
  }
  if (a.dtype == DType::kUnicode && a.itemsize % 4 != 0) {
    throw std::invalid_argument("NpyArray: unicode itemsize must be a multiple of 4");
  }
  if (count > std::numeric_limits<size_t>::max() / a.itemsize ||
      a.data.size() != count * a.itemsize) {
    throw std::invalid_argument("NpyArray: data holds " + std::to_string(a.data.size()) +
                                " bytes, shape " + ShapeRepr(a.shape) + " needs " +
                                std::to_string(count) + " x " + std::to_string(a.itemsize));
  }
}

// Calls fn(c_index, file_index) for every element in C order; file_index is
// where that element sits in the array's own (C or Fortran) layout.
template <typename Fn>
void ForEachInCOrder(const std::vector<int64_t>& shape, bool fortran, size_t count, Fn fn) {
  if (!fortran || shape.size() <= 1) {
    for (size_t i = 0; i < count; ++i) fn(i, i);
    return;
  }
  if (count == 0) return;
  const size_t nd = shape.size();
  std::vector<size_t> stride(nd);
  stride[0] = 1;
  for (size_t k = 1; k < nd; ++k) stride[k] = stride[k - 1] * static_cast<size_t>(shape[k - 1]);
  std::vector<int64_t> idx(nd, 0);
  size_t offset = 0;
  for (size_t c = 0; c < count; ++c) {
    fn(c, offset);
    for (size_t k = nd; k-- > 0;) {
      if (++idx[k] < shape[k]) {
        offset += stride[k];
        break;
      }
      offset -= stride[k] * static_cast<size_t>(shape[k] - 1);
      idx[k] = 0;
    }
  }
}

template <typename T>
T Load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <typename Out, typename In>
Out CastElement(In v, size_t index) {
  if constexpr (std::is_same_v<Out, int64_t> && std::is_floating_point_v<In>) {
    // 2^63 is exactly representable; anything at or above it does not fit.
    if (!std::isfinite(v) || v != std::trunc(v) || v < -9223372036854775808.0 ||
        v >= 9223372036854775808.0) {
      throw InputError(kArraySource, "values",
                       "element " + std::to_string(index) + " = " + std::to_string(v) +
                           " is not an integer that fits int64");
    }
  }
  return static_cast<Out>(v);
}

template <typename Out, typename In>
void ConvertFrom(const NpyArray& a, size_t count, std::vector<Out>* out) {
  const uint8_t* data = a.data.data();
  ForEachInCOrder(a.shape, a.fortran_order, count, [&](size_t c, size_t f) {
    (*out)[c] = CastElement<Out>(Load<In>(data + f * sizeof(In)), c);
  });
}

template <typename Out>
std::vector<Out> ConvertNumeric(const NpyArray& a) {
  CheckConsistent(a);
  const size_t count = static_cast<size_t>(a.size());
  std::vector<Out> out(count);
  switch (a.dtype) {
    case DType::kFloat32:
      ConvertFrom<Out, float>(a, count, &out);
      break;
    case DType::kFloat64:
      ConvertFrom<Out, double>(a, count, &out);
      break;
    case DType::kInt32:
      ConvertFrom<Out, int32_t>(a, count, &out);
      break;
    case DType::kInt64:
      ConvertFrom<Out, int64_t>(a, count, &out);
      break;
    case DType::kUInt8:
      ConvertFrom<Out, uint8_t>(a, count, &out);
      break;
    case DType::kBool: {
      const uint8_t* data = a.data.data();
      ForEachInCOrder(a.shape, a.fortran_order, count,
                      [&](size_t c, size_t f) { out[c] = data[f] != 0 ? Out(1) : Out(0); });
      break;
    }
    case DType::kUnicode:
    case DType::kBytes:
      throw InputError(
          kArraySource, "dtype",
          "expected a numeric array, found a string array (" + DescrOf(a.dtype, a.itemsize) + ")");
  }
  return out;
}

void AppendUtf8(uint32_t cp, std::string* out) {
  if (cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) cp = 0xfffd;  // Not encodable.
  if (cp < 0x80) {
    *out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    *out += static_cast<char>(0xc0 | (cp >> 6));
    *out += static_cast<char>(0x80 | (cp & 0x3f));
  } else if (cp < 0x10000) {
    *out += static_cast<char>(0xe0 | (cp >> 12));
    *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
    *out += static_cast<char>(0x80 | (cp & 0x3f));
  } else {
    *out += static_cast<char>(0xf0 | (cp >> 18));
    *out += static_cast<char>(0x80 | ((cp >> 12) & 0x3f));
    *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
    *out += static_cast<char>(0x80 | (cp & 0x3f));
  }
}

// Strict UTF-8 decoding for FromStrings; throws std::invalid_argument.
std::vector<uint32_t> DecodeUtf8(const std::string& s) {
  std::vector<uint32_t> out;
  size_t i = 0;
  while (i < s.size()) {
    const uint8_t c = static_cast<uint8_t>(s[i]);
    size_t len = c < 0x80           ? 1
                 : (c >> 5) == 0x6  ? 2
                 : (c >> 4) == 0xe  ? 3
                 : (c >> 3) == 0x1e ? 4
                                    : 0;
    if (len == 0 || i + len > s.size()) throw std::invalid_argument("FromStrings: invalid UTF-8");
    uint32_t cp = len == 1 ? c : c & (0x7f >> len);
    for (size_t k = 1; k < len; ++k) {
      const uint8_t cc = static_cast<uint8_t>(s[i + k]);
      if ((cc & 0xc0) != 0x80) throw std::invalid_argument("FromStrings: invalid UTF-8");
      cp = (cp << 6) | (cc & 0x3f);
    }
    static constexpr uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMin[len] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) {
      throw std::invalid_argument("FromStrings: invalid UTF-8");
    }
    out.push_back(cp);
    i += len;
  }
  return out;
}

template <typename T>
NpyArray FromValues(DType dtype, std::vector<int64_t> shape, const std::vector<T>& values) {
  uint64_t count = 0;
  if (!ShapeProduct(shape, &count)) throw std::invalid_argument("NpyArray: invalid shape");
  if (count != values.size()) {
    throw std::invalid_argument("NpyArray: shape " + ShapeRepr(shape) + " holds " +
                                std::to_string(count) + " elements, got " +
                                std::to_string(values.size()));
  }
  NpyArray a;
  a.dtype = dtype;
  a.itemsize = sizeof(T);
  a.shape = std::move(shape);
  a.data.resize(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}

std::string StripNpy(const std::string& name) {
  constexpr char kSuffix[] = ".npy";
  if (name.size() >= 4 && name.compare(name.size() - 4, 4, kSuffix) == 0) {
    return name.substr(0, name.size() - 4);
  }
  return name;
}

bool IsDirectoryEntry(const ZipEntry& e) { return !e.name.empty() && e.name.back() == '/'; }

std::string MemberSource(const std::string& source, const ZipEntry& e) {
  return source + "[" + e.name + "]";
}

}  // namespace

std::string ShapeRepr(const std::vector<int64_t>& shape) {
  std::string out = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) out += ", ";
    out += shape[i] < 0 ? std::string("N") : std::to_string(shape[i]);
  }
  if (shape.size() == 1) out += ",";
  return out + ")";
}

// --- NpyArray ---

int64_t NpyArray::size() const {
  uint64_t count = 0;
  if (!ShapeProduct(shape, &count)) throw std::invalid_argument("NpyArray: invalid shape");
  return static_cast<int64_t>(count);
}

std::vector<double> NpyArray::ToDouble() const { return ConvertNumeric<double>(*this); }
std::vector<float> NpyArray::ToFloat() const { return ConvertNumeric<float>(*this); }
std::vector<int64_t> NpyArray::ToInt64() const { return ConvertNumeric<int64_t>(*this); }

std::vector<std::string> NpyArray::ToStrings() const {
  CheckConsistent(*this);
  if (dtype != DType::kUnicode && dtype != DType::kBytes) {
    throw InputError(kArraySource, "dtype",
                     "expected a string array (<U or |S), found " + DescrOf(dtype, itemsize));
  }
  const size_t count = static_cast<size_t>(size());
  std::vector<std::string> out(count);
  ForEachInCOrder(shape, fortran_order, count, [&](size_t c, size_t f) {
    const uint8_t* p = data.data() + f * itemsize;
    std::string& s = out[c];
    if (dtype == DType::kBytes) {
      size_t n = itemsize;
      while (n > 0 && p[n - 1] == 0) --n;
      s.assign(reinterpret_cast<const char*>(p), n);
    } else {
      size_t n = itemsize / 4;
      while (n > 0 && Load<uint32_t>(p + 4 * (n - 1)) == 0) --n;
      for (size_t k = 0; k < n; ++k) AppendUtf8(Load<uint32_t>(p + 4 * k), &s);
    }
  });
  return out;
}

NpyArray NpyArray::FromDouble(std::vector<int64_t> shape, const std::vector<double>& values) {
  return FromValues(DType::kFloat64, std::move(shape), values);
}
NpyArray NpyArray::FromFloat(std::vector<int64_t> shape, const std::vector<float>& values) {
  return FromValues(DType::kFloat32, std::move(shape), values);
}
NpyArray NpyArray::FromInt64(std::vector<int64_t> shape, const std::vector<int64_t>& values) {
  return FromValues(DType::kInt64, std::move(shape), values);
}
NpyArray NpyArray::FromInt32(std::vector<int64_t> shape, const std::vector<int32_t>& values) {
  return FromValues(DType::kInt32, std::move(shape), values);
}
NpyArray NpyArray::FromUInt8(std::vector<int64_t> shape, const std::vector<uint8_t>& values) {
  return FromValues(DType::kUInt8, std::move(shape), values);
}

NpyArray NpyArray::FromStrings(std::vector<int64_t> shape, const std::vector<std::string>& values) {
  uint64_t count = 0;
  if (!ShapeProduct(shape, &count) || count != values.size()) {
    throw std::invalid_argument("NpyArray: shape " + ShapeRepr(shape) + " does not hold " +
                                std::to_string(values.size()) + " strings");
  }
  std::vector<std::vector<uint32_t>> decoded;
  decoded.reserve(values.size());
  size_t chars = 1;  // NumPy's narrowest string dtype is <U1.
  for (const std::string& s : values) {
    decoded.push_back(DecodeUtf8(s));
    chars = std::max(chars, decoded.back().size());
  }
  NpyArray a;
  a.dtype = DType::kUnicode;
  a.itemsize = 4 * chars;
  a.shape = std::move(shape);
  a.data.assign(values.size() * a.itemsize, 0);
  for (size_t i = 0; i < decoded.size(); ++i) {
    if (!decoded[i].empty()) {
      std::memcpy(a.data.data() + i * a.itemsize, decoded[i].data(), 4 * decoded[i].size());
    }
  }
  return a;
}

// --- .npy ---

NpyHeader ParseNpyHeader(const uint8_t* bytes, size_t size, const std::string& source) {
  return ResolveHeader(ParseRawHeader(bytes, size, source), size, source);
}

NpyArray ParseNpy(const uint8_t* bytes, size_t size, const std::string& source) {
  const NpyHeader header = ParseNpyHeader(bytes, size, source);
  NpyArray a;
  a.dtype = header.dtype;
  a.itemsize = header.itemsize;
  a.shape = header.shape;
  a.fortran_order = header.fortran_order;
  // ParseNpyHeader checked that these bytes exist.
  const size_t n = static_cast<size_t>(a.size()) * a.itemsize;
  a.data.assign(bytes + header.data_offset, bytes + header.data_offset + n);
  if (header.big_endian) ByteSwap(&a.data, a.dtype == DType::kUnicode ? 4 : a.itemsize);
  return a;
}

namespace {

// ParseNpy that takes over `bytes` as the array's storage (the header is
// shifted out in place), saving an allocation and a copy of the data.
NpyArray ParseNpyInPlace(std::vector<uint8_t>* bytes, const std::string& source) {
  const NpyHeader header = ParseNpyHeader(bytes->data(), bytes->size(), source);
  NpyArray a;
  a.dtype = header.dtype;
  a.itemsize = header.itemsize;
  a.shape = header.shape;
  a.fortran_order = header.fortran_order;
  const size_t n = static_cast<size_t>(a.size()) * a.itemsize;
  bytes->erase(bytes->begin(), bytes->begin() + static_cast<std::ptrdiff_t>(header.data_offset));
  bytes->resize(n);
  a.data = std::move(*bytes);
  bytes->clear();
  if (header.big_endian) ByteSwap(&a.data, a.dtype == DType::kUnicode ? 4 : a.itemsize);
  return a;
}

}  // namespace

NpyArray ReadNpy(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool regular = fs::is_regular_file(path, ec);
  const uintmax_t file_size = regular ? fs::file_size(path, ec) : 0;
  if (!regular || ec) {
    std::vector<uint8_t> bytes = ReadFileBytes(path);
    return ParseNpyInPlace(&bytes, path);
  }
  // Read the header first, then the elements straight into the array: one
  // copy of the data instead of two.
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
  struct Closer {
    FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  const size_t size = static_cast<size_t>(file_size);
  std::vector<uint8_t> prefix(std::min<size_t>(size, 4096));
  prefix.resize(std::fread(prefix.data(), 1, prefix.size(), f));
  if (prefix.size() >= kMagicLen + 4 && std::memcmp(prefix.data(), kMagic, kMagicLen) == 0) {
    // Version 2 and 3 headers may be longer than the first read.
    const size_t len_bytes = prefix[6] == 1 ? 2 : 4;
    uint64_t header_len = 0;
    for (size_t k = 0; k < len_bytes && kMagicLen + 2 + k < prefix.size(); ++k) {
      header_len |= uint64_t{prefix[kMagicLen + 2 + k]} << (8 * k);
    }
    const uint64_t want = std::min<uint64_t>(size, kMagicLen + 2 + len_bytes + header_len);
    if (want > prefix.size()) {
      const size_t had = prefix.size();
      prefix.resize(static_cast<size_t>(want));
      prefix.resize(had + std::fread(prefix.data() + had, 1, prefix.size() - had, f));
    }
  }
  const RawHeader raw = ParseRawHeader(prefix.data(), prefix.size(), path);
  const NpyHeader header = ResolveHeader(raw, size, path);
  NpyArray a;
  a.dtype = header.dtype;
  a.itemsize = header.itemsize;
  a.shape = header.shape;
  a.fortran_order = header.fortran_order;
  a.data.resize(static_cast<size_t>(a.size()) * a.itemsize);
  const size_t in_prefix = std::min(prefix.size() - header.data_offset, a.data.size());
  if (in_prefix > 0) std::memcpy(a.data.data(), prefix.data() + header.data_offset, in_prefix);
  const size_t rest = a.data.size() - in_prefix;
  if (rest > 0 && std::fread(a.data.data() + in_prefix, 1, rest, f) != rest) {
    throw InputError(path, "data", "file ended early (shorter than its size when opened)");
  }
  if (header.big_endian) ByteSwap(&a.data, a.dtype == DType::kUnicode ? 4 : a.itemsize);
  return a;
}

std::vector<uint8_t> SerializeNpy(const NpyArray& array) {
  CheckConsistent(array);
  std::string dict = "{'descr': '" + DescrOf(array.dtype, array.itemsize) +
                     "', 'fortran_order': " + (array.fortran_order ? "True" : "False") +
                     ", 'shape': " + ShapeRepr(array.shape) + ", }";
  // Same spare room as NumPy, so our files match its bytes.
  if (!array.shape.empty()) {
    const int64_t growth = array.fortran_order ? array.shape.back() : array.shape.front();
    const size_t digits = std::to_string(growth).size();
    if (digits < kGrowthAxisMaxDigits) dict.append(kGrowthAxisMaxDigits - digits, ' ');
  }
  const size_t hlen = dict.size() + 1;  // With the final '\n'.
  int major = 1;
  size_t len_bytes = 2;
  size_t pad = kArrayAlign - (kMagicLen + 2 + len_bytes + hlen) % kArrayAlign;
  if (hlen + pad > 0xffff) {
    major = 2;
    len_bytes = 4;
    pad = kArrayAlign - (kMagicLen + 2 + len_bytes + hlen) % kArrayAlign;
  }
  const uint64_t header_len = hlen + pad;
  std::string prefix(kMagic, kMagicLen);
  prefix += static_cast<char>(major);
  prefix += '\0';
  for (size_t k = 0; k < len_bytes; ++k) prefix += static_cast<char>(header_len >> (8 * k));
  prefix += dict;
  prefix.append(pad, ' ');
  prefix += '\n';
  std::vector<uint8_t> out(prefix.size() + array.data.size());
  std::memcpy(out.data(), prefix.data(), prefix.size());
  if (!array.data.empty()) {
    std::memcpy(out.data() + prefix.size(), array.data.data(), array.data.size());
  }
  return out;
}

void WriteNpy(const std::string& path, const NpyArray& array) {
  const std::vector<uint8_t> bytes = SerializeNpy(array);
  WriteFileAtomic(path, bytes.data(), bytes.size());
}

// --- .npz ---

std::string NpzReadOptions::Check() const {
  if (max_member_bytes == 0 || max_member_bytes > kZipMaxMemberBytes) {
    return "max_member_bytes must be in [1, " + std::to_string(kZipMaxMemberBytes) + "], got " +
           std::to_string(max_member_bytes);
  }
  return "";
}

NpzArchive ParseNpz(const uint8_t* bytes, size_t size, const std::string& source,
                    const NpzReadOptions& options) {
  const std::string reason = options.Check();
  if (!reason.empty()) throw std::invalid_argument("NpzReadOptions: " + reason);
  ZipReadOptions zip_options;
  zip_options.max_member_bytes = options.max_member_bytes;
  const ZipReader zip(bytes, size, source, zip_options);
  NpzArchive archive;
  std::vector<uint8_t> scratch;
  for (const ZipEntry& entry : zip.entries()) {
    if (IsDirectoryEntry(entry)) continue;
    const std::string key = StripNpy(entry.name);
    if (archive.count(key) != 0) {
      throw InputError(source, "member " + entry.name, "duplicate key '" + key + "'");
    }
    const ByteView view = zip.Extract(entry, &scratch);
    const std::string member_source = MemberSource(source, entry);
    if (options.skip_object_arrays &&
        IsObjectDescr(ParseRawHeader(view.data, view.size, member_source).descr)) {
      continue;
    }
    // An inflated member already sits in its own buffer: let the array keep it.
    archive.emplace(key, view.data == scratch.data()
                             ? ParseNpyInPlace(&scratch, member_source)
                             : ParseNpy(view.data, view.size, member_source));
  }
  return archive;
}

NpzArchive ParseNpz(const uint8_t* bytes, size_t size, const std::string& source) {
  return ParseNpz(bytes, size, source, NpzReadOptions());
}

NpzArchive ReadNpz(const std::string& path, const NpzReadOptions& options) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  return ParseNpz(bytes.data(), bytes.size(), path, options);
}

NpzArchive ReadNpz(const std::string& path) { return ReadNpz(path, NpzReadOptions()); }

std::vector<std::string> ListNpzKeys(const uint8_t* bytes, size_t size, const std::string& source) {
  const ZipReader zip(bytes, size, source);
  std::vector<std::string> keys;
  for (const ZipEntry& entry : zip.entries())
    if (!IsDirectoryEntry(entry)) keys.push_back(StripNpy(entry.name));
  return keys;
}

std::vector<std::string> ListNpzKeys(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  return ListNpzKeys(bytes.data(), bytes.size(), path);
}

namespace {

// The member `key` (with or without ".npy"); InputError listing the members
// when there is none.
const ZipEntry& FindNpzMember(const ZipReader& zip, const std::string& source, const std::string& key) {
  const ZipEntry* entry = zip.Find(key + ".npy");
  if (entry == nullptr) entry = zip.Find(key);
  if (entry == nullptr || IsDirectoryEntry(*entry)) {
    std::string keys;
    for (const ZipEntry& e : zip.entries()) keys += (keys.empty() ? "" : ", ") + StripNpy(e.name);
    if (keys.size() > 200) keys = keys.substr(0, 200) + "...";
    throw InputError(source, key, "no member '" + key + "' (the archive has: " + keys + ")");
  }
  return *entry;
}

}  // namespace

NpyArray ParseNpzMember(const uint8_t* bytes, size_t size, const std::string& source,
                        const std::string& key) {
  const ZipReader zip(bytes, size, source);
  const ZipEntry* entry = &FindNpzMember(zip, source, key);
  std::vector<uint8_t> scratch;
  const ByteView view = zip.Extract(*entry, &scratch);
  const std::string member_source = MemberSource(source, *entry);
  return view.data == scratch.data() ? ParseNpyInPlace(&scratch, member_source)
                                     : ParseNpy(view.data, view.size, member_source);
}

std::vector<uint8_t> ExtractNpzMember(const uint8_t* bytes, size_t size, const std::string& source,
                                      const std::string& key, std::string* member_source) {
  const ZipReader zip(bytes, size, source);
  const ZipEntry* entry = &FindNpzMember(zip, source, key);
  std::vector<uint8_t> scratch;
  const ByteView view = zip.Extract(*entry, &scratch);
  if (member_source) *member_source = MemberSource(source, *entry);
  if (view.data == scratch.data()) return scratch;
  return std::vector<uint8_t>(view.data, view.data + view.size);
}

NpyObjectHeader ParseNpyObjectHeader(const uint8_t* bytes, size_t size, const std::string& source) {
  const RawHeader raw = ParseRawHeader(bytes, size, source);
  if (!IsObjectDescr(raw.descr))
    throw InputError(source, "descr", "expected an object array ('|O'), found " + Describe(raw.descr));
  if (raw.fortran_order) throw InputError(source, "fortran_order", "object arrays are read in C order only");
  return NpyObjectHeader{raw.shape, raw.data_offset};
}

NpyArray ReadNpzMember(const std::string& path, const std::string& key) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  return ParseNpzMember(bytes.data(), bytes.size(), path, key);
}

std::vector<uint8_t> SerializeNpz(const NpzArchive& archive, const ZipWriteOptions& options) {
  std::vector<std::vector<uint8_t>> blobs;
  blobs.reserve(archive.size());
  std::vector<ZipMember> members;
  members.reserve(archive.size());
  for (const auto& [key, array] : archive) {
    blobs.push_back(SerializeNpy(array));
    members.push_back({key + ".npy", {blobs.back().data(), blobs.back().size()}});
  }
  return WriteZip(members, options);
}

std::vector<uint8_t> SerializeNpz(const NpzArchive& archive, bool compressed) {
  ZipWriteOptions options;
  options.deflate = compressed;
  return SerializeNpz(archive, options);
}

void WriteNpz(const std::string& path, const NpzArchive& archive, bool compressed) {
  const std::vector<uint8_t> bytes = SerializeNpz(archive, compressed);
  WriteFileAtomic(path, bytes.data(), bytes.size());
}

// --- files ---

std::vector<uint8_t> ReadFileBytes(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path, "", "cannot read: is a directory");
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
  // The size is only a hint (pipes have none, files may grow): one spare byte
  // tells end of file from a longer file without another pass.
  uintmax_t expected = 0;
  const bool sized = fs::is_regular_file(path, ec) && (expected = fs::file_size(path, ec), !ec);
  std::vector<uint8_t> bytes(sized ? static_cast<size_t>(expected) + 1 : size_t{1} << 16);
  size_t used = 0;
  while (true) {
    used += std::fread(bytes.data() + used, 1, bytes.size() - used, f);
    if (used < bytes.size()) break;
    bytes.resize(bytes.size() * 2);
  }
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) throw InputError(path, "", std::string("read failed: ") + std::strerror(err));
  bytes.resize(used);
  return bytes;
}

size_t FixedItemsize(DType dtype) {
  switch (dtype) {
    case DType::kFloat32:
    case DType::kInt32:
      return 4;
    case DType::kFloat64:
    case DType::kInt64:
      return 8;
    case DType::kUInt8:
    case DType::kBool:
      return 1;
    case DType::kUnicode:
    case DType::kBytes:
      return 0;
  }
  return 0;
}

}  // namespace dsag::formats
