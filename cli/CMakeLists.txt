# cli/: the dsag front end and its two companions (see cli/main.cc and
# docs/DEVELOPING.md). A command lives in the executable that links only what
# it needs, so `dsag inspect` never loads libtorch or OpenCV's codecs.
add_library(dsag_cli_common STATIC common.cc companion.cc output_guard.cc canonical_options.cc)
target_link_libraries(dsag_cli_common PUBLIC
  dsag_compile_options dsag_core dsag_formats CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb spdlog::spdlog)

# dsag: the front end, the C++ runtime only (--help in about a millisecond).
add_executable(dsag main.cc companion.cc)
target_compile_definitions(dsag PRIVATE DSAG_CLI_ROLE=front)
target_link_libraries(dsag PRIVATE dsag_compile_options)

# dsag-core: no libtorch, no OpenCV.
add_executable(dsag-core main.cc inspect.cc topology.cc validate.cc synth.cc refine.cc metrics.cc metrics_score.cc prep.cc compare.cc export.cc import.cc)
target_compile_definitions(dsag-core PRIVATE DSAG_CLI_ROLE=core)
target_link_libraries(dsag-core PRIVATE
  dsag_cli_common dsag_core dsag_formats dsag_prep dsag_synth dsag_refine dsag_metrics)

# dsag-render: OpenCV (video and image codecs).
add_executable(dsag-render main.cc render.cc)
target_compile_definitions(dsag-render PRIVATE DSAG_CLI_ROLE=render)
target_link_libraries(dsag-render PRIVATE dsag_cli_common dsag_core dsag_formats dsag_render)

# dsag-torch: libtorch, and everything the whole-chain demo calls. Without
# libtorch (-DDSAG_WITH_TORCH=OFF, e.g. fuzzing builds) it is not built, and
# its commands say so.
add_dependencies(dsag dsag-core dsag-render)
if(DSAG_WITH_TORCH)
  add_executable(dsag-torch main.cc version.cc demo.cc classifier.cc generator.cc metrics.cc metrics_score.cc)
  target_compile_definitions(dsag-torch PRIVATE DSAG_CLI_ROLE=torch DSAG_WITH_TORCH=1)
  target_link_libraries(dsag-torch PRIVATE
    dsag_cli_common dsag_core dsag_formats dsag_prep dsag_synth dsag_refine dsag_classifier dsag_metrics
    dsag_model dsag_render)
  # `metrics score` runs in dsag-torch (the classifier); the others route it there.
  target_compile_definitions(dsag PRIVATE DSAG_TORCH_COMPANION=1)
  target_compile_definitions(dsag-core PRIVATE DSAG_TORCH_COMPANION=1)
  # Building dsag builds the companions: the front end is not whole without them.
  add_dependencies(dsag dsag-torch)
endif()
