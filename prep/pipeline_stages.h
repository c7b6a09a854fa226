// Internal to prep/pipeline*.cc: what the job listing (pipeline.cc) and the
// per-video stages (pipeline_video.cc) share.
#pragma once

#include <string>

#include "core/sequence.h"

namespace dsag::prep::internal {

// `v` with `digits` decimals, "n/a" when not finite (for reject details).
std::string Fixed(double v, int digits = 1);

// A reject whose name and detail, which quote folder names and paths (any
// bytes), are stored as UTF-8 (core::EscapeInvalidUtf8).
core::Reject MakeReject(const std::string& name, std::string reason, const std::string& detail);

// VIBE's output file in a video's folder.
inline constexpr char kVibeFile[] = "vibe_output.pkl";

}  // namespace dsag::prep::internal
