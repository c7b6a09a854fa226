// Writes synthetic detections the way VIBE's demo writes vibe_output.pkl
// (PROTOCOL.md §2): joblib.dump of {track_id (int): {pred_cam (N,3) f32,
// orig_cam (N,4) f64 Fortran-ordered, verts (N,6890,3) f32, pose (N,72) f32
// SMPL axis-angle, betas (N,10) f32, joints3d (N,49,3) f32 SPIN order,
// joints2d None, joints2d_img_coord (N,49,2) f32, bboxes (N,4) f64
// [cx, cy, w, h], frame_ids (N,) int64}}, keys in that order.
//
// Tracks are what a tracker would make of the detections: one per person
// and run of frames, a new id after a gap of at least new_track_after_gap
// frames, ids 1, 2, ... in order of first appearance, and tracks shorter
// than min_track_frames dropped, as VIBE drops them (its MIN_NUM_FRAMES).
//
// Cameras as VIBE reports them: joints3d and the pose are in the camera's
// axes without translation; orig_cam = [sx, sy, tx, ty] is the weak
// perspective x_ndc = sx (X + tx), y_ndc = sy (Y + ty) in normalised image
// coordinates ([-1, 1] across the image), so the pelvis depth is
// Z = 2 F / (sx W) for a camera of focal F px and width W; pred_cam is the
// same camera in the crop (VIBE's convert_crop_cam_to_orig_img inverted).
// pose[:, 66:72] (SMPL's hand joints) is zero: smplh52 has fingers instead.
// verts is all zeros (no body model is available); with write_vertices off
// it has shape (N, 0, 3). VIBE writes the file uncompressed, 82 KB per frame
// for verts alone; joblib.compression = zlib (joblib.dump(compress=3)) keeps
// every shape and loads to the same object at about 1% of the size.
#pragma once

#include <cstdint>
#include <string>

#include "formats/pickle_writer.h"
#include "synth/corruption.h"

namespace dsag::synth {

struct VibeWriterOptions {
  // What VIBE's pinned joblib 0.14 wrote; Joblib12() for joblib >= 1.2.
  formats::JoblibWriteOptions joblib = formats::JoblibWriteOptions::Joblib014();
  int min_track_frames = 25;     // VIBE's MIN_NUM_FRAMES.
  int new_track_after_gap = 10;  // A person unseen this long comes back under a new id.
  double bbox_scale = 1.2;       // Square box around the projected joints, enlarged.
  bool write_vertices = true;    // verts with 6890 rows (zeros) or 0 rows.

  std::string Check() const;
};

// The object VIBE dumps for one video.
formats::PickleValue VibeOutput(const SynthObservation& observation,
                                const VibeWriterOptions& options);

// Writes `path` (vibe_output.pkl) for one video; returns its size in bytes.
// Throws InputError when it cannot be written.
int64_t WriteVibeVideo(const std::string& path, const SynthObservation& observation,
                       const VibeWriterOptions& options);

}  // namespace dsag::synth
