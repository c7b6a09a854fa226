# refine/: the Ceres refinement of actor tracks (PROTOCOL.md §4) and the
# baseline smoothers it is compared with. The AutoDiff instantiations all sit
# in cost_functions.cc, the slowest file to compile.
dsag_library(refine
  SOURCES
    options.cc
    cost_functions.cc
    single_axis.cc
    track.cc
    baselines.cc
    refiner.cc
    evaluation.cc
    synthetic.cc
  DEPS
    dsag_core dsag_formats Ceres::ceres TBB::tbb)
