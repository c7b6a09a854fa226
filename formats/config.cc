#include "formats/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace dsag::formats {
namespace {

using core::InputError;

template <typename T>
T Scalar(const YAML::Node& node, const std::string& source, const std::string& key,
         const char* expected) {
  if (!node.IsScalar()) throw InputError(source, key, std::string("expected ") + expected);
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(source, key,
                     std::string("expected ") + expected + ", found '" + node.Scalar() + "'");
  }
}

template <typename T>
std::vector<T> List(const YAML::Node& node, const std::string& source, const std::string& key,
                    const char* expected) {
  if (!node.IsSequence())
    throw InputError(source, key, std::string("expected a list of ") + expected);
  std::vector<T> out;
  for (size_t i = 0; i < node.size(); ++i)
    out.push_back(Scalar<T>(node[i], source, key + "[" + std::to_string(i) + "]", expected));
  return out;
}

ConfigBinder::Table Rows(const YAML::Node& node, const std::string& source,
                         const std::string& key) {
  if (!node.IsSequence()) throw InputError(source, key, "expected a list of mappings");
  ConfigBinder::Table out;
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string where = key + "[" + std::to_string(i) + "]";
    if (!node[i].IsMap()) throw InputError(source, where, "expected a mapping of scalars");
    std::map<std::string, std::string> row;
    for (auto it = node[i].begin(); it != node[i].end(); ++it) {
      const std::string name = it->first.as<std::string>();
      if (!it->second.IsScalar())
        throw InputError(source, where + "." + name, "expected a scalar value");
      if (!row.emplace(name, it->second.Scalar()).second)
        throw InputError(source, where + "." + name, "repeats");
    }
    out.push_back(std::move(row));
  }
  return out;
}

void Assign(const ConfigBinder::Target& target, const YAML::Node& node, const std::string& source,
            const std::string& key) {
  std::visit(
      [&](auto* field) {
        using F = std::remove_pointer_t<decltype(field)>;
        if constexpr (std::is_same_v<F, bool>) {
          *field = Scalar<bool>(node, source, key, "true or false");
        } else if constexpr (std::is_same_v<F, int>) {
          *field = Scalar<int>(node, source, key, "an integer");
        } else if constexpr (std::is_same_v<F, double>) {
          *field = Scalar<double>(node, source, key, "a number");
        } else if constexpr (std::is_same_v<F, std::string>) {
          *field = Scalar<std::string>(node, source, key, "a string");
        } else if constexpr (std::is_same_v<F, std::vector<int>>) {
          *field = List<int>(node, source, key, "integers");
        } else if constexpr (std::is_same_v<F, std::vector<double>>) {
          *field = List<double>(node, source, key, "numbers");
        } else if constexpr (std::is_same_v<F, std::vector<std::string>>) {
          *field = List<std::string>(node, source, key, "strings");
        } else {
          *field = Rows(node, source, key);
        }
      },
      target);
}

void EmitValue(YAML::Emitter& out, const ConfigBinder::Target& target) {
  std::visit(
      [&](auto* field) {
        using F = std::remove_pointer_t<decltype(field)>;
        if constexpr (std::is_same_v<F, double>) {
          out << YAML::Precision(17) << *field;
        } else if constexpr (std::is_same_v<F, std::vector<int>> ||
                             std::is_same_v<F, std::vector<double>> ||
                             std::is_same_v<F, std::vector<std::string>>) {
          out << YAML::Flow << YAML::BeginSeq;
          for (const auto& v : *field) out << v;
          out << YAML::EndSeq;
        } else if constexpr (std::is_same_v<F, ConfigBinder::Table>) {
          out << YAML::BeginSeq;
          for (const auto& row : *field) {
            out << YAML::Flow << YAML::BeginMap;
            for (const auto& [name, value] : row) out << YAML::Key << name << YAML::Value << value;
            out << YAML::EndMap;
          }
          out << YAML::EndSeq;
        } else {
          out << *field;
        }
      },
      target);
}

}  // namespace

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

void ConfigBinder::Bind(const std::string& bare_key, Target target, std::string help) {
  const std::string key = prefix_.empty() ? bare_key : prefix_ + "." + bare_key;
  if (index_.count(key)) throw core::UsageError("config key bound twice: " + key);
  index_[key] = entries_.size();
  entries_.push_back({key, target, std::move(help)});
}

std::vector<std::string> ConfigBinder::Keys() const {
  std::vector<std::string> keys;
  for (const auto& e : entries_) keys.push_back(e.key);
  return keys;
}

void ConfigBinder::LoadString(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "", std::string("malformed YAML: ") + e.what());
  }
  if (root.IsNull()) return;  // An empty file changes nothing.
  if (!root.IsMap()) throw InputError(source, "", "expected a mapping of keys at the top level");

  // Depth-first walk: a map whose dotted path is not itself bound is a section.
  std::vector<std::pair<std::string, YAML::Node>> stack = {{"", root}};
  while (!stack.empty()) {
    auto [prefix, node] = stack.back();
    stack.pop_back();
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string name = it->first.as<std::string>();
      const std::string key = prefix.empty() ? name : prefix + "." + name;
      auto found = index_.find(key);
      if (found != index_.end()) {
        Assign(entries_[found->second].target, it->second, source, key);
        continue;
      }
      const bool is_section =
          it->second.IsMap() && std::any_of(entries_.begin(), entries_.end(), [&](const Entry& e) {
            return e.key.rfind(key + ".", 0) == 0;
          });
      if (is_section) {
        stack.push_back({key, it->second});
        continue;
      }
      std::string closest;
      size_t best = std::numeric_limits<size_t>::max();
      for (const auto& e : entries_) {
        const size_t d = EditDistance(key, e.key);
        if (d < best) best = d, closest = e.key;
      }
      std::string message = "unknown key";
      if (!closest.empty() && best <= std::max<size_t>(2, key.size() / 3))
        message += " (did you mean '" + closest + "'?)";
      std::string known;
      for (const auto& e : entries_) known += (known.empty() ? "" : ", ") + e.key;
      throw InputError(source, key, message + "; known keys: " + known);
    }
  }
}

void ConfigBinder::LoadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot open config file");
  std::stringstream text;
  text << in.rdbuf();
  LoadString(text.str(), path);
}

void ConfigBinder::Set(const std::string& assignment, const std::string& source) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(source, assignment, "expected key=value");
  const std::string key = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw InputError(source, key, std::string("malformed value: ") + e.what());
  }
  // Nest the value under the key's parts, so LoadString walks it like a file.
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  YAML::Node node = value;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node parent(YAML::NodeType::Map);
    parent[*it] = node;
    node = parent;
  }
  YAML::Emitter out;
  out << node;
  LoadString(out.c_str(), source);
}

std::string ConfigBinder::Dump() const {
  // Rebuild the nesting from dotted keys so the output loads back unchanged.
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::vector<std::string> open;  // Currently open section path.
  for (const auto& e : entries_) {
    std::vector<std::string> parts;
    std::stringstream ss(e.key);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    while (open.size() > common) {
      out << YAML::EndMap;
      open.pop_back();
    }
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      out << YAML::Key << parts[i] << YAML::Value << YAML::BeginMap;
      open.push_back(parts[i]);
    }
    out << YAML::Key << parts.back() << YAML::Value;
    EmitValue(out, e.target);
    // yaml-cpp attaches a comment to the line it is emitted on: after the value.
    if (!e.help.empty()) out << YAML::Comment(e.help);
  }
  while (!open.empty()) {
    out << YAML::EndMap;
    open.pop_back();
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string YamlWithoutKey(const std::string& yaml, const std::string& key) {
  std::string out;
  size_t p = 0;
  while (p < yaml.size()) {
    size_t q = yaml.find('\n', p);
    if (q == std::string::npos) q = yaml.size();
    const std::string line = yaml.substr(p, q - p);
    if (line.rfind(key + ":", 0) != 0) out += line + "\n";
    p = q + 1;
  }
  return out;
}

}  // namespace dsag::formats
