#include "formats/pickle_writer.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <stdexcept>
#include <utility>

namespace dsag::formats {
namespace {

// Opcodes of pickle protocols 2-4 that the writer emits (Lib/pickle.py).
constexpr uint8_t kMark = '(';
constexpr uint8_t kStop = '.';
constexpr uint8_t kBinInt = 'J';
constexpr uint8_t kBinInt1 = 'K';
constexpr uint8_t kBinInt2 = 'M';
constexpr uint8_t kNone = 'N';
constexpr uint8_t kReduce = 'R';
constexpr uint8_t kBinUnicode = 'X';
constexpr uint8_t kAppend = 'a';
constexpr uint8_t kBuild = 'b';
constexpr uint8_t kGlobal = 'c';
constexpr uint8_t kAppends = 'e';
constexpr uint8_t kBinGet = 'h';
constexpr uint8_t kLongBinGet = 'j';
constexpr uint8_t kEmptyList = ']';
constexpr uint8_t kBinPut = 'q';
constexpr uint8_t kLongBinPut = 'r';
constexpr uint8_t kSetItem = 's';
constexpr uint8_t kTuple = 't';
constexpr uint8_t kSetItems = 'u';
constexpr uint8_t kEmptyDict = '}';
constexpr uint8_t kEmptyTuple = ')';
constexpr uint8_t kBinFloat = 'G';
constexpr uint8_t kProto = 0x80;
constexpr uint8_t kNewObj = 0x81;
constexpr uint8_t kTuple1 = 0x85;
constexpr uint8_t kTuple2 = 0x86;
constexpr uint8_t kTuple3 = 0x87;
constexpr uint8_t kNewTrue = 0x88;
constexpr uint8_t kNewFalse = 0x89;
constexpr uint8_t kLong1 = 0x8a;
constexpr uint8_t kShortBinUnicode = 0x8c;
constexpr uint8_t kBinUnicode8 = 0x8d;
constexpr uint8_t kStackGlobal = 0x93;
constexpr uint8_t kMemoize = 0x94;
constexpr uint8_t kFrame = 0x95;
constexpr uint8_t kShortBinBytes = 'C';
constexpr uint8_t kBinBytes = 'B';

// pickle.py's _BATCHSIZE and _Framer constants.
constexpr size_t kBatchSize = 1000;
constexpr size_t kFrameSizeMin = 4;
constexpr size_t kFrameSizeTarget = 64 * 1024;
// joblib's NUMPY_ARRAY_ALIGNMENT_BYTES.
constexpr int kArrayAlignment = 16;

bool Hashable(const PickleValue& v) {
  switch (v.kind()) {
    case PickleValue::Kind::kNone:
    case PickleValue::Kind::kBool:
    case PickleValue::Kind::kInt:
    case PickleValue::Kind::kFloat:
    case PickleValue::Kind::kString:
      return true;
    case PickleValue::Kind::kTuple:
      for (const PickleValue& e : v.elements())
        if (!Hashable(e)) return false;
      return true;
    default:
      return false;
  }
}

bool IsNumber(const PickleValue& v) {
  return v.kind() == PickleValue::Kind::kBool || v.kind() == PickleValue::Kind::kInt ||
         v.kind() == PickleValue::Kind::kFloat;
}

double NumberOf(const PickleValue& v) {
  if (v.kind() == PickleValue::Kind::kBool) return v.bool_value() ? 1.0 : 0.0;
  if (v.kind() == PickleValue::Kind::kInt) return static_cast<double>(v.int_value());
  return v.float_value();
}

// Python's == on hashable keys (1, 1.0 and True are the same key).
bool SameKey(const PickleValue& a, const PickleValue& b) {
  if (IsNumber(a) && IsNumber(b)) {
    if (a.kind() != PickleValue::Kind::kFloat && b.kind() != PickleValue::Kind::kFloat)
      return (a.kind() == PickleValue::Kind::kBool ? a.bool_value() : a.int_value()) ==
             (b.kind() == PickleValue::Kind::kBool ? b.bool_value() : b.int_value());
    return NumberOf(a) == NumberOf(b);
  }
  if (a.kind() != b.kind()) return false;
  if (a.kind() == PickleValue::Kind::kNone) return true;
  if (a.kind() == PickleValue::Kind::kString) return a.string_value() == b.string_value();
  if (a.kind() == PickleValue::Kind::kTuple) {
    if (a.elements().size() != b.elements().size()) return false;
    for (size_t i = 0; i < a.elements().size(); ++i)
      if (!SameKey(a.elements()[i], b.elements()[i])) return false;
    return true;
  }
  return false;
}

// NumPy's dtype.__reduce__: ('<kind><size>', False, True) and the state tuple
// (3, byteorder, None, None, None, elsize, alignment, flags).
struct DtypeInfo {
  std::string descr;  // e.g. "f4", "U12".
  std::string byteorder;
  int64_t elsize, alignment, flags;
};

DtypeInfo DescribeDtype(const NpyArray& a) {
  switch (a.dtype) {
    case DType::kFloat32:
      return {"f4", "<", -1, -1, 0};
    case DType::kFloat64:
      return {"f8", "<", -1, -1, 0};
    case DType::kInt32:
      return {"i4", "<", -1, -1, 0};
    case DType::kInt64:
      return {"i8", "<", -1, -1, 0};
    case DType::kUInt8:
      return {"u1", "|", -1, -1, 0};
    case DType::kBool:
      return {"b1", "|", -1, -1, 0};
    case DType::kUnicode:
      // Flexible dtypes report their size; unicode needs zero-initialised
      // buffers (NPY_NEEDS_INIT = 8) and 4-byte alignment.
      return {"U" + std::to_string(a.itemsize / 4), "<", static_cast<int64_t>(a.itemsize), 4, 8};
    case DType::kBytes:
      return {"S" + std::to_string(a.itemsize), "|", static_cast<int64_t>(a.itemsize), 1, 0};
  }
  throw std::logic_error("pickle writer: unknown dtype");
}

size_t ExpectedItemsize(const NpyArray& a) {
  if (a.dtype == DType::kUnicode) return a.itemsize % 4 == 0 ? a.itemsize : 0;
  if (a.dtype == DType::kBytes) return a.itemsize;
  return FixedItemsize(a.dtype);
}

// Bytes of every array in `v` (plus padding room).
size_t ArrayBytes(const PickleValue& v) {
  size_t n = 0;
  if (v.kind() == PickleValue::Kind::kArray) return v.array().data.size() + 17;
  for (const PickleValue& e : v.elements()) n += ArrayBytes(e);
  return n;
}

class Pickler {
 public:
  explicit Pickler(const JoblibWriteOptions& options) : options_(options) {}

  std::vector<uint8_t> Dump(const PickleValue& value) {
    // Array bytes dominate big files: room for them up front saves the
    // copies of repeated growth.
    file_.reserve(ArrayBytes(value) + 4096);
    // PROTO goes straight to the file; framing starts after it.
    file_.push_back(kProto);
    file_.push_back(static_cast<uint8_t>(options_.protocol));
    framing_ = options_.protocol >= 4;
    Save(value);
    Write(kStop);
    if (framing_ && !frame_.empty()) CommitFrame(true);
    return std::move(file_);
  }

 private:
  // --- output, frames ---

  std::vector<uint8_t>& Sink() { return framing_ ? frame_ : file_; }
  void Write(uint8_t byte) { Sink().push_back(byte); }
  void Write(const void* bytes, size_t n) {
    const uint8_t* p = static_cast<const uint8_t*>(bytes);
    Sink().insert(Sink().end(), p, p + n);
  }
  void WriteLe(uint64_t value, int bytes) {
    for (int i = 0; i < bytes; ++i) Write(static_cast<uint8_t>(value >> (8 * i)));
  }
  void WriteFile(const uint8_t* p, size_t n) { file_.insert(file_.end(), p, p + n); }

  // _Framer.commit_frame: a frame is closed once it reaches the target size
  // (checked at the start of every save) or when forced; frames under 4
  // bytes go out without a FRAME header.
  void CommitFrame(bool force) {
    if (!framing_) return;
    if (frame_.size() < kFrameSizeTarget && !force) return;
    if (frame_.size() >= kFrameSizeMin) {
      file_.push_back(kFrame);
      for (int i = 0; i < 8; ++i) file_.push_back(static_cast<uint8_t>(frame_.size() >> (8 * i)));
    }
    file_.insert(file_.end(), frame_.begin(), frame_.end());
    frame_.clear();
  }

  // --- memo ---

  void Memoize() {
    const uint64_t index = memo_size_++;
    if (options_.protocol >= 4) {
      Write(kMemoize);
    } else if (index < 256) {
      Write(kBinPut);
      Write(static_cast<uint8_t>(index));
    } else {
      Write(kLongBinPut);
      WriteLe(index, 4);
    }
  }

  void Get(uint64_t index) {
    if (index < 256) {
      Write(kBinGet);
      Write(static_cast<uint8_t>(index));
    } else {
      Write(kLongBinGet);
      WriteLe(index, 4);
    }
  }

  // --- values ---

  void Save(const PickleValue& v) {
    CommitFrame(false);
    switch (v.kind()) {
      case PickleValue::Kind::kNone:
        Write(kNone);
        return;
      case PickleValue::Kind::kBool:
        Write(v.bool_value() ? kNewTrue : kNewFalse);
        return;
      case PickleValue::Kind::kInt:
        IntBody(v.int_value());
        return;
      case PickleValue::Kind::kFloat: {
        Write(kBinFloat);
        uint64_t bits;
        const double d = v.float_value();
        std::memcpy(&bits, &d, 8);
        for (int i = 7; i >= 0; --i) Write(static_cast<uint8_t>(bits >> (8 * i)));  // Big-endian.
        return;
      }
      case PickleValue::Kind::kString:
        StringBody(v.string_value());
        return;
      case PickleValue::Kind::kTuple:
        SaveTuple(v.elements(), [this](const PickleValue& e) { Save(e); });
        return;
      case PickleValue::Kind::kList:
        SaveList(v.elements());
        return;
      case PickleValue::Kind::kDict:
        SaveDict(v);
        return;
      case PickleValue::Kind::kArray:
        if (options_.plain_pickle)
          SavePlainArray(v.array());
        else
          SaveArray(v.array());
        return;
    }
  }

  // save() of an int or a str that is not a PickleValue: the frame check
  // every save() starts with, then the body.
  void SaveInt(int64_t x) {
    CommitFrame(false);
    IntBody(x);
  }
  void SaveStr(const std::string& s) {
    CommitFrame(false);
    StringBody(s);
  }

  // save_long.
  void IntBody(int64_t x) {
    if (x >= 0 && x <= 0xff) {
      Write(kBinInt1);
      Write(static_cast<uint8_t>(x));
    } else if (x >= 0 && x <= 0xffff) {
      Write(kBinInt2);
      WriteLe(static_cast<uint64_t>(x), 2);
    } else if (x >= -0x80000000LL && x <= 0x7fffffffLL) {
      Write(kBinInt);
      WriteLe(static_cast<uint32_t>(static_cast<int32_t>(x)), 4);
    } else {
      // pickle.encode_long: little-endian two's complement in the fewest
      // bytes that keep the sign.
      std::vector<uint8_t> bytes;
      const uint64_t u = static_cast<uint64_t>(x);
      for (int i = 0; i < 8; ++i) bytes.push_back(static_cast<uint8_t>(u >> (8 * i)));
      while (bytes.size() > 1) {
        const uint8_t last = bytes.back(), prev = bytes[bytes.size() - 2];
        if ((last == 0x00 && (prev & 0x80) == 0) || (last == 0xff && (prev & 0x80) != 0))
          bytes.pop_back();
        else
          break;
      }
      Write(kLong1);
      Write(static_cast<uint8_t>(bytes.size()));
      Write(bytes.data(), bytes.size());
    }
  }

  // save_str. Shared strings (the default) are looked up and registered by
  // value (see the header); a string CPython creates afresh each time, like
  // the descr NumPy's dtype.__reduce__ builds, is neither.
  void StringBody(const std::string& s, bool shared = true) {
    if (shared) {
      const auto it = string_memo_.find(s);
      if (it != string_memo_.end()) {
        Get(it->second);
        return;
      }
    }
    const uint64_t n = s.size();
    if (n <= 0xff && options_.protocol >= 4) {
      Write(kShortBinUnicode);
      Write(static_cast<uint8_t>(n));
      Write(s.data(), n);
    } else if (n > 0xffffffffULL) {
      if (options_.protocol < 4)
        throw std::invalid_argument("pickle writer: a string over 4 GiB needs protocol 4");
      WriteLarge(kBinUnicode8, 8, s);
    } else if (n >= kFrameSizeTarget) {
      WriteLarge(kBinUnicode, 4, s);
    } else {
      Write(kBinUnicode);
      WriteLe(n, 4);
      Write(s.data(), n);
    }
    if (shared) string_memo_.emplace(s, memo_size_);
    Memoize();
  }

  // _Framer.write_large_bytes: the open frame is closed and the payload goes
  // to the file outside any frame.
  void WriteLarge(uint8_t opcode, int length_bytes, const std::string& s) {
    if (framing_) CommitFrame(true);
    std::vector<uint8_t>& out = file_;
    out.push_back(opcode);
    for (int i = 0; i < length_bytes; ++i)
      out.push_back(static_cast<uint8_t>(static_cast<uint64_t>(s.size()) >> (8 * i)));
    out.insert(out.end(), s.begin(), s.end());
  }

  template <typename SaveElement>
  void SaveTuple(const std::vector<PickleValue>& elements, SaveElement save) {
    if (elements.empty()) {
      Write(kEmptyTuple);
      return;
    }
    const size_t n = elements.size();
    if (n <= 3) {
      for (const PickleValue& e : elements) save(e);
      Write(n == 1 ? kTuple1 : n == 2 ? kTuple2 : kTuple3);
    } else {
      Write(kMark);
      for (const PickleValue& e : elements) save(e);
      Write(kTuple);
    }
    Memoize();
  }

  void SaveList(const std::vector<PickleValue>& elements) {
    Write(kEmptyList);
    Memoize();
    for (size_t start = 0;; start += kBatchSize) {
      const size_t n = std::min(kBatchSize, elements.size() - start);
      if (n > 1) {
        Write(kMark);
        for (size_t i = 0; i < n; ++i) Save(elements[start + i]);
        Write(kAppends);
      } else if (n == 1) {
        Save(elements[start]);
        Write(kAppend);
      }
      if (n < kBatchSize) return;
    }
  }

  // save_dict + _batch_setitems over (key, value) pairs produced by `item`.
  template <typename SaveItem>
  void SaveDictItems(size_t count, SaveItem item) {
    Write(kEmptyDict);
    Memoize();
    for (size_t start = 0;; start += kBatchSize) {
      const size_t n = std::min(kBatchSize, count - start);
      if (n > 1) {
        Write(kMark);
        for (size_t i = 0; i < n; ++i) item(start + i);
        Write(kSetItems);
      } else if (n == 1) {
        item(start);
        Write(kSetItem);
      }
      if (n < kBatchSize) return;
    }
  }

  void SaveDict(const PickleValue& d) {
    SaveDictItems(d.dict_size(), [&](size_t i) {
      Save(d.dict_key(i));
      Save(d.dict_value(i));
    });
  }

  // save_global: protocol 4 saves module and name as strings and uses
  // STACK_GLOBAL; older protocols write GLOBAL "module\nname\n".
  void SaveGlobal(const std::string& module, const std::string& name) {
    CommitFrame(false);
    const std::string key = module + '\n' + name;
    const auto it = global_memo_.find(key);
    if (it != global_memo_.end()) {
      Get(it->second);
      return;
    }
    if (options_.protocol >= 4) {
      SaveStr(module);
      SaveStr(name);
      Write(kStackGlobal);
    } else {
      Write(kGlobal);
      Write(module.data(), module.size());
      Write('\n');
      Write(name.data(), name.size());
      Write('\n');
    }
    global_memo_.emplace(key, memo_size_);
    Memoize();
  }

  // A dtype object, reduced as NumPy does: numpy.dtype(descr, False, True)
  // then BUILD with the state tuple.
  void SaveDtype(const NpyArray& a) {
    CommitFrame(false);
    const DtypeInfo info = DescribeDtype(a);
    const std::string key = info.descr + info.byteorder;
    const auto it = dtype_memo_.find(key);
    if (it != dtype_memo_.end()) {
      Get(it->second);
      return;
    }
    SaveGlobal("numpy", "dtype");
    CommitFrame(false);  // save(args)
    CommitFrame(false);
    StringBody(info.descr, /*shared=*/false);
    CommitFrame(false);
    Write(kNewFalse);
    CommitFrame(false);
    Write(kNewTrue);
    Write(kTuple3);
    Memoize();
    Write(kReduce);
    dtype_memo_.emplace(key, memo_size_);
    Memoize();
    CommitFrame(false);  // save(state)
    Write(kMark);
    SaveInt(3);
    SaveStr(info.byteorder);
    for (int i = 0; i < 3; ++i) {
      CommitFrame(false);
      Write(kNone);
    }
    SaveInt(info.elsize);
    SaveInt(info.alignment);
    SaveInt(info.flags);
    Write(kTuple);
    Memoize();
    Write(kBuild);
  }

  // An array whose bytes match its dtype and shape (std::logic_error otherwise).
  static void CheckArray(const NpyArray& a) {
    const size_t itemsize = ExpectedItemsize(a);
    if (itemsize == 0 || itemsize != a.itemsize)
      throw std::logic_error("pickle writer: array itemsize does not match its dtype");
    if (static_cast<uint64_t>(a.size()) * a.itemsize != a.data.size())
      throw std::logic_error("pickle writer: array data size does not match its shape");
  }

  // NumpyPickler.save for an ndarray: the wrapper object, then (after a
  // forced frame commit in protocol 4) the optional padding and the bytes.
  void SaveArray(const NpyArray& a) {
    CheckArray(a);
    for (int64_t d : a.shape)
      if (d < 0) throw std::logic_error("pickle writer: negative array dimension");
    const bool fortran = a.fortran_order && !AlsoCContiguous(a);

    // object.__reduce_ex__(2+): NEWOBJ of the class with empty args, then
    // BUILD with the instance dict.
    SaveGlobal("joblib.numpy_pickle", "NumpyArrayWrapper");
    CommitFrame(false);
    Write(kEmptyTuple);
    Write(kNewObj);
    Memoize();
    CommitFrame(false);
    const size_t entries = options_.align_arrays ? 6 : 5;
    SaveDictItems(entries, [&](size_t i) {
      switch (i) {
        case 0:
          SaveStr("subclass");
          SaveGlobal("numpy", "ndarray");
          break;
        case 1: {
          SaveStr("shape");
          CommitFrame(false);
          std::vector<PickleValue> dims;
          for (int64_t d : a.shape) dims.push_back(PickleValue::Int(d));
          SaveTuple(dims, [this](const PickleValue& e) { SaveInt(e.int_value()); });
          break;
        }
        case 2:
          SaveStr("order");
          SaveStr(fortran ? "F" : "C");
          break;
        case 3:
          SaveStr("dtype");
          SaveDtype(a);
          break;
        case 4:
          SaveStr("allow_mmap");
          CommitFrame(false);
          Write(kNewTrue);
          break;
        case 5:
          SaveStr("numpy_array_alignment_bytes");
          SaveInt(kArrayAlignment);
          break;
      }
    });
    Write(kBuild);
    if (framing_) CommitFrame(true);
    if (options_.align_arrays) {
      // write_array: one byte p = 16 - (position after it) % 16, in 1..16,
      // then p bytes 0xFF.
      const size_t pad = kArrayAlignment - (file_.size() + 1) % kArrayAlignment;
      file_.push_back(static_cast<uint8_t>(pad));
      file_.insert(file_.end(), pad, 0xff);
    }
    // NpyArray keeps its bytes in file order, which is the order named above
    // (when both orders coincide the bytes are the same).
    WriteFile(a.data.data(), a.data.size());
  }

  // bytes: SHORT_BINBYTES / BINBYTES (protocol 3), memoized as pickle.py does.
  void SaveBytes(const uint8_t* p, size_t n) {
    if (n < 256) {
      Write(kShortBinBytes);
      Write(static_cast<uint8_t>(n));
    } else {
      if (n > 0xffffffffu) throw std::logic_error("pickle writer: bytes over 4 GiB need protocol 4");
      Write(kBinBytes);
      for (int i = 0; i < 4; ++i) Write(static_cast<uint8_t>(static_cast<uint64_t>(n) >> (8 * i)));
    }
    Write(p, n);
    Memoize();
  }

  // ndarray.__reduce__: _reconstruct(ndarray, (0,), b'b'), then BUILD with
  // (1, shape, dtype, is_fortran, data).
  void SavePlainArray(const NpyArray& a) {
    CheckArray(a);
    const bool fortran = a.fortran_order && !AlsoCContiguous(a);
    SaveGlobal("numpy.core.multiarray", "_reconstruct");
    SaveGlobal("numpy", "ndarray");
    SaveInt(0);
    Write(kTuple1);
    Memoize();
    const uint8_t b = 'b';
    SaveBytes(&b, 1);
    Write(kTuple3);
    Memoize();
    Write(kReduce);
    Memoize();
    Write(kMark);
    SaveInt(1);
    std::vector<PickleValue> dims;
    for (int64_t d : a.shape) dims.push_back(PickleValue::Int(d));
    SaveTuple(dims, [this](const PickleValue& e) { SaveInt(e.int_value()); });
    SaveDtype(a);
    Write(fortran ? kNewTrue : kNewFalse);
    SaveBytes(a.data.data(), a.data.size());
    Write(kTuple);
    Memoize();
    Write(kBuild);
  }

  JoblibWriteOptions options_;
  std::vector<uint8_t> file_;
  std::vector<uint8_t> frame_;
  bool framing_ = false;
  uint64_t memo_size_ = 0;
  std::map<std::string, uint64_t> string_memo_;
  std::map<std::string, uint64_t> global_memo_;
  std::map<std::string, uint64_t> dtype_memo_;
};

}  // namespace

PickleValue PickleValue::Bool(bool value) {
  PickleValue v;
  v.kind_ = Kind::kBool;
  v.bool_ = value;
  return v;
}

PickleValue PickleValue::Int(int64_t value) {
  PickleValue v;
  v.kind_ = Kind::kInt;
  v.int_ = value;
  return v;
}

PickleValue PickleValue::Float(double value) {
  PickleValue v;
  v.kind_ = Kind::kFloat;
  v.float_ = value;
  return v;
}

PickleValue PickleValue::String(std::string utf8) {
  PickleValue v;
  v.kind_ = Kind::kString;
  v.string_ = std::move(utf8);
  return v;
}

PickleValue PickleValue::List(std::vector<PickleValue> elements) {
  PickleValue v;
  v.kind_ = Kind::kList;
  v.elements_ = std::move(elements);
  return v;
}

PickleValue PickleValue::Tuple(std::vector<PickleValue> elements) {
  PickleValue v;
  v.kind_ = Kind::kTuple;
  v.elements_ = std::move(elements);
  return v;
}

PickleValue PickleValue::Dict() {
  PickleValue v;
  v.kind_ = Kind::kDict;
  return v;
}

PickleValue PickleValue::Array(NpyArray array) {
  PickleValue v;
  v.kind_ = Kind::kArray;
  v.array_ = std::make_shared<const NpyArray>(std::move(array));
  return v;
}

PickleValue& PickleValue::Set(PickleValue key, PickleValue value) {
  if (kind_ != Kind::kDict) throw std::logic_error("PickleValue::Set on a non-dict");
  if (!Hashable(key)) throw std::logic_error("PickleValue::Set: unhashable key");
  for (const PickleValue& k : keys_)
    if (SameKey(k, key)) throw std::logic_error("PickleValue::Set: duplicate key");
  keys_.push_back(std::move(key));
  elements_.push_back(std::move(value));
  return *this;
}

PickleValue& PickleValue::Append(PickleValue element) {
  if (kind_ != Kind::kList) throw std::logic_error("PickleValue::Append on a non-list");
  elements_.push_back(std::move(element));
  return *this;
}

const PickleValue* PickleValue::Find(const std::string& key) const {
  for (size_t i = 0; i < keys_.size(); ++i)
    if (keys_[i].kind() == Kind::kString && keys_[i].string_value() == key) return &elements_[i];
  return nullptr;
}

std::string JoblibWriteOptions::Check() const {
  if (protocol != 3 && protocol != 4)
    return "protocol must be 3 or 4, got " + std::to_string(protocol);
  if (compression != JoblibCompression::kNone && (compression_level < 1 || compression_level > 9))
    return "compression_level must be in [1, 9], got " + std::to_string(compression_level);
  if (plain_pickle && (protocol != 3 || align_arrays || compression != JoblibCompression::kNone))
    return "plain_pickle writes protocol 3, unaligned, uncompressed";
  return "";
}

JoblibWriteOptions JoblibWriteOptions::Joblib014() {
  JoblibWriteOptions o;
  o.protocol = 3;
  o.align_arrays = false;
  return o;
}

JoblibWriteOptions JoblibWriteOptions::Joblib12() {
  JoblibWriteOptions o;
  o.protocol = 4;
  o.align_arrays = true;
  return o;
}

JoblibWriteOptions JoblibWriteOptions::PlainPickle() {
  JoblibWriteOptions o;
  o.protocol = 3;
  o.plain_pickle = true;
  return o;
}

namespace {

// joblib's BinaryZlibFile: one zlib.compressobj(level, DEFLATED, wbits) over
// the whole stream, wbits 15 (zlib) or 31 (gzip, zero mtime), zlib's default
// memory level and strategy.
std::vector<uint8_t> Compress(const std::vector<uint8_t>& raw, int window_bits, int level) {
  z_stream z{};
  if (deflateInit2(&z, level, Z_DEFLATED, window_bits, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("pickle writer: deflateInit2 failed");
  // Uninitialised room for the worst case (deflateBound); only what deflate
  // produced is copied out.
  const size_t bound = deflateBound(&z, raw.size()) + 64;
  std::unique_ptr<uint8_t[]> buffer(new uint8_t[bound]);
  z.next_out = buffer.get();
  // avail_in and avail_out are 32-bit: large streams go in pieces, which
  // does not change deflate's output.
  constexpr size_t kPiece = size_t{1} << 30;
  size_t fed = 0;
  int status = Z_OK;
  while (status != Z_STREAM_END) {
    if (z.avail_in == 0 && fed < raw.size()) {
      const size_t n = std::min(kPiece, raw.size() - fed);
      z.next_in = const_cast<Bytef*>(raw.data() + fed);
      z.avail_in = static_cast<uInt>(n);
      fed += n;
    }
    if (z.avail_out == 0) {
      const size_t room = bound - z.total_out;
      if (room == 0) break;
      z.avail_out = static_cast<uInt>(std::min(kPiece, room));
    }
    status = deflate(&z, fed == raw.size() ? Z_FINISH : Z_NO_FLUSH);
    if (status != Z_OK && status != Z_STREAM_END && status != Z_BUF_ERROR) break;
  }
  const size_t produced = z.total_out;
  deflateEnd(&z);
  if (status != Z_STREAM_END) throw std::runtime_error("pickle writer: deflate failed");
  return std::vector<uint8_t>(buffer.get(), buffer.get() + produced);
}

}  // namespace

std::vector<uint8_t> SerializeJoblib(const PickleValue& value, const JoblibWriteOptions& options) {
  const std::string reason = options.Check();
  if (!reason.empty()) throw std::invalid_argument("JoblibWriteOptions: " + reason);
  std::vector<uint8_t> raw = Pickler(options).Dump(value);
  switch (options.compression) {
    case JoblibCompression::kNone:
      return raw;
    case JoblibCompression::kZlib:
      return Compress(raw, 15, options.compression_level);
    case JoblibCompression::kGzip:
      return Compress(raw, 31, options.compression_level);
  }
  return raw;
}

void WriteJoblib(const std::string& path, const PickleValue& value,
                 const JoblibWriteOptions& options) {
  const std::vector<uint8_t> bytes = SerializeJoblib(value, options);
  WriteFileAtomic(path, bytes.data(), bytes.size());
}

bool AlsoCContiguous(const NpyArray& a) {
  int long_axes = 0;
  for (int64_t d : a.shape) {
    if (d == 0) return true;
    if (d > 1) ++long_axes;
  }
  return long_axes <= 1;
}

}  // namespace dsag::formats
