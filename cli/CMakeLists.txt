add_executable(dsag
  main.cc
  common.cc
  version.cc
  inspect.cc
  validate.cc
  demo.cc
  synth.cc
  refine.cc
  render.cc
  metrics.cc
  prep.cc
  compare.cc)
target_link_libraries(dsag PRIVATE
  dsag_core dsag_formats dsag_prep dsag_refine dsag_classifier dsag_metrics dsag_model dsag_render
  CLI11::CLI11 nlohmann_json::nlohmann_json)
if(DSAG_WITH_TORCH)
  target_compile_definitions(dsag PRIVATE DSAG_WITH_TORCH=1)
endif()
