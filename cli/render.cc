// dsag render: a sequence of a dataset as an MP4 or a contact-sheet PNG,
// optionally side by side with the same sequence (or one of its class) from another file.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <opencv2/core.hpp>
#include <cmath>
#include <optional>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "formats/dataset.h"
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

std::string Title(const formats::DatasetReader& r, const core::Sequence& q) {
  const bool known = q.label >= 0 && q.label < static_cast<int>(r.class_names().size());
  return (known ? r.class_names()[q.label] + "  " : "") + q.name;
}

}  // namespace

int RunRender(int argc, char** argv) {
  CLI::App app("Draw a sequence as an MP4 video or a contact-sheet PNG", "dsag render");
  CommonOptions common;
  std::string in, name, out, compare, size = "640x480";
  int64_t index = 0;
  int sheet = 8, columns = 4;
  double fps = 0;
  bool ortho = false, no_insets = false, no_grid = false;
  render::RenderOptions options;
  AddCommonOptions(&app, &common);
  app.add_option("--in", in, "Dataset or generated set (.h5)")->required();
  app.add_option("--index", index, "Sequence index");
  app.add_option("--name", name, "Sequence name (overrides --index)");
  app.add_option("--out", out, "Output .mp4 (video) or .png/.jpg (contact sheet)")->required();
  app.add_option("--sheet", sheet, "Frames on the contact sheet")->check(CLI::Range(1, 256));
  app.add_option("--columns", columns, "Contact-sheet columns")->check(CLI::Range(1, 64));
  app.add_option("--size", size, "Frame size WxH");
  app.add_option("--fps", fps, "Video frame rate (default: the sequence's)")->default_str("");
  app.add_option("--compare", compare, "Another .h5: its sequence of the same name (or class) beside it");
  std::string pair = "name";
  app.add_option("--pair", pair, "How --compare picks its sequence: name (the same sequence) or class")
      ->check(CLI::IsMember({"name", "class"}))
      ->capture_default_str();
  app.add_option("--yaw", options.camera.yaw_deg, "Camera yaw, degrees");
  app.add_option("--pitch", options.camera.pitch_deg, "Camera pitch, degrees");
  app.add_option("--up", options.camera.up, "Up axis of the data: y, -y or z");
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
    if (std::sscanf(size.c_str(), "%dx%d", &options.width, &options.height) != 2)
      throw core::UsageError("--size must look like 640x480, found '" + size + "'");
    options.camera.projection =
        ortho ? render::Projection::kOrthographic : render::Projection::kPerspective;
    options.finger_insets = !no_insets;
    options.grid = !no_grid;
    const formats::DatasetReader reader(in);
    const core::Sequence q = reader.ReadSequence(Select(reader, index, name));
    std::vector<core::Sequence> others;
    std::optional<formats::DatasetReader> other;
    if (!compare.empty()) {
      other.emplace(compare);
      others.push_back(other->ReadSequence(Partner(reader, q, *other, pair)));
    }
    std::vector<render::SequenceRenderer> renderers;
    renderers.emplace_back(reader.skeleton(), q, options, Title(reader, q));
    if (other)
      renderers.emplace_back(other->skeleton(), others[0], options, Title(*other, others[0]));
    const bool video = out.size() > 4 && out.substr(out.size() - 4) == ".mp4";
    if (video) {
      std::vector<const render::SequenceRenderer*> parts;
      for (const auto& r : renderers) parts.push_back(&r);
      render::WriteVideo(out, parts, fps > 0 ? fps : q.fps);
    } else {
      std::vector<cv::Mat> sheets;
      for (const auto& r : renderers) sheets.push_back(r.ContactSheet(sheet, columns));
      if (sheets.size() == 2 && sheets[0].rows != sheets[1].rows)
        throw core::UsageError(
            "--compare: sequences give sheets of different heights; use --sheet "
            "so both have the same number of rows");
      render::WriteImage(out, render::SideBySide(sheets));
    }
    nlohmann::ordered_json summary = {{"out", out},
                                      {"kind", video ? "video" : "contact_sheet"},
                                      {"sequence", q.name},
                                      {"frames", q.num_frames}};
    if (!others.empty()) summary["beside"] = {{"file", compare}, {"sequence", others[0].name}};
    PrintSummary(summary, json, "dsag render: wrote " + out);
    return kExitOk;
  });
}

}  // namespace dsag::cli
