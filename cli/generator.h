// What `dsag demo` shares with `dsag train`.
#pragma once

#include <string>
#include <vector>

#include "model/dsag_train.h"

namespace dsag::cli {

// RUN/loss.png: the total and every term (unweighted) per epoch, log scale.
void WriteLossChart(const std::string& path, const std::vector<model::EpochRow>& log);

}  // namespace dsag::cli
