// --up and --units: how a command that reads motion sets brings NumPy joints
// to metres with y up (core/canonical.h, docs/CLI.md "Canonical frame"). A
// dsag dataset is y up in metres by its schema and is read as it is.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <string>

#include "core/canonical.h"
#include "formats/motion_set.h"

namespace dsag::cli {

struct CanonicalOptions {
  std::string up = "auto";     // auto | y | -y | z | -z
  std::string units = "auto";  // auto | m | cm | mm
};

void AddCanonicalOptions(CLI::App* app, CanonicalOptions* options);

// Decides `set`'s frame and sets it (a dataset: the identity, "assumed");
// warns when a NumPy set's up axis could not be told and y was assumed.
// Returns what was set, for the report.
core::Canonical ApplyCanonical(formats::MotionSet* set, const CanonicalOptions& options);

// {"units", "units_how", "up", "up_how", "median_spread"} for reports.
nlohmann::ordered_json CanonicalJson(const core::Canonical& canonical);

}  // namespace dsag::cli
