// YAML configuration files bound onto plain option structs.
//
// A ConfigBinder maps dotted keys ("solver.max_iterations") onto fields of an
// options struct. Loading a document sets every key it names; a key that is
// not bound is an error naming the file, the key and the keys that would have
// been accepted (a typo must never be ignored silently). Dump() writes the
// effective configuration back as YAML, which commands store in their outputs.
#pragma once

#include <map>
#include <string>
#include <variant>
#include <vector>

namespace dsag::formats {

class ConfigBinder {
 public:
  // A list of flat maps of scalars (e.g. the class table of
  // configs/ntu_xpose.yaml), each value kept as its YAML text.
  using Table = std::vector<std::map<std::string, std::string>>;
  using Target = std::variant<bool*, int*, double*, std::string*, std::vector<int>*,
                              std::vector<double>*, std::vector<std::string>*, Table*>;

  // Binds `key` (dotted path; '.' separates nested maps) to `target`, which
  // must outlive the binder. `help` is a one-line description used by Dump().
  void Bind(const std::string& key, Target target, std::string help = "");
  // Puts every later Bind() under "<prefix>." (empty: top level), so an
  // options struct's own keys can live in a section of a larger config.
  void SetPrefix(std::string prefix) { prefix_ = std::move(prefix); }

  // Applies a YAML document. `source` names it in errors (usually the path).
  // Throws core::InputError for malformed YAML, an unknown key, or a value of
  // the wrong type.
  void LoadString(const std::string& yaml_text, const std::string& source);
  void LoadFile(const std::string& path);
  // Applies one "dotted.key=value" override (value in YAML flow syntax, e.g.
  // "0.5", "[1, 2]"), as a command line's --set gives it; errors name
  // `source` (e.g. "--set").
  void Set(const std::string& assignment, const std::string& source);

  // The effective configuration as YAML text, keys in binding order.
  std::string Dump() const;

  std::vector<std::string> Keys() const;

 private:
  struct Entry {
    std::string key;
    Target target;
    std::string help;
  };
  std::vector<Entry> entries_;
  std::map<std::string, size_t> index_;
  std::string prefix_;
};

// `yaml` (a Dump()) without the lines of top-level key `key`: what --resume
// compares, since a resumed run may go on for more epochs than planned.
std::string YamlWithoutKey(const std::string& yaml, const std::string& key);

// Edit distance between two keys, used to suggest the closest known key.
size_t EditDistance(const std::string& a, const std::string& b);

}  // namespace dsag::formats
