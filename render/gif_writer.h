// Animated GIFs (giflib): small loops for READMEs and issues.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dsag::render {

// Writes `frames` (CV_8UC3 BGR, one size) as a looping GIF at `fps` (the
// delay is whole hundredths of a second, at least 2, as browsers demand),
// each frame with its own 256-colour palette (giflib's median cut),
// atomically. Throws InputError for no frames or frames of different sizes,
// EnvironmentError when the disk is full.
void WriteGif(const std::string& path, const std::vector<cv::Mat>& frames, double fps);

}  // namespace dsag::render
