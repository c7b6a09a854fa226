// Fuzz target for the pickle / joblib reader: any input may be rejected with
// core::InputError; any other exception, a crash, an inconsistent array or a
// failed round trip through the joblib writer is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "core/error.h"
#include "formats/npy.h"
#include "formats/pickle_reader.h"
#include "formats/pickle_writer.h"

namespace {

using dsag::formats::AlsoCContiguous;
using dsag::formats::DType;
using dsag::formats::NpyArray;
using dsag::formats::PickleValue;
using dsag::formats::UnpickledValue;
using Kind = UnpickledValue::Kind;

// Reader limits small enough for the fuzzer's memory budget.
dsag::formats::PickleReadOptions FuzzOptions() {
  dsag::formats::PickleReadOptions options;
  options.max_objects = 1 << 16;
  options.max_decompressed_bytes = 1 << 24;
  return options;
}

void CheckArray(const NpyArray& a) {
  uint64_t count = 1;
  for (int64_t d : a.shape) {
    if (d < 0) std::abort();
    count *= static_cast<uint64_t>(d);
  }
  if (a.itemsize == 0 || a.data.size() != count * a.itemsize) std::abort();
  try {
    if (a.dtype == DType::kUnicode || a.dtype == DType::kBytes) {
      if (a.ToStrings().size() != count) std::abort();
    } else if (a.ToDouble().size() != count) {
      std::abort();
    }
  } catch (const dsag::core::InputError&) {
    // Strings with code points outside Unicode are rejected, not converted.
  }
}

// Checks every array and reports whether the writer can hold the value (it
// has no bytes type). The reader bounds the tree size, so this walk is
// bounded; `bytes` adds up what the writer would write, shared parts repeated.
bool Check(const UnpickledValue& v, uint64_t* bytes) {
  switch (v.kind()) {
    case Kind::kBytes:
      return false;
    case Kind::kString:
      *bytes += v.string_value().size();
      return true;
    case Kind::kArray:
      CheckArray(v.array());
      *bytes += v.array().data.size();
      return true;
    case Kind::kList:
    case Kind::kTuple: {
      bool writable = true;
      for (const UnpickledValue& e : v.elements()) writable = Check(e, bytes) && writable;
      return writable;
    }
    case Kind::kDict: {
      bool writable = true;
      for (size_t i = 0; i < v.dict_size(); ++i) {
        const Kind key = v.dict_key(i).kind();
        if (key != Kind::kInt && key != Kind::kString) std::abort();
        writable = Check(v.dict_value(i), bytes) && writable;
      }
      return writable;
    }
    default:
      return true;
  }
}

// What reading back the writer's file must give: the writer says order 'C'
// for arrays that are both C- and F-contiguous, as joblib does.
UnpickledValue Expected(const UnpickledValue& v) {
  switch (v.kind()) {
    case Kind::kList:
    case Kind::kTuple: {
      std::vector<UnpickledValue> items;
      for (const UnpickledValue& e : v.elements()) items.push_back(Expected(e));
      return v.kind() == Kind::kList ? UnpickledValue::List(items) : UnpickledValue::Tuple(items);
    }
    case Kind::kDict: {
      std::vector<UnpickledValue> keys, values;
      for (size_t i = 0; i < v.dict_size(); ++i) {
        keys.push_back(v.dict_key(i));
        values.push_back(Expected(v.dict_value(i)));
      }
      return UnpickledValue::Dict(keys, values);
    }
    case Kind::kArray: {
      if (!v.array().fortran_order || !AlsoCContiguous(v.array())) return v;
      NpyArray a = v.array();
      a.fortran_order = false;
      return UnpickledValue::Array(a);
    }
    default:
      return v;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const dsag::formats::PickleReadOptions options = FuzzOptions();
  UnpickledValue value;
  try {
    value = dsag::formats::ParseJoblib(data, size, "fuzz.pkl", options);
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  (void)value.Describe();
  uint64_t bytes_to_write = 0;
  if (!Check(value, &bytes_to_write) || bytes_to_write > (uint64_t{1} << 24)) return 0;
  // What we read, the writer must write and we must read back unchanged.
  // The writer repeats shared values, so reading its file needs more room.
  dsag::formats::PickleReadOptions reread = options;
  reread.max_objects = 1 << 24;
  const UnpickledValue expected = Expected(value);
  const PickleValue written = dsag::formats::ToPickleValue(value);
  for (const dsag::formats::JoblibWriteOptions& write :
       {dsag::formats::JoblibWriteOptions::Joblib014(),
        dsag::formats::JoblibWriteOptions::Joblib12()}) {
    const std::vector<uint8_t> bytes = dsag::formats::SerializeJoblib(written, write);
    const UnpickledValue again =
        dsag::formats::ParseJoblib(bytes.data(), bytes.size(), "round trip", reread);
    if (again != expected) std::abort();
  }
  return 0;
}
