# dsag synth: the procedural NTU-style corpus (prep/synth.h). Every knob is
# listed with its default; `dsag synth --config FILE` loads any subset of
# them and command-line flags (--classes, --per-class, --seed,
# --joblib-variant) override the file. Unknown keys are errors.

corpus:
  classes: 20          # action classes, 1..120 (the first 20 cover every motion family)
  per_class: 12        # sequences per class
  seed: 0              # same seed -> same bytes, whatever the thread count
  fps: 30.0            # NTU's frame rate
  min_frames: 40       # durations are clamped to [min_frames, max_frames]
  max_frames: 300
  setups: 32           # setup ids drawn from 1..setups (cross-setup: even setups train)
  performers: 40       # performer ids drawn from 1..performers (cross-subject: NTU's training list)

variation:             # within-class variation, drawn per sequence
  speed_min: 0.8       # tempo factor range: frequencies and walking speed scale with it
  speed_max: 1.25
  amplitude_min: 0.8   # factor on the class's joint amplitudes
  amplitude_max: 1.2
  duration_jitter: 0.15  # duration factor in [1 - j, 1 + j] on top of the tempo
  height_mean_m: 1.7   # performer height, fixed per performer id (mean +- 3 sd kept)
  height_sd_m: 0.08
  start_pose_deg: 6.0  # sd of each body joint's start-pose offset (30% of it stays as posture)

camera:
  azimuths_deg: [-45.0, 0.0, 45.0]  # cameras 1, 2, 3 around the stage centre
  facing_camera: [3, 2]  # replication r faces camera facing_camera[r-1]: (C3,R1) and
                         # (C2,R2) are front views (the DSAG release rule), (C1,R1) a side view
  facing_jitter_deg: 8.0   # sd of the performers' facing around that camera
  distance_min_m: 3.0      # camera distance from the stage centre
  distance_max_m: 4.0
  height_min_m: 0.9        # camera height above the floor
  height_max_m: 1.4
  image_width: 1920        # Kinect v2 colour camera
  image_height: 1080
  focal_px: 1050.0         # the real camera's focal length in pixels
  side_view_deg: 60.0      # |view angle| at or above this is listed as a side_view defect

corruption:                # what an estimator gets wrong; every defect is listed in manifest.csv
  body_rotation_sigma_deg: 3.0    # per-frame noise on each body joint rotation
  finger_rotation_sigma_deg: 6.0  # per-frame noise on each finger joint rotation
  finger_twist_probability: 0.3   # tracks whose fingers also twist about their bones
  finger_twist_deg: 20.0          # twist amplitude (drawn in [0.5, 1] x this per track)
  root_sigma_m: 0.01              # root noise across the optical axis
  root_depth_sigma_m: 0.06        # root noise along it (monocular depth is worst)
  outlier_rate: 0.01              # fraction of detections that are outliers
  outlier_rotation_deg: 60.0      # an outlier turns 4 body joints this far
  outlier_root_m: 0.3             # and moves the root this far
  gap_probability: 0.3            # tracks with dropped detections
  gap_max_count: 2                # 1..gap_max_count gaps per such track
  gap_min_frames: 3
  gap_max_frames: 15
  spurious_probability: 0.2       # sequences with a bystander in the background
  spurious_min_frames: 15         # shortest bystander appearance
  spurious_depth_m: 2.0           # how far behind the stage centre it stands
  hand_swap_probability: 0.2      # tracks with one run of left/right hands exchanged
  hand_swap_min_frames: 5
  hand_swap_max_frames: 30
  shuffle_detections: true        # detections of a frame in random order, as a detector's

expose:                    # --format expose (prep/expose_writer.h)
  focal_length_px: 5000.0  # ExPose demo's --focal-length: its transl lives in that camera
  sensor_width_mm: 36      # ExPose demo's sensor_width
  bbox_scale: 1.2          # ExPose's dset_scale_factor
  deflate_level: 1         # zlib level: NumPy uses 6, same layout, 3x slower for 4% smaller files
  write_v_shaped: true     # a 0-d object array v_shaped, as some ExPose runs save it
  image_extension: .jpg    # image names: <video>_frame_<frame:06d><ext>

vibe:                      # --format vibe (prep/vibe_writer.h)
  joblib_variant: old      # old: protocol 3, unaligned (joblib 0.14, VIBE's pin); new: protocol 4, aligned
  compress: zlib           # none: VIBE's own uncompressed bytes (3.4 GB for the default corpus, verts
                           # being zeros); zlib/gzip: joblib.dump(compress=...), same object, ~100x smaller
  compress_level: 3        # joblib's level for compress=True
  min_track_frames: 25     # VIBE's MIN_NUM_FRAMES: shorter tracks are dropped
  new_track_after_gap: 10  # a person unseen this many frames returns under a new track id
  bbox_scale: 1.2          # square box around the projected joints
  write_vertices: true     # verts (N, 6890, 3) zeros; false: (N, 0, 3)
