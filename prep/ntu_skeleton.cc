#include "prep/ntu_skeleton.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <string_view>

#include "core/error.h"
#include "formats/npy.h"

namespace dsag::prep {
namespace {

using core::InputError;

// Line-by-line reader with the 1-based line number for messages.
class Lines {
 public:
  Lines(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  // The next line's whitespace-separated fields; at least `min_fields`.
  const std::vector<std::string_view>& Next(size_t min_fields, const char* what) {
    fields_.clear();
    if (pos_ >= text_.size())
      Fail("expected " + std::string(what) + ", found the end of the file");
    const size_t end = std::min(text_.find('\n', pos_), text_.size());
    ++line_;
    std::string_view line(text_.data() + pos_, end - pos_);
    pos_ = end + 1;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && IsSpace(line[i])) ++i;
      const size_t start = i;
      while (i < line.size() && !IsSpace(line[i])) ++i;
      if (i > start) fields_.push_back(line.substr(start, i - start));
    }
    if (fields_.size() < min_fields) {
      Fail("expected " + std::string(what) + " (" + std::to_string(min_fields) + " values), found " +
           std::to_string(fields_.size()) + " value(s)");
    }
    return fields_;
  }

  int64_t Int(std::string_view field, const char* what) const {
    int64_t v = 0;
    const auto [p, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    if (ec != std::errc() || p != field.data() + field.size())
      Fail(std::string(what) + ": expected an integer, found " + core::QuoteForError(field));
    return v;
  }

  float Float(std::string_view field, const char* what) const {
    double v = 0;
    const auto [p, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    if (ec != std::errc() || p != field.data() + field.size() || !std::isfinite(v) ||
        std::abs(v) > 1e6)
      Fail(std::string(what) + ": expected a finite number, found " + core::QuoteForError(field));
    return static_cast<float>(v);
  }

  // Bytes left, to bound counts before allocating.
  size_t left() const { return pos_ >= text_.size() ? 0 : text_.size() - pos_; }
  bool AtEndIgnoringSpace() const {
    for (size_t i = pos_; i < text_.size(); ++i)
      if (!IsSpace(text_[i])) return false;
    return true;
  }

  [[noreturn]] void Fail(const std::string& message) const {
    throw InputError(source_, "line " + std::to_string(line_), message);
  }

 private:
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

  const std::string& text_;
  const std::string& source_;
  size_t pos_ = 0;
  int64_t line_ = 0;
  std::vector<std::string_view> fields_;
};

}  // namespace

KinectSkeletonFile ParseKinectSkeleton(const std::string& text, const std::string& source) {
  Lines lines(text, source);
  KinectSkeletonFile file;
  const int64_t frames = lines.Int(lines.Next(1, "the frame count")[0], "frame count");
  // Every frame takes at least two bytes ("0\n").
  if (frames < 0 || static_cast<uint64_t>(frames) > lines.left() / 2 + 1)
    lines.Fail("frame count " + std::to_string(frames) + " does not fit the " +
               std::to_string(lines.left()) + " bytes left");
  file.frames.resize(static_cast<size_t>(frames));
  for (int64_t f = 0; f < frames; ++f) {
    const int64_t bodies = lines.Int(lines.Next(1, "a body count")[0], "body count");
    if (bodies < 0 || bodies > kKinectMaxBodies)
      lines.Fail("body count " + std::to_string(bodies) + " of frame " + std::to_string(f + 1) +
                 " (Kinect v2 tracks 0 to " + std::to_string(kKinectMaxBodies) + ")");
    KinectFrame& frame = file.frames[static_cast<size_t>(f)];
    frame.bodies.resize(static_cast<size_t>(bodies));
    for (KinectBody& body : frame.bodies) {
      const auto& info = lines.Next(10, "a body line");
      body.body_id = std::string(info[0]);
      body.tracking_state = static_cast<int>(lines.Int(info[9], "body trackingState"));
      const int64_t joints = lines.Int(lines.Next(1, "the joint count")[0], "joint count");
      if (joints != kKinectJoints)
        lines.Fail("joint count " + std::to_string(joints) + " (a Kinect v2 body has " +
                   std::to_string(kKinectJoints) + ")");
      for (int j = 0; j < kKinectJoints; ++j) {
        const auto& v = lines.Next(12, "a joint line");
        for (int c = 0; c < 3; ++c) body.xyz[3 * j + c] = lines.Float(v[c], "joint x y z");
      }
    }
  }
  if (!lines.AtEndIgnoringSpace())
    lines.Fail("text after the last of the " + std::to_string(frames) + " frames");
  return file;
}

KinectSkeletonFile ReadKinectSkeleton(const std::string& path) {
  // The longest NTU clip is about 300 frames of two bodies: some 200 KB.
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kKinectMaxFileBytes)
    throw InputError(path, "", "a " + std::to_string(size) + "-byte .skeleton file (at most " +
                                   std::to_string(kKinectMaxFileBytes) + " accepted)");
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(path);
  return ParseKinectSkeleton(std::string(bytes.begin(), bytes.end()), path);
}

BodySelection SelectBodies(const KinectSkeletonFile& file, int count,
                           const BodySelectionOptions& options) {
  BodySelection out;
  std::map<std::string, size_t> index;  // body id -> position in `bodies`
  std::vector<SelectedBody> bodies;     // in order of first appearance
  for (size_t f = 0; f < file.frames.size(); ++f) {
    for (const KinectBody& b : file.frames[f].bodies) {
      auto [it, added] = index.emplace(b.body_id, bodies.size());
      if (added) bodies.push_back(SelectedBody{b.body_id, 0.0, {}, {}});
      SelectedBody& s = bodies[it->second];
      // A body listed twice in one frame keeps its first entry.
      if (!s.frames.empty() && s.frames.back() == static_cast<int>(f)) continue;
      s.frames.push_back(static_cast<int>(f));
      s.xyz.insert(s.xyz.end(), b.xyz.begin(), b.xyz.end());
    }
  }
  out.tracked_bodies = static_cast<int>(bodies.size());
  size_t longest = 0;
  for (const SelectedBody& b : bodies) longest = std::max(longest, b.frames.size());
  const size_t min_frames =
      std::min(static_cast<size_t>(std::max(options.min_body_frames, 0)), longest);
  std::vector<SelectedBody> kept;
  for (SelectedBody& b : bodies) {
    if (b.frames.size() < min_frames) {
      ++out.short_bodies;
      continue;
    }
    double motion = 0;
    const size_t n = b.xyz.size() / 3;
    for (int c = 0; c < 3; ++c) {
      double mean = 0, sq = 0;
      for (size_t i = 0; i < n; ++i) mean += b.xyz[3 * i + c];
      mean /= static_cast<double>(n);
      for (size_t i = 0; i < n; ++i) {
        const double d = b.xyz[3 * i + c] - mean;
        sq += d * d;
      }
      motion += std::sqrt(sq / static_cast<double>(n));  // NumPy's std (ddof 0)
    }
    b.motion = motion;
    kept.push_back(std::move(b));
  }
  std::stable_sort(kept.begin(), kept.end(), [](const SelectedBody& a, const SelectedBody& b) {
    return a.motion > b.motion;
  });
  if (count >= 0 && kept.size() > static_cast<size_t>(count)) kept.resize(static_cast<size_t>(count));
  out.bodies = std::move(kept);
  return out;
}

}  // namespace dsag::prep
