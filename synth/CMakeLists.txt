# synth/: the synthetic NTU-style corpus: procedural actions, cameras,
# planted defects, and the writers of the real ExPose / VIBE file layouts
# (prep reads estimator outputs, synth writes them). It uses prep's NTU
# naming (prep/ntu.h) and its plain-file output.
dsag_library(synth
  SOURCES
    corpus.cc
    actions.cc
    corruption.cc
    landmarks.cc
    expose_writer.cc
    vibe_writer.cc
  DEPS
    dsag_core dsag_formats dsag_prep TBB::tbb)
