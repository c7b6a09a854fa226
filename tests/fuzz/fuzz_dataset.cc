// Fuzz target for the dataset file: arbitrary bytes opened as an in-memory
// HDF5 image and fully validated (metadata, index, every chunk). Bad input
// must come back as problems in the report, never as a crash, a leak or an
// unbounded allocation. After every input no HDF5 object may be left open
// (a leaked identifier would hold the file, invisible to LeakSanitizer).
//
// Seeds (corpus/fuzz_dataset/): tiny files written by formats::WriteDataset
// (smpl24 skeleton, one or two sequences of a few frames; an empty dataset; a
// generated set without rotations), copies damaged the ways the validator
// tests damage them (a flipped chunk byte, truncation, a frame_offset past
// /frames, a NaN, format_version 2, a label out of range), and regressions.
// Inputs that crash inside libhdf5 itself live in known_hdf5_crashes/.
#include <hdf5.h>

#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "formats/dataset.h"
#include "formats/hdf5_handle.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const dsag::formats::ValidationReport report =
        dsag::formats::ValidateDatasetImage(data, size, "fuzz-input");
    // A report must say ok exactly when it lists no problem.
    if (report.ok != report.problems.empty()) __builtin_trap();
  } catch (const dsag::core::InputError&) {
  }
  auto lock = dsag::formats::h5::Lock();
  if (H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) != 0) __builtin_trap();
  return 0;
}
