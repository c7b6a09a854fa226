// The built-in prep configuration: configs/ntu_xpose.yaml, compiled in at
// build time, so `dsag prep` works without a config file next to it.
#pragma once

namespace dsag::prep {

const char* DefaultPrepConfig();

}  // namespace dsag::prep
