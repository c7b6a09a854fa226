// PyTorch's `torch.save(model.state_dict(), path)` files, read and written
// without libtorch or Python (libtorch 1.13's own torch::pickle_load cannot
// read them: it turns the OrderedDict a state_dict is into None).
//
// The file is a zip: `<archive>/data.pkl` (a pickle whose tensors are
// torch._utils._rebuild_tensor_v2 calls on persistent-id storages),
// `<archive>/data/<key>` (each storage's raw little-endian bytes) and
// `<archive>/version`. The reader is a pickle machine for exactly the
// opcodes torch.save emits (protocols 2-5); it imports nothing: the only
// globals it accepts are collections.OrderedDict, torch._utils's
// _rebuild_tensor_v2 and _rebuild_parameter, and the torch.*Storage types.
// A state_dict nested one level deep (a checkpoint dict with the state_dict
// under a key such as "model" or "state_dict") is found by `key`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dsag::formats {

// One tensor of a state_dict, its values copied out contiguously (C order).
struct TorchTensor {
  std::string name;
  std::string dtype;  // "float32", "float64", "float16", "int64", "int32", "uint8", "bool", ...
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;  // numel × itemsize, C order, little endian

  int64_t numel() const;
  size_t itemsize() const;
  // Values as float / int64 (converted from the stored dtype); std::logic_error
  // for a dtype that does not convert.
  std::vector<float> AsFloat() const;
  std::vector<int64_t> AsInt64() const;
};

struct TorchReadOptions {
  // The key of the dict holding the state_dict inside a checkpoint dict
  // ("": the top level, or the first of "state_dict", "model",
  // "model_state_dict", "net" that holds a dict of tensors).
  std::string key;
  // Largest total tensor bytes accepted (1 GiB: 250M float32 values).
  uint64_t max_bytes = uint64_t{1} << 30;
};

// The tensors of a state_dict file, in file order. Throws core::InputError
// naming `path` and what was wrong (not a zip, no data.pkl, an opcode or
// global it does not accept, a storage missing or too short, a tensor whose
// strides reach past its storage).
std::vector<TorchTensor> ReadTorchStateDict(const std::string& path,
                                            const TorchReadOptions& options = {});
std::vector<TorchTensor> ParseTorchStateDict(const uint8_t* bytes, size_t size,
                                             const std::string& source,
                                             const TorchReadOptions& options = {});

// A file that torch.load reads back as an OrderedDict of these tensors (and
// load_state_dict accepts): pickle protocol 2, one storage per tensor, the
// same bytes for the same tensors. `archive` names the zip's top folder.
std::vector<uint8_t> SerializeTorchStateDict(const std::vector<TorchTensor>& tensors,
                                             const std::string& archive = "archive");

}  // namespace dsag::formats
