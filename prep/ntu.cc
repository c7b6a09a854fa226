#include "prep/ntu.h"

#include <filesystem>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"

#include <spdlog/spdlog.h>

namespace dsag::prep {
namespace {

using core::InputError;

bool ParseId(std::string_view text, char tag, int* out) {
  if (text.size() != 4 || text[0] != tag) return false;
  int v = 0;
  for (size_t i = 1; i < 4; ++i) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return false;
    v = v * 10 + (text[i] - '0');
  }
  *out = v;
  return true;
}

std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

// One CSV record (RFC 4180 quoting); false when a quoted field is not closed.
bool SplitCsv(const std::string& line, std::vector<std::string>* fields) {
  fields->clear();
  std::string field;
  bool quoted = false, was_quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"' && Trim(field).empty()) {
      quoted = was_quoted = true;
      field.clear();
    } else if (c == ',') {
      fields->push_back(was_quoted ? field : Trim(field));
      field.clear();
      was_quoted = false;
    } else {
      field += c;
    }
  }
  if (quoted) return false;
  fields->push_back(was_quoted ? field : Trim(field));
  return true;
}

int ParseInt(const std::string& text, const std::string& source, const std::string& field) {
  int v = 0;
  size_t used = 0;
  try {
    v = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size())
    throw InputError(source, field, "expected an integer, found '" + text + "'");
  return v;
}

bool ParseBool(const std::string& text, const std::string& source, const std::string& field) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "true" || t == "yes" || t == "1") return true;
  if (t == "false" || t == "no" || t == "0") return false;
  throw InputError(source, field, "expected true or false, found '" + text + "'");
}

}  // namespace

std::optional<NtuName> ParseNtuName(std::string_view name) {
  if (name.size() < 20) return std::nullopt;
  NtuName n;
  if (!ParseId(name.substr(0, 4), 'S', &n.setup) || !ParseId(name.substr(4, 4), 'C', &n.camera) ||
      !ParseId(name.substr(8, 4), 'P', &n.performer) ||
      !ParseId(name.substr(12, 4), 'R', &n.replication) ||
      !ParseId(name.substr(16, 4), 'A', &n.action))
    return std::nullopt;
  if (name.size() > 20 && std::isdigit(static_cast<unsigned char>(name[20]))) return std::nullopt;
  return n;
}

std::string FormatNtuName(const NtuName& n) {
  char text[32];
  std::snprintf(text, sizeof(text), "S%03dC%03dP%03dR%03dA%03d", n.setup, n.camera, n.performer,
                n.replication, n.action);
  return text;
}

bool IsNtuTrainingPerformer(int performer) {
  static const std::set<int> kTrain = {1,  2,  4,  5,  8,  9,  13, 14, 15, 16,  17, 18, 19, 25,
                                       27, 28, 31, 34, 35, 38, 45, 46, 47, 49,  50, 52, 53, 54,
                                       55, 56, 57, 58, 59, 70, 74, 78, 80, 81,  82, 83, 84, 85,
                                       86, 89, 91, 92, 93, 94, 95, 97, 98, 100, 103};
  return kTrain.count(performer) != 0;
}

std::map<std::string, uint8_t> NtuSplits(int setup, int performer,
                                         const std::vector<std::string>& names) {
  std::map<std::string, uint8_t> out;
  for (const std::string& name : names) {
    if (name == "cross_subject" && performer > 0)
      out[name] = IsNtuTrainingPerformer(performer) ? 0 : 1;
    else if (name == "cross_setup" && setup > 0)
      out[name] = setup % 2 == 0 ? 0 : 1;
  }
  return out;
}

void ClassTable::Load(const formats::ConfigBinder::Table& rows, const std::string& source) {
  classes.clear();
  std::set<int> ids;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    const std::string where = "classes[" + std::to_string(i) + "]";
    auto get = [&](const char* key, bool required) -> const std::string* {
      const auto it = row.find(key);
      if (it != row.end()) return &it->second;
      if (required) throw InputError(source, where + "." + key, "missing");
      return nullptr;
    };
    for (const auto& [key, value] : row)
      if (key != "id" && key != "name" && key != "actors" && key != "contact" && key != "keep" &&
          key != "note")
        throw InputError(source, where + "." + key,
                         "unknown field; expected id, name, actors, contact, keep, note");
    ActionClass c;
    c.source_id = ParseInt(*get("id", true), source, where + ".id");
    c.name = *get("name", true);
    if (const std::string* v = get("actors", false))
      c.actors = ParseInt(*v, source, where + ".actors");
    if (const std::string* v = get("contact", false))
      c.contact = ParseBool(*v, source, where + ".contact");
    if (const std::string* v = get("keep", false)) c.keep = ParseBool(*v, source, where + ".keep");
    if (const std::string* v = get("note", false)) c.note = *v;
    if (c.actors < 1 || c.actors > 2)
      throw InputError(source, where + ".actors",
                       "expected 1 or 2, found " + std::to_string(c.actors));
    if (!ids.insert(c.source_id).second)
      throw InputError(source, where + ".id", "id " + std::to_string(c.source_id) + " repeats");
    classes.push_back(std::move(c));
  }
}

std::string ClassTable::Check() const {
  if (select != "keep" && select != "all")
    return "classes_select must be keep or all, got '" + select + "'";
  if (Kept().empty()) return "no class is kept";
  std::set<std::string> names;
  for (const auto& c : classes)
    if (!names.insert(c.name).second) return "class name '" + c.name + "' repeats";
  return "";
}

std::vector<const ActionClass*> ClassTable::Kept() const {
  std::vector<const ActionClass*> out;
  for (const auto& c : classes)
    if (select == "all" || c.keep) out.push_back(&c);
  return out;
}

std::vector<const ActionClass*> ClassTable::Labelled() const {
  if (!label_every_class) return Kept();
  std::vector<const ActionClass*> out;
  for (const auto& c : classes) out.push_back(&c);
  return out;
}

int ClassTable::LabelOf(int source_id) const {
  int label = 0;
  for (const auto& c : classes) {
    const bool kept = select == "all" || c.keep;
    if (c.source_id == source_id) return kept ? label : -1;
    if (kept || label_every_class) ++label;
  }
  return -2;
}

int ClassTable::LabelOfName(const std::string& name) const {
  for (const auto& c : classes)
    if (c.name == name) return LabelOf(c.source_id);
  return -2;
}

const ActionClass* ClassTable::Find(int source_id) const {
  for (const auto& c : classes)
    if (c.source_id == source_id) return &c;
  return nullptr;
}

std::vector<ManifestEntry> ReadManifest(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path, "", "cannot open the manifest");
  std::stringstream text;
  text << file.rdbuf();
  return ParseManifest(text.str(), path);
}

std::vector<ManifestEntry> ParseManifest(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> header, fields;
  int number = 0;
  while (header.empty() && std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (Trim(line).empty()) continue;
    if (!SplitCsv(line, &header))
      throw InputError(path, "line " + std::to_string(number), "unterminated quoted field");
  }
  if (header.empty()) throw InputError(path, "", "empty manifest: expected a header line");
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < header.size(); ++i)
    if (!column.emplace(header[i], i).second)
      throw InputError(path, "header", "column '" + header[i] + "' repeats");
  if (!column.count("name")) throw InputError(path, "header", "missing column 'name'");
  if (!column.count("source_id") && !column.count("class_name"))
    throw InputError(path, "header", "missing column: expected source_id or class_name");

  std::vector<ManifestEntry> out;
  std::set<std::string> folders, names;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (Trim(line).empty()) continue;
    const std::string where = "line " + std::to_string(number);
    if (!SplitCsv(line, &fields)) throw InputError(path, where, "unterminated quoted field");
    if (fields.size() != header.size())
      throw InputError(path, where,
                       "expected " + std::to_string(header.size()) + " fields, found " +
                           std::to_string(fields.size()));
    auto get = [&](const std::string& key) -> const std::string* {
      const auto it = column.find(key);
      return it == column.end() ? nullptr : &fields[it->second];
    };
    ManifestEntry e;
    e.line = number;
    e.name = *get("name");
    if (e.name.empty()) throw InputError(path, where + ": name", "is empty");
    e.folder = get("folder") && !get("folder")->empty() ? *get("folder") : e.name;
    if (const std::string* v = get("source_id"); v && !v->empty())
      e.source_id = ParseInt(*v, path, where + ": source_id");
    if (const std::string* v = get("class_name")) e.class_name = *v;
    if (const std::string* v = get("label"); v && !v->empty())
      e.label = ParseInt(*v, path, where + ": label");
    if (const std::string* v = get("actors"); v && !v->empty())
      e.actors = ParseInt(*v, path, where + ": actors");
    if (e.source_id < 0 && e.class_name.empty())
      throw InputError(path, where, "has neither source_id nor class_name");
    if (const auto ntu = ParseNtuName(e.name)) {
      e.setup = ntu->setup, e.camera = ntu->camera, e.performer = ntu->performer,
      e.replication = ntu->replication;
    }
    const std::pair<const char*, int*> ids[] = {{"setup", &e.setup},
                                                {"camera", &e.camera},
                                                {"performer", &e.performer},
                                                {"replication", &e.replication}};
    for (const auto& [key, target] : ids)
      if (const std::string* v = get(key); v && !v->empty())
        *target = ParseInt(*v, path, where + ": " + key);
    for (const auto& [key, index] : column) {
      if (key.rfind("split_", 0) != 0 || key.size() == 6) continue;
      const std::string& v = fields[index];
      if (v.empty()) continue;
      if (v == "0" || v == "train")
        e.splits[key.substr(6)] = 0;
      else if (v == "1" || v == "test")
        e.splits[key.substr(6)] = 1;
      else
        throw InputError(path, where + ": " + key,
                         "expected 0, 1, train or test, found '" + v + "'");
    }
    if (!folders.insert(e.folder).second)
      throw InputError(path, where + ": folder", "'" + e.folder + "' repeats");
    if (!names.insert(e.name).second)
      throw InputError(path, where + ": name", "'" + e.name + "' repeats");
    out.push_back(std::move(e));
  }
  return out;
}

std::optional<ClassTable> ManifestClassTable(const std::vector<ManifestEntry>& entries,
                                             const ClassTable& config, const std::string& source) {
  if (entries.empty()) return std::nullopt;
  for (const ManifestEntry& e : entries)
    if (e.label < 0 || e.class_name.empty() || e.source_id < 0) return std::nullopt;
  std::map<int, const ManifestEntry*> first;  // label -> its first row
  std::map<int, int> actors;                  // label -> most actors of its rows
  for (const ManifestEntry& e : entries) {
    const auto [it, fresh] = first.emplace(e.label, &e);
    const ManifestEntry& f = *it->second;
    if (!fresh && (f.class_name != e.class_name || f.source_id != e.source_id))
      throw InputError(source, "line " + std::to_string(e.line),
                       "label " + std::to_string(e.label) + " is class '" + e.class_name +
                           "' (id " + std::to_string(e.source_id) + ") here but '" +
                           f.class_name + "' (id " + std::to_string(f.source_id) + ") on line " +
                           std::to_string(f.line));
    actors[e.label] = std::max(actors[e.label], e.actors);
  }
  ClassTable table;
  table.select = config.select;
  table.label_every_class = true;
  std::set<int> ids;
  int expected = 0;
  for (const auto& [label, e] : first) {
    if (label != expected)
      throw InputError(source, "label",
                       "labels must be 0..C-1 without gaps; label " + std::to_string(expected) +
                           " has no row");
    ++expected;
    if (!ids.insert(e->source_id).second)
      throw InputError(source, "line " + std::to_string(e->line),
                       "source_id " + std::to_string(e->source_id) + " names two labels");
    ActionClass c;
    c.source_id = e->source_id;
    c.name = e->class_name;
    c.keep = true;
    c.note = "from " + source;
    if (const ActionClass* known = config.Find(e->source_id)) {
      c.actors = known->actors;
      c.contact = known->contact;
      c.keep = known->keep;
    } else {
      c.actors = std::max(1, actors[label]);
    }
    table.classes.push_back(std::move(c));
  }
  return table;
}

std::string FindCorpusManifest(const std::string& input_root) {
  const std::filesystem::path p = std::filesystem::path(input_root) / "manifest.csv";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) return "";
  std::vector<ManifestEntry> entries;
  try {
    entries = ReadManifest(p.string());
  } catch (const InputError& e) {
    spdlog::warn("not using {} as the class table: {}", p.string(), e.what());
    return "";
  }
  return ManifestClassTable(entries, ClassTable(), p.string()) ? p.string() : "";
}

}  // namespace dsag::prep
