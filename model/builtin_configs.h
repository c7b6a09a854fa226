// The generator configs of configs/dsag_*.yaml, compiled in, so `dsag train
// --config tiny` and `dsag demo` need no source tree.
#pragma once

#include <string>
#include <vector>

namespace dsag::model {

struct BuiltinConfig {
  const char* name;  // "ntu_xpose" for configs/dsag_ntu_xpose.yaml
  const char* yaml;
};
const std::vector<BuiltinConfig>& BuiltinConfigs();

// The YAML text `spec` names: a built-in name ("tiny", "ntu_xpose", ...) or
// a file. `source` gets the name errors should cite. UsageError naming the
// built-ins when `spec` is neither.
std::string GeneratorConfigText(const std::string& spec, std::string* source);

}  // namespace dsag::model
