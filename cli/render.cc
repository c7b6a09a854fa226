// dsag render: a sequence of a dataset as an MP4 or a contact-sheet PNG,
// optionally side by side with the same sequence (or one of its class) from another file.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <opencv2/core.hpp>
#include <cmath>
#include <optional>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "core/canonical.h"
#include "core/file_io.h"
#include "formats/dataset.h"
#include "formats/motion_set.h"
#include "render/gif_writer.h"
#include "render/renderer.h"

namespace dsag::cli {
namespace {

int64_t Select(const formats::DatasetReader& r, int64_t index, const std::string& name) {
  if (!name.empty()) {
    const int64_t i = r.IndexOf(name);
    if (i < 0) throw core::InputError(r.path(), "/sequences/name", "no sequence named " + name);
    return i;
  }
  if (index < 0 || index >= r.num_sequences())
    throw core::UsageError("--index " + std::to_string(index) + " outside [0, " +
                           std::to_string(r.num_sequences()) + ") of " + r.path());
  return index;
}

// The sequence of `other` to show beside `q` of `ref`: the one of the same
// name (--pair name, the default: truth beside its prep output), or the first
// of the same class (--pair class), matched by source id where both files
// know it, else by name.
int64_t Partner(const formats::DatasetReader& ref, const core::Sequence& q,
                const formats::DatasetReader& other, const std::string& pair) {
  if (pair == "name") {
    const int64_t i = other.IndexOf(q.name);
    if (i < 0)
      throw core::InputError(other.path(), "/sequences/name",
                             "no sequence named " + q.name +
                                 " (--pair class shows one of the same class instead)");
    return i;
  }
  const auto& names = ref.class_names();
  const auto& ids = ref.class_source_ids();
  if (q.label < 0 || q.label >= static_cast<int>(names.size()))
    throw core::InputError(ref.path(), "/sequences/label",
                           "sequence " + q.name + " has no class to pair by");
  const int id = q.label < static_cast<int>(ids.size()) ? ids[q.label] : -1;
  const auto& other_names = other.class_names();
  const auto& other_ids = other.class_source_ids();
  for (int64_t i = 0; i < other.num_sequences(); ++i) {
    const int l = other.metadata()[i].label;
    if (l < 0 || l >= static_cast<int>(other_names.size())) continue;
    const int oid = l < static_cast<int>(other_ids.size()) ? other_ids[l] : -1;
    if (id >= 0 && oid >= 0 ? id == oid : other_names[l] == names[q.label]) return i;
  }
  throw core::InputError(other.path(), "/classes",
                         "no sequence of class '" + names[q.label] + "' (source id " +
                             std::to_string(id) + ")");
}

std::string Title(const std::vector<std::string>& class_names, const core::Sequence& q) {
  const bool known = q.label >= 0 && q.label < static_cast<int>(class_names.size());
  return (known ? class_names[q.label] + "  " : "") + q.name;
}

// A NumPy generated set (joints .npy (N,T,J*3|J,3|P,J,3) [+ --labels,
// --lengths], or an .npz holding joints [, labels, lengths]): sequence
// `index` as a core::Sequence at `fps`, every frame valid.
struct NumpyPick {
  core::Skeleton skeleton;
  core::Sequence sequence;
};

NumpyPick PickFromNumpy(const formats::MotionSpec& spec, int64_t index, const std::string& topology,
                        double fps) {
  formats::MotionSet set = formats::MotionSet::Open(spec);
  if (!topology.empty()) set.SetSkeleton(core::SkeletonFromId(topology));
  if (index < 0 || index >= set.size())
    throw core::UsageError("--index " + std::to_string(index) + " outside [0, " +
                           std::to_string(set.size()) + ") of " + spec.path);
  NumpyPick out;
  out.skeleton = set.skeleton();  // names the file when J fits no topology (--topology)
  std::vector<float> buffer;
  const core::JointsView v = set.Joints(index, &buffer);
  core::Sequence& q = out.sequence;
  q.name = spec.path.substr(spec.path.find_last_of('/') + 1) + " #" + std::to_string(index);
  q.label = set.has_labels() ? set.label(index) : -1;
  q.num_frames = v.frames;
  q.fps = fps;
  const size_t per_frame = static_cast<size_t>(v.joints) * 3;
  for (int p = 0; p < v.actors; ++p) {
    core::ActorMotion a;
    a.joints.resize(per_frame * v.frames);
    for (int t = 0; t < v.frames; ++t)
      std::copy_n(v.data + (static_cast<size_t>(t) * v.actors + p) * per_frame, per_frame,
                  a.joints.begin() + t * per_frame);
    // An all-zero second slot is an absent actor (DSAG writes one-actor
    // sequences so), not a person at the origin.
    const bool empty = p > 0 && std::all_of(a.joints.begin(), a.joints.end(),
                                            [](float x) { return x == 0.0f; });
    if (empty) continue;
    a.valid.assign(v.frames, 1);
    q.actors.push_back(std::move(a));
  }
  return out;
}

std::string Extension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || path.find('/', dot) != std::string::npos) return "";
  std::string ext = path.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

int RunRender(int argc, char** argv) {
  CLI::App app("Draw a sequence as a video (MP4, GIF) or a contact sheet (PNG, SVG)", "dsag render");
  CommonOptions common;
  std::string in, name, out, compare, size = "640x480";
  int64_t index = 0;
  int sheet = 8, columns = 4;
  double fps = 0;
  bool ortho = false, no_insets = false, no_grid = false;
  render::RenderOptions options;
  AddCommonOptions(&app, &common);
  app.add_option("--in", in, "Dataset or generated set (.h5), or a NumPy joints .npy / .npz")
      ->required()
      ->check(CLI::ExistingFile);
  std::string labels, lengths, key, topology;
  app.add_option("--labels", labels, "NumPy input: labels (N,) .npy (for the title)")->check(CLI::ExistingFile);
  app.add_option("--lengths", lengths, "NumPy input: frame counts (N,) .npy")->check(CLI::ExistingFile);
  app.add_option("--key", key, "NumPy .npz: the joints member ('': joints, or its only member)");
  app.add_option("--topology", topology,
                 "NumPy input: smplh52, smplx55, smpl24, ntu25 or h36m32 ('': from J)");
  app.add_option("--index", index, "Sequence index");
  app.add_option("--name", name, "Sequence name (overrides --index)");
  app.add_option("--out", out,
                 "Output .mp4 (H.264 video), .gif (animation), .png/.jpg (contact sheet) or .svg "
                 "(vector contact sheet)")
      ->required();
  app.add_option("--sheet", sheet, "Frames on the contact sheet")->check(CLI::Range(1, 256));
  app.add_option("--columns", columns, "Contact-sheet columns")->check(CLI::Range(1, 64));
  app.add_option("--size", size, "Video frame size, or the contact sheet's tile size, WxH")
      ->capture_default_str();
  app.add_option("--fps", fps, "Video frame rate (default: the sequence's)")->default_str("");
  app.add_option("--compare", compare, "Another .h5: its sequence of the same name (or class) beside it");
  std::string pair = "name";
  app.add_option("--pair", pair, "How --compare picks its sequence: name (the same sequence) or class")
      ->check(CLI::IsMember({"name", "class"}))
      ->capture_default_str();
  app.add_option("--yaw", options.camera.yaw_deg, "Camera yaw, degrees");
  app.add_option("--pitch", options.camera.pitch_deg, "Camera pitch, degrees");
  // The same values as --up of the commands that read NumPy sets
  // (cli/canonical_options.h); render only turns its camera.
  std::string up = "auto";
  app.add_option("--up", up, "Up axis of the data: auto (told from head and feet, else y), y, -y, z or -z")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "y", "-y", "z", "-z"}));
  app.add_flag("--ortho", ortho, "Orthographic camera");
  app.add_flag("--no-insets", no_insets, "No magnified hands");
  app.add_flag("--no-grid", no_grid, "No ground grid");
  bool json = false;
  AddJsonFlag(&app, &json);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out"}}, {{in, "--in"}, {compare, "--compare"}});
    if (app.count("--fps") && !(std::isfinite(fps) && fps > 0 && fps <= 1000))
      throw core::UsageError("--fps: expected a frame rate in (0, 1000], found " +
                             std::to_string(fps));
    const std::string ext = Extension(out);
    if (ext != ".mp4" && ext != ".gif" && ext != ".svg" && ext != ".png" && ext != ".jpg" &&
        ext != ".jpeg")
      throw core::UsageError("--out " + out +
                             ": expected .mp4 (video), .gif (animation), .png / .jpg (contact "
                             "sheet) or .svg (vector contact sheet; --sheet 1 for one frame)");
    if (std::sscanf(size.c_str(), "%dx%d", &options.width, &options.height) != 2)
      throw core::UsageError("--size must look like 640x480, found '" + size + "'");
    options.camera.projection =
        ortho ? render::Projection::kOrthographic : render::Projection::kPerspective;
    options.finger_insets = !no_insets;
    options.grid = !no_grid;
    // The sequence to draw: a dataset's (by --name or --index) or a NumPy set's.
    core::Skeleton skeleton;
    core::Sequence q;
    std::vector<std::string> class_names;
    std::optional<formats::DatasetReader> reader;
    const bool numpy = formats::DetectMotionFile(in) != formats::MotionFileKind::kDataset;
    if (numpy) {
      if (!name.empty()) throw core::UsageError("--name selects a dataset's sequence; give --index for " + in);
      formats::MotionSpec spec;
      spec.path = in;
      spec.labels = labels;
      spec.lengths = lengths;
      spec.key = key;
      spec.role = "--in";
      spec.labels_optional = true;
      if (!app.count("--fps"))
        spdlog::info("{} holds no frame rate: the video plays at 30 fps (--fps sets it)", in);
      NumpyPick pick = PickFromNumpy(spec, index, topology, app.count("--fps") ? fps : 30.0);
      skeleton = std::move(pick.skeleton);
      q = std::move(pick.sequence);
    } else {
      if (!labels.empty() || !lengths.empty() || !key.empty() || !topology.empty())
        throw core::UsageError("--labels, --lengths, --key and --topology are for NumPy inputs; " +
                               in + " is a dataset");
      reader.emplace(in);
      q = reader->ReadSequence(Select(*reader, index, name));
      skeleton = reader->skeleton();
      class_names = reader->class_names();
    }
    std::vector<core::Sequence> others;
    std::optional<formats::DatasetReader> other;
    if (!compare.empty()) {
      if (!reader) throw core::UsageError("--compare pairs dataset sequences; --in " + in + " is NumPy");
      other.emplace(compare);
      others.push_back(other->ReadSequence(Partner(*reader, q, *other, pair)));
    }
    // Up axis: --up, else told from the data (core::DetectUpAxis), else y.
    options.camera.up = up;
    if (up == "auto") {
      const core::UpAxisGuess g = core::DetectUpAxis(skeleton, q);
      options.camera.up = g.axis.empty() ? "y" : g.axis;
      if (g.axis.empty())
        spdlog::warn("{}: cannot tell the up axis from the data (head not clearly above the feet); "
                     "drawing y up (--up sets it)", q.name);
      else if (g.axis != "y")
        spdlog::info("{}: up axis {} (the head is above the feet along it; --up overrides)", q.name,
                     g.axis);
    }
    std::vector<render::SequenceRenderer> renderers;
    renderers.reserve(2);
    renderers.emplace_back(skeleton, q, options, Title(class_names, q));
    if (other)
      renderers.emplace_back(other->skeleton(), others[0], options,
                             Title(other->class_names(), others[0]));
    const bool video = ext == ".mp4";
    std::string codec;
    std::vector<const render::SequenceRenderer*> parts;
    for (const auto& r : renderers) parts.push_back(&r);
    if (video) {
      codec = render::WriteVideo(out, parts, fps > 0 ? fps : q.fps);
    } else if (ext == ".gif") {
      // Every frame, side by side as in the video, the shorter holding its last.
      int frames = 0;
      for (const auto* r : parts) frames = std::max(frames, r->num_frames());
      std::vector<cv::Mat> images(frames), tiles(parts.size());
      for (int t = 0; t < frames; ++t) {
        for (size_t i = 0; i < parts.size(); ++i)
          parts[i]->RenderFrame(std::min(t, parts[i]->num_frames() - 1), &tiles[i]);
        images[t] = render::SideBySide(tiles);
      }
      render::WriteGif(out, images, fps > 0 ? fps : q.fps);
    } else if (ext == ".svg") {
      const std::string svg = render::SvgSheet(parts, sheet, columns);
      core::WriteFileAtomic(out, reinterpret_cast<const uint8_t*>(svg.data()), svg.size());
    } else {
      // --size is the tile size: each frame is drawn at it, unscaled.
      std::vector<cv::Mat> sheets;
      for (const auto& r : renderers) sheets.push_back(r.ContactSheet(sheet, columns, options.width));
      if (sheets.size() == 2 && sheets[0].rows != sheets[1].rows)
        throw core::UsageError(
            "--compare: sequences give sheets of different heights; use --sheet "
            "so both have the same number of rows");
      render::WriteImage(out, render::SideBySide(sheets));
    }
    nlohmann::ordered_json summary = {{"out", out},
                                      {"kind", video ? "video" : ext == ".gif" ? "animation" : ext == ".svg" ? "vector_contact_sheet" : "contact_sheet"},
                                      {"sequence", q.name},
                                      {"frames", q.num_frames},
                                      {"up", options.camera.up},
                                      {"size", size}};
    if (video) summary["codec"] = codec;
    if (!others.empty()) summary["beside"] = {{"file", compare}, {"sequence", others[0].name}};
    PrintSummary(summary, json, "dsag render: wrote " + out);
    return kExitOk;
  });
}

}  // namespace dsag::cli
