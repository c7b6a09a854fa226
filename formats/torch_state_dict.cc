#include "formats/torch_state_dict.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <stdexcept>

#include "core/error.h"
#include "formats/zip.h"

namespace dsag::formats {
namespace {

struct DType {
  const char* name;
  size_t size;
};

// torch.<Name>Storage -> dtype.
const std::map<std::string, DType>& StorageTypes() {
  static const std::map<std::string, DType> kTypes = {
      {"FloatStorage", {"float32", 4}},   {"DoubleStorage", {"float64", 8}},
      {"HalfStorage", {"float16", 2}},    {"BFloat16Storage", {"bfloat16", 2}},
      {"LongStorage", {"int64", 8}},      {"IntStorage", {"int32", 4}},
      {"ShortStorage", {"int16", 2}},     {"CharStorage", {"int8", 1}},
      {"ByteStorage", {"uint8", 1}},      {"BoolStorage", {"bool", 1}},
  };
  return kTypes;
}

size_t ItemSize(const std::string& dtype) {
  for (const auto& [n, t] : StorageTypes())
    if (dtype == t.name) return t.size;
  return 0;
}

struct Value;
using ValuePtr = std::shared_ptr<Value>;

struct Value {
  enum class Kind { kNone, kBool, kInt, kFloat, kStr, kBytes, kTuple, kList, kDict, kGlobal,
                    kStorage, kTensor, kMark };
  Kind kind = Kind::kNone;
  int64_t i = 0;
  double f = 0;
  std::string s, s2;            // str / bytes; global module, name; storage key, dtype
  std::vector<ValuePtr> items;  // tuple, list
  std::vector<std::pair<ValuePtr, ValuePtr>> dict;
  // tensor
  std::string storage_key, dtype;
  int64_t storage_numel = 0, offset = 0;
  std::vector<int64_t> shape, stride;
};

ValuePtr Make(Value::Kind k) {
  auto v = std::make_shared<Value>();
  v->kind = k;
  return v;
}

class Machine {
 public:
  Machine(const uint8_t* data, size_t size, std::string source)
      : p_(data), size_(size), source_(std::move(source)) {}

  ValuePtr Run() {
    while (true) {
      if (pos_ >= size_) Fail("the pickle ends before STOP");
      const size_t at = pos_;
      const uint8_t op = p_[pos_++];
      op_at_ = at;
      switch (op) {
        case 0x80: Take(1); break;                      // PROTO
        case 0x95: Take(8); break;                      // FRAME
        case '.': {                                     // STOP
          if (stack_.size() != 1) Fail("STOP with " + std::to_string(stack_.size()) + " values on the stack");
          return stack_.back();
        }
        case 'N': Push(Make(Value::Kind::kNone)); break;
        case 0x88: case 0x89: { auto v = Make(Value::Kind::kBool); v->i = op == 0x88; Push(v); break; }
        case 'K': PushInt(Take(1)[0]); break;
        case 'M': { const uint8_t* b = Take(2); PushInt(b[0] | (b[1] << 8)); break; }
        case 'J': { int32_t v; std::memcpy(&v, Take(4), 4); PushInt(v); break; }
        case 0x8a: {                                    // LONG1
          const int n = Take(1)[0];
          if (n > 8) Fail("LONG1 of " + std::to_string(n) + " bytes does not fit 64 bits");
          const uint8_t* b = Take(n);
          uint64_t u = 0;
          for (int k = 0; k < n; ++k) u |= static_cast<uint64_t>(b[k]) << (8 * k);
          if (n > 0 && n < 8 && (b[n - 1] & 0x80)) u |= ~uint64_t{0} << (8 * n);
          PushInt(static_cast<int64_t>(u));
          break;
        }
        case 'G': {                                     // BINFLOAT, big endian
          const uint8_t* b = Take(8);
          uint64_t u = 0;
          for (int k = 0; k < 8; ++k) u = (u << 8) | b[k];
          auto v = Make(Value::Kind::kFloat);
          std::memcpy(&v->f, &u, 8);
          Push(v);
          break;
        }
        case 'X': PushStr(Value::Kind::kStr, Len(4)); break;
        case 0x8c: PushStr(Value::Kind::kStr, Len(1)); break;
        case 0x8d: PushStr(Value::Kind::kStr, Len(8)); break;
        case 'B': PushStr(Value::Kind::kBytes, Len(4)); break;
        case 'C': PushStr(Value::Kind::kBytes, Len(1)); break;
        case 'c': {                                     // GLOBAL
          const std::string module = Line(), name = Line();
          PushGlobal(module, name);
          break;
        }
        case 0x93: {                                    // STACK_GLOBAL
          ValuePtr name = Pop(), module = Pop();
          if (module->kind != Value::Kind::kStr || name->kind != Value::Kind::kStr)
            Fail("STACK_GLOBAL needs two strs");
          PushGlobal(module->s, name->s);
          break;
        }
        case 'q': Put(Take(1)[0]); break;
        case 'r': { uint32_t k; std::memcpy(&k, Take(4), 4); Put(k); break; }
        case 0x94: Put(memo_.size()); break;            // MEMOIZE
        case 'h': Get(Take(1)[0]); break;
        case 'j': { uint32_t k; std::memcpy(&k, Take(4), 4); Get(k); break; }
        case '(': Push(Make(Value::Kind::kMark)); break;
        case ')': Push(Make(Value::Kind::kTuple)); break;
        case 0x85: case 0x86: case 0x87: {
          const int n = op - 0x84;
          auto t = Make(Value::Kind::kTuple);
          t->items.resize(n);
          for (int k = n - 1; k >= 0; --k) t->items[k] = Pop();
          Push(t);
          break;
        }
        case 't': { auto t = Make(Value::Kind::kTuple); t->items = PopToMark(); Push(t); break; }
        case ']': Push(Make(Value::Kind::kList)); break;
        case 'l': { auto t = Make(Value::Kind::kList); t->items = PopToMark(); Push(t); break; }
        case 'a': { ValuePtr v = Pop(); Expect(Top(), Value::Kind::kList, "APPEND")->items.push_back(v); break; }
        case 'e': {
          std::vector<ValuePtr> v = PopToMark();
          auto& l = Expect(Top(), Value::Kind::kList, "APPENDS")->items;
          l.insert(l.end(), v.begin(), v.end());
          break;
        }
        case '}': Push(Make(Value::Kind::kDict)); break;
        case 's': { ValuePtr v = Pop(), k = Pop(); SetItem(Top(), k, v); break; }
        case 'u': {
          std::vector<ValuePtr> kv = PopToMark();
          if (kv.size() % 2) Fail("SETITEMS with an odd number of values");
          for (size_t k = 0; k < kv.size(); k += 2) SetItem(Top(), kv[k], kv[k + 1]);
          break;
        }
        case 'Q': {                                     // BINPERSID
          ValuePtr pid = Pop();
          Push(Storage(pid));
          break;
        }
        case 'R': {                                     // REDUCE
          ValuePtr args = Pop(), callable = Pop();
          Push(Reduce(callable, args));
          break;
        }
        case 'b': {                                     // BUILD: OrderedDict's _metadata, ignored
          Pop();
          if (Top()->kind != Value::Kind::kDict && Top()->kind != Value::Kind::kTensor)
            Fail("BUILD is accepted only on a dict (a state_dict's _metadata) or a tensor");
          break;
        }
        default: {
          char hex[8];
          std::snprintf(hex, sizeof(hex), "0x%02x", op);
          Fail(std::string("opcode ") + hex + " is not one torch.save writes for a state_dict");
        }
      }
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw core::InputError(source_, "data.pkl", "at byte " + std::to_string(op_at_) + ": " + what);
  }
  const uint8_t* Take(size_t n) {
    if (n > size_ - pos_) Fail("the pickle ends inside an opcode");
    const uint8_t* b = p_ + pos_;
    pos_ += n;
    return b;
  }
  size_t Len(int width) {
    const uint8_t* b = Take(width);
    uint64_t n = 0;
    for (int k = 0; k < width; ++k) n |= static_cast<uint64_t>(b[k]) << (8 * k);
    if (n > size_ - pos_) Fail("a string of " + std::to_string(n) + " bytes runs past the pickle");
    return static_cast<size_t>(n);
  }
  std::string Line() {
    const size_t start = pos_;
    while (pos_ < size_ && p_[pos_] != '\n') {
      if (pos_ - start > 256) Fail("a GLOBAL name longer than 256 bytes");
      ++pos_;
    }
    if (pos_ >= size_) Fail("the pickle ends inside a GLOBAL");
    std::string s(reinterpret_cast<const char*>(p_ + start), pos_ - start);
    ++pos_;
    return s;
  }
  void Push(ValuePtr v) {
    if (stack_.size() >= (size_t{1} << 20)) Fail("more than 2^20 values on the stack");
    stack_.push_back(std::move(v));
  }
  void PushInt(int64_t v) { auto x = Make(Value::Kind::kInt); x->i = v; Push(x); }
  void PushStr(Value::Kind kind, size_t n) {
    auto v = Make(kind);
    v->s.assign(reinterpret_cast<const char*>(Take(n)), n);
    Push(v);
  }
  void PushGlobal(const std::string& module, const std::string& name) {
    const bool ok = (module == "collections" && name == "OrderedDict") ||
                    (module == "torch._utils" &&
                     (name == "_rebuild_tensor_v2" || name == "_rebuild_parameter")) ||
                    (module == "torch" && StorageTypes().count(name));
    if (!ok) Fail("global " + core::QuoteForError(module + "." + name) +
                  " is not part of a state_dict (only tensors are read; nothing is imported)");
    auto g = Make(Value::Kind::kGlobal);
    g->s = module;
    g->s2 = name;
    Push(g);
  }
  ValuePtr Pop() {
    if (stack_.empty() || stack_.back()->kind == Value::Kind::kMark) Fail("stack underflow");
    ValuePtr v = stack_.back();
    stack_.pop_back();
    return v;
  }
  const ValuePtr& Top() {
    if (stack_.empty() || stack_.back()->kind == Value::Kind::kMark) Fail("stack underflow");
    return stack_.back();
  }
  std::vector<ValuePtr> PopToMark() {
    size_t k = stack_.size();
    while (k > 0 && stack_[k - 1]->kind != Value::Kind::kMark) --k;
    if (k == 0) Fail("no MARK on the stack");
    std::vector<ValuePtr> out(stack_.begin() + k, stack_.end());
    stack_.resize(k - 1);
    return out;
  }
  void Put(uint64_t k) {
    if (k > (uint64_t{1} << 20)) Fail("memo index " + std::to_string(k) + " is too large");
    if (memo_.size() <= k) memo_.resize(k + 1);
    memo_[k] = Top();
  }
  void Get(uint64_t k) {
    if (k >= memo_.size() || !memo_[k]) Fail("memo index " + std::to_string(k) + " was never set");
    Push(memo_[k]);
  }
  const ValuePtr& Expect(const ValuePtr& v, Value::Kind kind, const char* op) {
    if (v->kind != kind) Fail(std::string(op) + " on the wrong kind of value");
    return v;
  }
  void SetItem(const ValuePtr& dict, const ValuePtr& k, const ValuePtr& v) {
    Expect(dict, Value::Kind::kDict, "SETITEM");
    if (k->kind != Value::Kind::kStr && k->kind != Value::Kind::kInt) Fail("a dict key that is not a str or int");
    for (auto& [key, val] : dict->dict)
      if (key->kind == k->kind && key->s == k->s && key->i == k->i) {
        val = v;
        return;
      }
    dict->dict.emplace_back(k, v);
  }
  static bool IsInts(const ValuePtr& v) {
    if (v->kind != Value::Kind::kTuple) return false;
    for (const auto& x : v->items)
      if (x->kind != Value::Kind::kInt) return false;
    return true;
  }
  ValuePtr Storage(const ValuePtr& pid) {
    // ('storage', torch.FloatStorage, key, location, numel)
    if (pid->kind != Value::Kind::kTuple || pid->items.size() != 5 ||
        pid->items[0]->kind != Value::Kind::kStr || pid->items[0]->s != "storage" ||
        pid->items[1]->kind != Value::Kind::kGlobal || pid->items[1]->s != "torch" ||
        pid->items[2]->kind != Value::Kind::kStr || pid->items[4]->kind != Value::Kind::kInt)
      Fail("a persistent id that is not ('storage', torch.<T>Storage, key, location, numel)");
    auto s = Make(Value::Kind::kStorage);
    s->storage_key = pid->items[2]->s;
    s->dtype = StorageTypes().at(pid->items[1]->s2).name;
    s->storage_numel = pid->items[4]->i;
    if (s->storage_numel < 0) Fail("a storage of negative size");
    return s;
  }
  ValuePtr Reduce(const ValuePtr& callable, const ValuePtr& args) {
    if (callable->kind != Value::Kind::kGlobal || args->kind != Value::Kind::kTuple)
      Fail("REDUCE of something other than an accepted global");
    const std::string& name = callable->s2;
    if (name == "OrderedDict") {
      if (!args->items.empty()) Fail("OrderedDict called with arguments");
      return Make(Value::Kind::kDict);
    }
    if (name == "_rebuild_tensor_v2") {
      const auto& a = args->items;
      if (a.size() < 4 || a[0]->kind != Value::Kind::kStorage || a[1]->kind != Value::Kind::kInt ||
          !IsInts(a[2]) || !IsInts(a[3]) || a[2]->items.size() != a[3]->items.size())
        Fail("_rebuild_tensor_v2 arguments are not (storage, offset, size, stride, ...)");
      auto t = Make(Value::Kind::kTensor);
      t->storage_key = a[0]->storage_key;
      t->dtype = a[0]->dtype;
      t->storage_numel = a[0]->storage_numel;
      t->offset = a[1]->i;
      for (const auto& x : a[2]->items) t->shape.push_back(x->i);
      for (const auto& x : a[3]->items) t->stride.push_back(x->i);
      if (t->shape.size() > 16) Fail("a tensor of more than 16 dimensions");
      return t;
    }
    if (name == "_rebuild_parameter") {
      if (args->items.empty() || args->items[0]->kind != Value::Kind::kTensor)
        Fail("_rebuild_parameter of something other than a tensor");
      return args->items[0];
    }
    Fail("REDUCE of " + callable->s + "." + name + " is not accepted");
  }

  const uint8_t* p_;
  size_t size_;
  size_t pos_ = 0, op_at_ = 0;
  std::string source_;
  std::vector<ValuePtr> stack_;
  std::vector<ValuePtr> memo_;
};

bool IsTensorDict(const ValuePtr& v) {
  if (v->kind != Value::Kind::kDict || v->dict.empty()) return false;
  for (const auto& [k, x] : v->dict)
    if (k->kind != Value::Kind::kStr || x->kind != Value::Kind::kTensor) return false;
  return true;
}

// Pickle writing, protocol 2.
struct PickleOut {
  std::vector<uint8_t> b;
  void Op(uint8_t op) { b.push_back(op); }
  void Str(const std::string& s) {
    Op('X');
    const uint32_t n = static_cast<uint32_t>(s.size());
    for (int k = 0; k < 4; ++k) b.push_back(static_cast<uint8_t>(n >> (8 * k)));
    b.insert(b.end(), s.begin(), s.end());
  }
  void Int(int64_t v) {
    if (v >= 0 && v < 256) {
      Op('K');
      b.push_back(static_cast<uint8_t>(v));
    } else if (v >= 0 && v < 65536) {
      Op('M');
      b.push_back(static_cast<uint8_t>(v));
      b.push_back(static_cast<uint8_t>(v >> 8));
    } else if (v >= INT32_MIN && v <= INT32_MAX) {
      Op('J');
      const uint32_t u = static_cast<uint32_t>(static_cast<int32_t>(v));
      for (int k = 0; k < 4; ++k) b.push_back(static_cast<uint8_t>(u >> (8 * k)));
    } else {
      Op(0x8a);
      b.push_back(8);
      const uint64_t u = static_cast<uint64_t>(v);
      for (int k = 0; k < 8; ++k) b.push_back(static_cast<uint8_t>(u >> (8 * k)));
    }
  }
  void Global(const std::string& module, const std::string& name) {
    Op('c');
    b.insert(b.end(), module.begin(), module.end());
    b.push_back('\n');
    b.insert(b.end(), name.begin(), name.end());
    b.push_back('\n');
  }
  void IntTuple(const std::vector<int64_t>& v) {
    Op('(');
    for (int64_t x : v) Int(x);
    Op('t');
  }
};

}  // namespace

int64_t TorchTensor::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

size_t TorchTensor::itemsize() const { return ItemSize(dtype); }

std::vector<float> TorchTensor::AsFloat() const {
  const int64_t n = numel();
  std::vector<float> out(n);
  if (dtype == "float32") {
    std::memcpy(out.data(), bytes.data(), n * 4);
  } else if (dtype == "float64") {
    for (int64_t i = 0; i < n; ++i) {
      double d;
      std::memcpy(&d, bytes.data() + 8 * i, 8);
      out[i] = static_cast<float>(d);
    }
  } else if (dtype == "float16") {
    for (int64_t i = 0; i < n; ++i) {
      const uint16_t h = static_cast<uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8));
      const uint32_t sign = (h & 0x8000u) << 16, exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
      float f;
      if (exp == 0) {
        f = std::ldexp(static_cast<float>(mant), -24);
        if (sign) f = -f;
      } else {
        const uint32_t bits = exp == 31 ? (sign | 0x7f800000u | (mant << 13))
                                        : (sign | ((exp + 112) << 23) | (mant << 13));
        std::memcpy(&f, &bits, 4);
      }
      out[i] = f;
    }
  } else {
    throw std::logic_error("tensor " + name + " of dtype " + dtype + " is not floating point");
  }
  return out;
}

std::vector<int64_t> TorchTensor::AsInt64() const {
  const int64_t n = numel();
  std::vector<int64_t> out(n);
  if (dtype == "int64") {
    std::memcpy(out.data(), bytes.data(), n * 8);
  } else if (dtype == "int32") {
    for (int64_t i = 0; i < n; ++i) {
      int32_t v;
      std::memcpy(&v, bytes.data() + 4 * i, 4);
      out[i] = v;
    }
  } else {
    throw std::logic_error("tensor " + name + " of dtype " + dtype + " is not an integer");
  }
  return out;
}

std::vector<TorchTensor> ParseTorchStateDict(const uint8_t* bytes, size_t size,
                                             const std::string& source,
                                             const TorchReadOptions& options) {
  if (size < 4 || !(bytes[0] == 'P' && bytes[1] == 'K'))
    throw core::InputError(source, "",
                           "not a zip file: expected what torch.save writes (PyTorch >= 1.6); a "
                           "legacy (tar or raw pickle) file must be re-saved with torch.save");
  ZipReader zip(bytes, size, source);
  std::string prefix;
  const ZipEntry* pkl = nullptr;
  for (const ZipEntry& e : zip.entries()) {
    const std::string suffix = "data.pkl";
    if (e.name.size() >= suffix.size() &&
        e.name.compare(e.name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      const std::string p = e.name.substr(0, e.name.size() - suffix.size());
      if (p.empty() || (p.back() == '/' && p.find('/') == p.size() - 1)) {
        pkl = &e;
        prefix = p;
        break;
      }
    }
  }
  if (pkl == nullptr)
    throw core::InputError(source, "data.pkl",
                           "no <archive>/data.pkl member: not a torch.save file (a TorchScript "
                           "module is loaded with --extractor instead)");
  const std::vector<uint8_t> pickle = zip.ExtractCopy(*pkl);
  Machine machine(pickle.data(), pickle.size(), source);
  ValuePtr root = machine.Run();

  ValuePtr dict;
  if (!options.key.empty()) {
    if (root->kind == Value::Kind::kDict)
      for (const auto& [k, v] : root->dict)
        if (k->kind == Value::Kind::kStr && k->s == options.key) dict = v;
    if (!dict || !IsTensorDict(dict))
      throw core::InputError(source, "['" + options.key + "']",
                             "expected a dict of tensors under this key");
  } else if (IsTensorDict(root)) {
    dict = root;
  } else if (root->kind == Value::Kind::kDict) {
    for (const char* key : {"state_dict", "model", "model_state_dict", "net"})
      for (const auto& [k, v] : root->dict)
        if (!dict && k->kind == Value::Kind::kStr && k->s == key && IsTensorDict(v)) dict = v;
  }
  if (!dict)
    throw core::InputError(source, "data.pkl",
                           "expected a state_dict (a dict of tensors), or a dict holding one under "
                           "state_dict, model, model_state_dict or net");

  std::vector<TorchTensor> out;
  uint64_t total = 0;
  std::vector<uint8_t> scratch;
  for (const auto& [k, v] : dict->dict) {
    TorchTensor t;
    t.name = k->s;
    t.dtype = v->dtype;
    t.shape = v->shape;
    const size_t item = ItemSize(t.dtype);
    const std::string field = "['" + t.name + "']";
    int64_t numel = 1, reach = v->offset;
    if (v->offset < 0) throw core::InputError(source, field, "negative storage offset");
    for (size_t d = 0; d < t.shape.size(); ++d) {
      if (t.shape[d] < 0 || v->stride[d] < 0)
        throw core::InputError(source, field, "negative size or stride");
      if (t.shape[d] > 0 && numel > (int64_t{1} << 40) / t.shape[d])
        throw core::InputError(source, field, "implausibly many elements");
      numel *= t.shape[d];
      if (t.shape[d] > 0) reach += (t.shape[d] - 1) * v->stride[d];
    }
    if (numel > 0 && reach >= v->storage_numel)
      throw core::InputError(source, field,
                             "its size and strides reach element " + std::to_string(reach) +
                                 " of a storage of " + std::to_string(v->storage_numel));
    total += static_cast<uint64_t>(numel) * item;
    if (total > options.max_bytes)
      throw core::InputError(source, field,
                             "the tensors exceed " + std::to_string(options.max_bytes) +
                                 " bytes (TorchReadOptions::max_bytes)");
    const ZipEntry* rec = zip.Find(prefix + "data/" + v->storage_key);
    if (rec == nullptr)
      throw core::InputError(source, field, "storage record data/" + v->storage_key + " is missing");
    const ByteView data = zip.Extract(*rec, &scratch);
    if (data.size < static_cast<uint64_t>(v->storage_numel) * item)
      throw core::InputError(source, field,
                             "storage data/" + v->storage_key + " holds " + std::to_string(data.size) +
                                 " bytes, fewer than its " + std::to_string(v->storage_numel) +
                                 " elements need");
    t.bytes.resize(static_cast<size_t>(numel) * item);
    // Gather in C order through the strides.
    std::vector<int64_t> index(t.shape.size(), 0);
    for (int64_t e = 0; e < numel; ++e) {
      int64_t src = v->offset;
      for (size_t d = 0; d < index.size(); ++d) src += index[d] * v->stride[d];
      std::memcpy(t.bytes.data() + e * item, data.data + src * item, item);
      for (int d = static_cast<int>(index.size()) - 1; d >= 0; --d) {
        if (++index[d] < t.shape[d]) break;
        index[d] = 0;
      }
    }
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<TorchTensor> ReadTorchStateDict(const std::string& path, const TorchReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(path, "", "cannot open the file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseTorchStateDict(bytes.data(), bytes.size(), path, options);
}

std::vector<uint8_t> SerializeTorchStateDict(const std::vector<TorchTensor>& tensors,
                                             const std::string& archive) {
  std::map<std::string, std::string> storage_of;
  for (const auto& [n, t] : StorageTypes()) storage_of[t.name] = n;
  PickleOut p;
  p.Op(0x80);
  p.b.push_back(2);
  p.Global("collections", "OrderedDict");
  p.Op(')');
  p.Op('R');
  p.Op('(');
  for (size_t i = 0; i < tensors.size(); ++i) {
    const TorchTensor& t = tensors[i];
    const auto it = storage_of.find(t.dtype);
    if (it == storage_of.end()) throw std::invalid_argument("no torch storage for dtype " + t.dtype);
    if (t.bytes.size() != static_cast<size_t>(t.numel()) * t.itemsize())
      throw std::invalid_argument("tensor " + t.name + ": bytes do not match its shape");
    p.Str(t.name);
    p.Global("torch._utils", "_rebuild_tensor_v2");
    p.Op('(');
    p.Op('(');
    p.Str("storage");
    p.Global("torch", it->second);
    p.Str(std::to_string(i));
    p.Str("cpu");
    p.Int(t.numel());
    p.Op('t');
    p.Op('Q');
    p.Int(0);
    p.IntTuple(t.shape);
    std::vector<int64_t> stride(t.shape.size(), 1);
    for (int d = static_cast<int>(t.shape.size()) - 2; d >= 0; --d) stride[d] = stride[d + 1] * t.shape[d + 1];
    p.IntTuple(stride);
    p.Op(0x89);  // requires_grad False
    p.Global("collections", "OrderedDict");
    p.Op(')');
    p.Op('R');
    p.Op('t');
    p.Op('R');
  }
  p.Op('u');
  p.Op('.');
  static const std::string kVersion = "3\n", kByteOrder = "little";
  std::vector<ZipMember> members;
  members.push_back({archive + "/data.pkl", {p.b.data(), p.b.size()}});
  members.push_back({archive + "/byteorder",
                     {reinterpret_cast<const uint8_t*>(kByteOrder.data()), kByteOrder.size()}});
  std::vector<std::string> names;
  names.reserve(tensors.size());
  for (size_t i = 0; i < tensors.size(); ++i) names.push_back(archive + "/data/" + std::to_string(i));
  for (size_t i = 0; i < tensors.size(); ++i)
    members.push_back({names[i], {tensors[i].bytes.data(), tensors[i].bytes.size()}});
  members.push_back({archive + "/version",
                     {reinterpret_cast<const uint8_t*>(kVersion.data()), kVersion.size()}});
  return WriteZip(members);
}

}  // namespace dsag::formats
