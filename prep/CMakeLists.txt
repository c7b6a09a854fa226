# prep/: estimator and dataset adapters (ExPose, VIBE, the dsag import
# sources), tracking, filters, the prep pipeline, shard/merge, exporters.
# The synthetic corpus that writes estimator files lives in synth/.

# The built-in prep config is configs/ntu_xpose.yaml, compiled in.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/configs/ntu_xpose.yaml)
file(READ ${CMAKE_SOURCE_DIR}/configs/ntu_xpose.yaml DSAG_NTU_XPOSE_YAML)
configure_file(default_config.cc.in ${CMAKE_CURRENT_BINARY_DIR}/default_config.cc @ONLY)

dsag_library(prep
  SOURCES
    file_output.cc
    observation.cc
    expose_reader.cc
    vibe_reader.cc
    body_model.cc
    assignment.cc
    track.cc
    filters.cc
    ntu.cc
    pipeline.cc
    pipeline_video.cc
    compare.cc
    export.cc
    ntu_skeleton.cc
    import.cc
    import_ntu.cc
    import_amass.cc
    import_humanact12.cc
    import_h36m.cc
    import_uestc.cc
    babel.cc
    ${CMAKE_CURRENT_BINARY_DIR}/default_config.cc
  DEPS
    dsag_core dsag_formats dsag_refine TBB::tbb nlohmann_json::nlohmann_json)
