#include "formats/dataset_summary.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <set>
#include <sstream>

namespace dsag::formats {

DatasetSummary Summarize(const DatasetReader& reader) {
  DatasetSummary s;
  s.path = reader.path();
  s.skeleton = reader.skeleton().Id();
  s.num_joints = reader.skeleton().num_joints();
  s.num_sequences = reader.num_sequences();
  s.total_frames = reader.total_frames();
  s.max_actors = reader.max_actors();
  s.has_rotations = reader.has_rotations();
  s.provenance = reader.provenance();
  s.class_names = reader.class_names();
  s.class_source_ids = reader.class_source_ids();
  s.per_class.assign(s.class_names.size(), 0);

  std::vector<int64_t> lengths;
  std::set<std::string> columns;
  for (const auto& q : reader.metadata()) {
    lengths.push_back(q.num_frames);
    ++s.fps[q.fps];
    ++s.actors[static_cast<int>(q.actors.size())];
    if (q.label >= 0 && q.label < static_cast<int>(s.per_class.size())) ++s.per_class[q.label];
    for (const auto& [name, value] : q.splits) {
      auto& table = s.splits[name];
      table.resize(s.class_names.size(), {0, 0});
      if (q.label >= 0 && q.label < static_cast<int>(table.size()) && value <= 1)
        ++table[q.label][value];
    }
    for (const auto& [name, value] : q.columns) columns.insert(name);
  }
  s.columns.assign(columns.begin(), columns.end());
  if (!lengths.empty()) {
    std::sort(lengths.begin(), lengths.end());
    s.lengths.count = static_cast<int64_t>(lengths.size());
    s.lengths.min = lengths.front();
    s.lengths.max = lengths.back();
    double sum = 0;
    for (int64_t l : lengths) sum += static_cast<double>(l);
    s.lengths.mean = sum / lengths.size();
    const size_t n = lengths.size();
    s.lengths.median = n % 2 ? lengths[n / 2] : 0.5 * (lengths[n / 2 - 1] + lengths[n / 2]);
  }
  for (const auto& r : reader.rejects()) ++s.rejects_by_reason[r.reason];
  s.num_rejects = static_cast<int64_t>(reader.rejects().size());
  return s;
}

std::map<std::string, std::array<int64_t, 2>> SplitTotals(const DatasetSummary& s) {
  std::map<std::string, std::array<int64_t, 2>> out;
  for (const auto& [name, table] : s.splits) {
    std::array<int64_t, 2> t = {0, 0};
    for (const auto& row : table) {
      t[0] += row[0];
      t[1] += row[1];
    }
    out[name] = t;
  }
  return out;
}

std::string FpsKey(double fps) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.10g", fps);
  return text;
}

std::string FormatSummary(const DatasetSummary& s) {
  std::ostringstream o;
  char line[512];
  o << s.path << "\n";
  o << "  source       " << s.provenance.source << " (dsag " << s.provenance.dsag_version << ", "
    << s.provenance.git_sha << ", created " << s.provenance.created_utc << ")\n";
  if (!s.provenance.command_line.empty())
    o << "  command      " << s.provenance.command_line << "\n";
  o << "  skeleton     " << s.skeleton << " (" << s.num_joints << " joints)\n";
  o << "  sequences    " << s.num_sequences << ", frames " << s.total_frames << ", actor slots "
    << s.max_actors << (s.has_rotations ? ", with rotations" : ", joints only") << "\n";
  std::snprintf(line, sizeof(line), "  lengths      min %lld, median %.1f, mean %.1f, max %lld\n",
                static_cast<long long>(s.lengths.min), s.lengths.median, s.lengths.mean,
                static_cast<long long>(s.lengths.max));
  o << line;
  o << "  fps         ";
  for (const auto& [fps, n] : s.fps) o << " " << FpsKey(fps) << " (" << n << ")";
  o << "\n  actors      ";
  for (const auto& [p, n] : s.actors) o << " " << p << " (" << n << ")";
  o << "\n";
  if (!s.columns.empty()) {
    o << "  columns     ";
    for (const auto& c : s.columns) o << " " << c;
    o << "\n";
  }
  o << "  rejects      " << s.num_rejects;
  for (const auto& [reason, n] : s.rejects_by_reason) o << ", " << reason << " " << n;
  o << "\n\n";
  // Per-class table of the classes present, with train/test columns for
  // every split and a totals row; names are never cut.
  size_t width = 5;
  int64_t empty = 0;
  for (size_t c = 0; c < s.class_names.size(); ++c) {
    if (s.per_class[c] == 0) {
      ++empty;
      continue;
    }
    width = std::max(width, s.class_names[c].size());
  }
  const int w = static_cast<int>(width);
  std::snprintf(line, sizeof(line), "  %5s %6s  %-*s %7s", "label", "source", w, "class", "total");
  o << line;
  for (const auto& [name, table] : s.splits) {
    std::snprintf(line, sizeof(line), " %11s", (name + ":tr/te").c_str());
    o << line;
  }
  o << "\n";
  for (size_t c = 0; c < s.class_names.size(); ++c) {
    if (s.per_class[c] == 0) continue;
    std::snprintf(line, sizeof(line), "  %5zu %6d  ", c,
                  c < s.class_source_ids.size() ? s.class_source_ids[c] : -1);
    o << line << s.class_names[c] << std::string(width - s.class_names[c].size(), ' ');
    std::snprintf(line, sizeof(line), " %7lld", static_cast<long long>(s.per_class[c]));
    o << line;
    for (const auto& [name, table] : s.splits) {
      std::snprintf(line, sizeof(line), " %5lld/%-5lld", static_cast<long long>(table[c][0]),
                    static_cast<long long>(table[c][1]));
      o << line;
    }
    o << "\n";
  }
  std::snprintf(line, sizeof(line), "  %5s %6s  %-*s %7lld", "", "", w, "total",
                static_cast<long long>(s.num_sequences));
  o << line;
  for (const auto& [name, totals] : SplitTotals(s)) {
    std::snprintf(line, sizeof(line), " %5lld/%-5lld", static_cast<long long>(totals[0]),
                  static_cast<long long>(totals[1]));
    o << line;
  }
  o << "\n";
  if (empty > 0)
    o << "  (" << empty << " of the " << s.class_names.size()
      << " classes of the class table have no sequence and are not listed)\n";
  return o.str();
}

}  // namespace dsag::formats
