find_package(benchmark REQUIRED)

# Skeleton renderer frames/s at 640x480 (render/).
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE dsag_render dsag_core benchmark::benchmark)

# NPY/NPZ read throughput (formats/npy.h).
add_executable(npz_read_bench npz_read_bench.cc)
target_link_libraries(npz_read_bench PRIVATE dsag_formats benchmark::benchmark)

# MMD-A + MMD-S timing and peak RSS (metrics/); bench/mmd_vs_numpy.py runs it
# side by side with the NumPy reference formulation.
add_executable(mmd_bench mmd_bench.cc)
target_link_libraries(mmd_bench PRIVATE dsag_compile_options dsag_metrics benchmark::benchmark
                      nlohmann_json::nlohmann_json)

# Dataset file read throughput (formats/dataset.h); bench/dataset_read_vs_h5py.sh
# runs it side by side with h5py on a >= 1 GB file.
add_executable(dataset_read_bench dataset_read_bench.cc)
target_link_libraries(dataset_read_bench PRIVATE dsag_formats benchmark::benchmark)

# Refinement frames/s per core and thread scaling; `refine_bench --quality`
# prints the raw / savgol / one-euro / ceres table (refine/).
add_executable(refine_bench refine_bench.cc)
target_link_libraries(refine_bench PRIVATE dsag_refine dsag_prep dsag_synth benchmark::benchmark)

# Classifier features / training throughput (classifier/);
# bench/classifier_vs_pytorch.sh runs it beside PyTorch eager.
if(DSAG_WITH_TORCH)
  add_executable(classifier_bench classifier_bench.cc)
  target_link_libraries(classifier_bench PRIVATE dsag_compile_options dsag_classifier dsag_model)
endif()

# `metrics score` at the paper's scale, part by part (metrics/score.h);
# bench/score_scale.sh adds the classifier's share and the reference route.
add_executable(score_bench score_bench.cc)
target_link_libraries(score_bench PRIVATE dsag_compile_options dsag_metrics TBB::tbb
                      nlohmann_json::nlohmann_json)

# DSAG generator training / sampling throughput (model/);
# bench/dsag_train_vs_pytorch.sh runs it beside PyTorch eager.
if(DSAG_WITH_TORCH)
  add_executable(dsag_train_bench dsag_train_bench.cc)
  target_link_libraries(dsag_train_bench PRIVATE dsag_compile_options dsag_model dsag_model_base)
endif()
