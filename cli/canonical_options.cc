#include "cli/canonical_options.h"

#include <spdlog/spdlog.h>

namespace dsag::cli {

void AddCanonicalOptions(CLI::App* app, CanonicalOptions* o) {
  app->add_option("--up", o->up,
                  "Up axis of NumPy joints: auto (detected from head and feet), y, -y, z or -z; "
                  "datasets are y up")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "y", "-y", "z", "-z"}));
  app->add_option("--units", o->units,
                  "Units of NumPy joints: auto (from the pose spread), m, cm or mm; datasets are metres")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "m", "cm", "mm"}));
}

core::Canonical ApplyCanonical(formats::MotionSet* set, const CanonicalOptions& o) {
  core::Canonical c;
  if (set->is_dataset()) {
    set->SetCanonical(c);
    return c;
  }
  const core::Skeleton skeleton = set->has_skeleton() ? set->skeleton() : core::Skeleton();
  set->SetCanonical(core::Canonical());  // measure the joints as stored
  c = core::DecideCanonical(
      skeleton, set->size(), [&](int64_t i, std::vector<float>* buffer) { return set->Joints(i, buffer); }, o.up,
      o.units, set->Describe());
  if (c.up_how == "assumed")
    spdlog::warn("{}: cannot tell the up axis ({}); taking y as up (give --up to say)", set->Describe(),
                 set->has_skeleton() ? "no sampled sequence has the head clearly above the feet"
                                     : "no topology has its joint count, so no head and feet are known");
  if (!c.IsIdentity())
    spdlog::info("{}: {} ({}), up {} ({}): turned to metres, y up", set->Describe(), c.units, c.units_how, c.up,
                 c.up_how);
  set->SetCanonical(c);
  return c;
}

nlohmann::ordered_json CanonicalJson(const core::Canonical& c) {
  nlohmann::ordered_json j = {{"units", c.units}, {"units_how", c.units_how}, {"up", c.up}, {"up_how", c.up_how}};
  if (c.spread > 0) j["median_spread"] = c.spread;
  return j;
}

}  // namespace dsag::cli
