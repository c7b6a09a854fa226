# classifier/: the built-in skeleton classifier. graph, arch and input are
# plain C++ (commands and metrics use them without libtorch); the networks,
# training and checkpoints need libtorch.
dsag_library(classifier_base SOURCES graph.cc arch.cc input.cc DEPS dsag_core)
if(DSAG_WITH_TORCH)
  dsag_library(classifier
    SOURCES ctrgcn.cc a2m_gru.cc checkpoint.cc data.cc train.cc extractor.cc distributed.cc
    DEPS dsag_classifier_base dsag_core dsag_formats TBB::tbb nlohmann_json::nlohmann_json
         ${TORCH_LIBRARIES})
  target_precompile_headers(dsag_classifier PRIVATE <torch/torch.h>)
  # ATen's parallel_for is inline OpenMP: without -fopenmp here the fused
  # kernels' ranges run on one thread (classifier/parallel.h refuses that).
  target_link_libraries(dsag_classifier PRIVATE OpenMP::OpenMP_CXX)
  # The fused GRU's gate loop (a2m_gru.cc) vectorises at -O3 with
  # -fno-trapping-math (its clamps are selects then; results are unchanged).
  set_source_files_properties(a2m_gru.cc PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
  # Data-parallel training (distributed.cc): c10d's Gloo engine, when found.
  if(DSAG_WITH_GLOO)
    target_link_libraries(dsag_classifier PRIVATE gloo)
    target_compile_definitions(dsag_classifier PRIVATE DSAG_WITH_GLOO=1)
  endif()
  # The eval path's batched small matrix products call OpenBLAS directly.
  find_path(DSAG_OPENBLAS_INCLUDE_DIR cblas.h
            PATH_SUFFIXES openblas-pthread openblas x86_64-linux-gnu/openblas-pthread REQUIRED)
  find_library(DSAG_OPENBLAS_LIBRARY NAMES openblas REQUIRED)
  target_include_directories(dsag_classifier SYSTEM PRIVATE ${DSAG_OPENBLAS_INCLUDE_DIR})
  target_link_libraries(dsag_classifier PUBLIC ${DSAG_OPENBLAS_LIBRARY})
else()
  add_library(dsag_classifier INTERFACE)
  target_link_libraries(dsag_classifier INTERFACE dsag_classifier_base)
endif()
