dsag_library(formats
  SOURCES
    npy.cc
    zip.cc
    hdf5_handle.cc
    dataset.cc
    dataset_validate.cc
    dataset_summary.cc
    split.cc
    motion_set.cc
    torch_state_dict.cc
    config.cc
    pickle_writer.cc
    pickle_reader.cc
    input_limits.cc
  DEPS
    dsag_core ZLIB::ZLIB ${HDF5_C_LIBRARIES} yaml-cpp)
target_include_directories(dsag_formats SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(dsag_formats PUBLIC ${HDF5_C_DEFINITIONS})
