# prep/: estimator adapters, tracking, filters, the prep pipeline and the
# synth corpus (its generator, corruption model and ExPose/VIBE writers).

dsag_library(prep
  SOURCES
    file_output.cc
    synth.cc
    synth_actions.cc
    synth_corruption.cc
    synth_landmarks.cc
    expose_writer.cc
    vibe_writer.cc
    observation.cc
    expose_reader.cc
    vibe_reader.cc
    body_model.cc
    assignment.cc
    track.cc
    filters.cc
    ntu.cc
  DEPS
    dsag_core dsag_formats dsag_refine TBB::tbb)
