// The camera and the estimator-like corruption of the synthetic corpus: what
// an ExPose- or VIBE-like estimator would report, per detection, for the clean
// motion of synth_actions.h, and the list of every defect planted on the way
// (so that the prep filters can be scored against it).
//
// Frames: the world has +y up (floor y = 0); a camera frame is OpenCV's (x
// right, y down, z along the optical axis), x_cam = camera_from_world *
// (x_world - camera_position). Estimates are in the camera frame like the
// real estimators': the root's local rotation (global orient) is
// camera_from_world * R_root_world and joint positions are in camera axes
// relative to the pelvis, with the pelvis position itself in `transl`.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "synth/actions.h"

namespace dsag::synth {

// The scene's cameras (NTU-like: three cameras around the performers).
struct SynthCameraOptions {
  // Horizontal angle of cameras 1, 2, 3 around the stage centre, degrees.
  std::vector<double> azimuths_deg = {-45.0, 0.0, 45.0};
  // In replication r (1-based) performers face camera facing_camera[r - 1]:
  // (camera 3, replication 1) and (camera 2, replication 2) are then the
  // front views, the DSAG release's front-facing rule, and (camera 1,
  // replication 1) is a side view.
  std::vector<int> facing_camera = {3, 2};
  double facing_jitter_deg = 8.0;  // sd of the performers' facing around that.
  double distance_min_m = 3.0;     // Camera distance from the stage centre, drawn per sequence.
  double distance_max_m = 4.0;
  double height_min_m = 0.9;  // Camera height above the floor.
  double height_max_m = 1.4;
  int image_width = 1920;  // Kinect v2 colour camera.
  int image_height = 1080;
  double focal_px = 1050.0;
  // A sequence whose view angle (between the performers' facing and the
  // direction to the camera) is at least this is listed as "side_view".
  double side_view_deg = 60.0;

  std::string Check() const;
};

struct SynthCorruptionOptions {
  double body_rotation_sigma_deg = 3.0;    // Per-frame noise on every body joint's rotation.
  double finger_rotation_sigma_deg = 6.0;  // Per-frame noise on every finger joint's rotation.
  // Off-axis finger twist: in this fraction of the actor tracks every finger
  // joint also turns about its own bone by up to finger_twist_deg, varying
  // slowly, so the rotation axis wanders (what the single-axis term removes).
  double finger_twist_probability = 0.3;
  double finger_twist_deg = 20.0;
  double root_sigma_m = 0.01;        // Per-frame root noise across the optical axis.
  double root_depth_sigma_m = 0.06;  // Along it: monocular depth is the worst estimate.
  // Outlier detections: a wrong estimate of several body joints and the root.
  double outlier_rate = 0.01;  // Fraction of the detections.
  double outlier_rotation_deg = 60.0;
  double outlier_root_m = 0.3;
  // Dropped detections: in this fraction of the actor tracks, 1..gap_max_count
  // runs of gap_min_frames..gap_max_frames frames are missing.
  double gap_probability = 0.3;
  int gap_max_count = 2;
  int gap_min_frames = 3;
  int gap_max_frames = 15;
  // Spurious people: in this fraction of the sequences a bystander stands
  // spurious_depth_m behind the performers for at least spurious_min_frames.
  double spurious_probability = 0.2;
  int spurious_min_frames = 15;
  double spurious_depth_m = 2.0;
  // Left/right hand swaps: in this fraction of the actor tracks one run of
  // hand_swap_min_frames..hand_swap_max_frames frames reports each hand's
  // fingers as the other's (mirrored), as a hand detector mixing them up.
  double hand_swap_probability = 0.2;
  int hand_swap_min_frames = 5;
  int hand_swap_max_frames = 30;
  // Detections of a frame come in random order, as from a detector; off:
  // actors first, in actor order.
  bool shuffle_detections = true;

  std::string Check() const;
};

// One camera of one sequence.
struct SynthCamera {
  std::array<double, 9> camera_from_world{};  // Row-major rotation, world -> camera axes.
  std::array<double, 3> position{};           // Camera centre in the world, metres.
  int image_width = 1920;
  int image_height = 1080;
  double focal_px = 1050.0;     // Principal point at the image centre, no distortion.
  double view_angle_deg = 0.0;  // Signed angle from the performers' facing to the camera.
};

// A camera of the scene at `azimuth_deg` around the stage centre, `distance`
// away and `height` above the floor, looking level-ish at the stage centre
// (1 m above the floor).
SynthCamera MakeSynthCamera(double azimuth_deg, double distance_m, double height_m,
                            const SynthCameraOptions& options);

// One planted defect. kind: "side_view" (person -1: the whole sequence;
// value: view angle, degrees), "gap" (missing detections), "outlier" (one
// frame), "hand_swap", "finger_twist" (value: amplitude, degrees),
// "spurious" (person: index of the bystander among the people, i.e. after
// the actors). Frames are inclusive.
struct SynthDefect {
  std::string kind;
  int person = -1;
  int first_frame = 0;
  int last_frame = 0;
  double value = 0.0;
};

// Who a detection belongs to: the actors of the sequence first, then any
// bystanders.
struct SynthPerson {
  bool bystander = false;
  double height_m = 1.70;
  std::vector<double> rest_offsets;  // 55*3 SMPL-X rest offsets (template at height_m).
  std::array<float, 10> betas{};     // A code of the height, not SMPL-X shape coefficients.
};

// What the estimator reports for one person in one frame.
struct SynthDetection {
  int frame = 0;
  int person = 0;                       // Index into SynthObservation::people.
  std::vector<float> rotations;         // 55*9 local SMPL-X rotations; root in camera axes.
  std::vector<float> global_rotations;  // 55*9 from forward kinematics.
  std::vector<float> joints;            // 55*3 camera axes, relative to the pelvis.
  std::array<double, 3> transl{};       // Pelvis in the camera frame, metres.
  bool outlier = false;
};

struct SynthObservation {
  SynthCamera camera;
  int num_frames = 0;
  double fps = 30.0;
  std::vector<SynthPerson> people;
  std::vector<SynthDetection> detections;  // By frame; within a frame in detector order.
  std::vector<SynthDefect> defects;        // Sorted by kind, person, first frame.
};

// Estimates of the clean `actors` seen by `camera`, with the defects of
// `options` drawn from `seed`; a bystander stands behind the stage centre
// (the world origin) as seen from the camera. A sequence whose
// |camera.view_angle_deg| is at least `side_view_deg` gets a "side_view"
// defect. Deterministic in its arguments. Throws UsageError for invalid
// options.
SynthObservation ObserveSynthSequence(const std::vector<SynthActorMotion>& actors,
                                      const SynthCamera& camera, double fps,
                                      const SynthCorruptionOptions& options, double side_view_deg,
                                      uint64_t seed);

// SMPL-X (55) index of each smplh52 joint: [0..21] + [25..54].
int SmplxFromSmplh52(int joint);

// Projects a camera-frame point to pixels (x right, y down).
std::array<double, 2> ProjectToImage(const SynthCamera& camera, const double* point_in_camera);

}  // namespace dsag::synth
