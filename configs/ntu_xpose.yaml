# dsag prep: the NTU-Xpose dataset of the DSAG paper (WACV 2023), built from
# ExPose (--source expose, default here) or VIBE (--source vibe) outputs for
# NTU RGB+D 120. Every key of the prep pipeline is here with its default
# (prep/pipeline.h says why each is what it is); the test
# PrepOptionsTest.ShippedConfigLoads keeps this file loadable.

source: expose                 # expose | vibe
fps: 30.0                      # NTU RGB+D is filmed at 30 fps.
# The real camera (not the estimator's crop camera): Kinect v2 colour, with
# the principal point at the image centre. Metric roots are recovered with it.
camera:
  focal_px: 1050.0
  image_width: 1920
  image_height: 1080
expose:
  first_frame_number: 0        # Frame number of the first image (frames extracted with %06d from 1: 1).
splits: [cross_subject, cross_setup]   # PROTOCOL.md section 3.
# Where the rest skeleton of each actor comes from: posed_joints (inverse FK of
# the estimator's joints; ExPose), template (the built-in proportions scaled by
# the estimated height; VIBE, which reports no smplh52 joints), body_model
# (--body-model), or auto (posed_joints when joints are present, else template).
rest_offsets: auto
filters:
  min_frames: 30               # Shorter sequences are rejected (one second); also the frames two actors must share.
  max_frames: 20000            # Longer ones too: bounds what a file's frame numbers can make prep allocate.
  max_gap_frames: 45           # Longest run of frames an actor may be missing (before it appears and after it leaves count).
  max_bone_length_m: 1.0       # A longer rest bone is a broken estimate.
  max_outlier_fraction: 0.2    # Fraction of an actor's frames the estimator got grossly wrong.
  front_facing:
    # off | release | geometric | both. release: the DSAG release's rule,
    # keep (camera 3, replication 1) and (camera 2, replication 2);
    # geometric: the median angle between the body's forward direction and the
    # direction to the camera is at most max_angle_deg.
    mode: release
    release_views: [3, 1, 2, 2]  # (camera, replication) pairs kept by the release rule.
    max_angle_deg: 60.0
  contact:
    # Two-person sequences whose actors come closer than min_distance_m
    # (a low quantile over frames of the closest pair of joints) are rejected
    # as body contact; the class list below already leaves the contact classes
    # out, and this measure checks it against the data.
    enabled: true
    min_distance_m: 0.08
    quantile: 0.05
# keep: the classes whose keep flag is true; all: every class below (e.g. to
# measure the contact filter on the contact classes).
classes_select: keep
# NTU RGB+D 120's 120 actions. Kept: the 94 single-person classes and the 10
# two-person classes without body contact (each with the reason), 104
# contiguous labels in this order; source ids are kept in /classes/source_ids.
classes:
  - {id: 1, name: "drink water", actors: 1, contact: false, keep: true}
  - {id: 2, name: "eat meal/snack", actors: 1, contact: false, keep: true}
  - {id: 3, name: "brushing teeth", actors: 1, contact: false, keep: true}
  - {id: 4, name: "brushing hair", actors: 1, contact: false, keep: true}
  - {id: 5, name: "drop", actors: 1, contact: false, keep: true}
  - {id: 6, name: "pickup", actors: 1, contact: false, keep: true}
  - {id: 7, name: "throw", actors: 1, contact: false, keep: true}
  - {id: 8, name: "sitting down", actors: 1, contact: false, keep: true}
  - {id: 9, name: "standing up (from sitting position)", actors: 1, contact: false, keep: true}
  - {id: 10, name: "clapping", actors: 1, contact: false, keep: true}
  - {id: 11, name: "reading", actors: 1, contact: false, keep: true}
  - {id: 12, name: "writing", actors: 1, contact: false, keep: true}
  - {id: 13, name: "tear up paper", actors: 1, contact: false, keep: true}
  - {id: 14, name: "wear jacket", actors: 1, contact: false, keep: true}
  - {id: 15, name: "take off jacket", actors: 1, contact: false, keep: true}
  - {id: 16, name: "wear a shoe", actors: 1, contact: false, keep: true}
  - {id: 17, name: "take off a shoe", actors: 1, contact: false, keep: true}
  - {id: 18, name: "wear on glasses", actors: 1, contact: false, keep: true}
  - {id: 19, name: "take off glasses", actors: 1, contact: false, keep: true}
  - {id: 20, name: "put on a hat/cap", actors: 1, contact: false, keep: true}
  - {id: 21, name: "take off a hat/cap", actors: 1, contact: false, keep: true}
  - {id: 22, name: "cheer up", actors: 1, contact: false, keep: true}
  - {id: 23, name: "hand waving", actors: 1, contact: false, keep: true}
  - {id: 24, name: "kicking something", actors: 1, contact: false, keep: true}
  - {id: 25, name: "reach into pocket", actors: 1, contact: false, keep: true}
  - {id: 26, name: "hopping (one foot jumping)", actors: 1, contact: false, keep: true}
  - {id: 27, name: "jump up", actors: 1, contact: false, keep: true}
  - {id: 28, name: "make a phone call/answer phone", actors: 1, contact: false, keep: true}
  - {id: 29, name: "playing with phone/tablet", actors: 1, contact: false, keep: true}
  - {id: 30, name: "typing on a keyboard", actors: 1, contact: false, keep: true}
  - {id: 31, name: "pointing to something with finger", actors: 1, contact: false, keep: true}
  - {id: 32, name: "taking a selfie", actors: 1, contact: false, keep: true}
  - {id: 33, name: "check time (from watch)", actors: 1, contact: false, keep: true}
  - {id: 34, name: "rub two hands together", actors: 1, contact: false, keep: true}
  - {id: 35, name: "nod head/bow", actors: 1, contact: false, keep: true}
  - {id: 36, name: "shake head", actors: 1, contact: false, keep: true}
  - {id: 37, name: "wipe face", actors: 1, contact: false, keep: true}
  - {id: 38, name: "salute", actors: 1, contact: false, keep: true}
  - {id: 39, name: "put the palms together", actors: 1, contact: false, keep: true}
  - {id: 40, name: "cross hands in front (say stop)", actors: 1, contact: false, keep: true}
  - {id: 41, name: "sneeze/cough", actors: 1, contact: false, keep: true}
  - {id: 42, name: "staggering", actors: 1, contact: false, keep: true}
  - {id: 43, name: "falling", actors: 1, contact: false, keep: true}
  - {id: 44, name: "touch head (headache)", actors: 1, contact: false, keep: true}
  - {id: 45, name: "touch chest (stomachache/heart pain)", actors: 1, contact: false, keep: true}
  - {id: 46, name: "touch back (backache)", actors: 1, contact: false, keep: true}
  - {id: 47, name: "touch neck (neckache)", actors: 1, contact: false, keep: true}
  - {id: 48, name: "nausea or vomiting condition", actors: 1, contact: false, keep: true}
  - {id: 49, name: "use a fan (with hand or paper)/feeling warm", actors: 1, contact: false, keep: true}
  - {id: 50, name: "punching/slapping other person", actors: 2, contact: true, keep: false, note: "punch or slap lands on the other"}
  - {id: 51, name: "kicking other person", actors: 2, contact: true, keep: false, note: "kick lands on the other"}
  - {id: 52, name: "pushing other person", actors: 2, contact: true, keep: false, note: "hands on the other's chest"}
  - {id: 53, name: "pat on back of other person", actors: 2, contact: true, keep: false, note: "hand on the other's back"}
  - {id: 54, name: "point finger at the other person", actors: 2, contact: false, keep: true, note: "pointing happens at a distance"}
  - {id: 55, name: "hugging other person", actors: 2, contact: true, keep: false, note: "bodies embrace"}
  - {id: 56, name: "giving something to other person", actors: 2, contact: false, keep: true, note: "the object passes between the hands; the bodies stay apart"}
  - {id: 57, name: "touch other person's pocket", actors: 2, contact: true, keep: false, note: "hand in the other's pocket"}
  - {id: 58, name: "handshaking", actors: 2, contact: true, keep: false, note: "hands clasp"}
  - {id: 59, name: "walking towards each other", actors: 2, contact: false, keep: true, note: "the actors walk towards each other and stop short"}
  - {id: 60, name: "walking apart from each other", actors: 2, contact: false, keep: true, note: "the actors walk apart"}
  - {id: 61, name: "put on headphone", actors: 1, contact: false, keep: true}
  - {id: 62, name: "take off headphone", actors: 1, contact: false, keep: true}
  - {id: 63, name: "shoot at the basket", actors: 1, contact: false, keep: true}
  - {id: 64, name: "bounce ball", actors: 1, contact: false, keep: true}
  - {id: 65, name: "tennis bat swing", actors: 1, contact: false, keep: true}
  - {id: 66, name: "juggling table tennis balls", actors: 1, contact: false, keep: true}
  - {id: 67, name: "hush (quite)", actors: 1, contact: false, keep: true}
  - {id: 68, name: "flick hair", actors: 1, contact: false, keep: true}
  - {id: 69, name: "thumb up", actors: 1, contact: false, keep: true}
  - {id: 70, name: "thumb down", actors: 1, contact: false, keep: true}
  - {id: 71, name: "make ok sign", actors: 1, contact: false, keep: true}
  - {id: 72, name: "make victory sign", actors: 1, contact: false, keep: true}
  - {id: 73, name: "staple book", actors: 1, contact: false, keep: true}
  - {id: 74, name: "counting money", actors: 1, contact: false, keep: true}
  - {id: 75, name: "cutting nails", actors: 1, contact: false, keep: true}
  - {id: 76, name: "cutting paper (using scissors)", actors: 1, contact: false, keep: true}
  - {id: 77, name: "snapping fingers", actors: 1, contact: false, keep: true}
  - {id: 78, name: "open bottle", actors: 1, contact: false, keep: true}
  - {id: 79, name: "sniff (smell)", actors: 1, contact: false, keep: true}
  - {id: 80, name: "squat down", actors: 1, contact: false, keep: true}
  - {id: 81, name: "toss a coin", actors: 1, contact: false, keep: true}
  - {id: 82, name: "fold paper", actors: 1, contact: false, keep: true}
  - {id: 83, name: "ball up paper", actors: 1, contact: false, keep: true}
  - {id: 84, name: "play magic cube", actors: 1, contact: false, keep: true}
  - {id: 85, name: "apply cream on face", actors: 1, contact: false, keep: true}
  - {id: 86, name: "apply cream on hand back", actors: 1, contact: false, keep: true}
  - {id: 87, name: "put on bag", actors: 1, contact: false, keep: true}
  - {id: 88, name: "take off bag", actors: 1, contact: false, keep: true}
  - {id: 89, name: "put something into a bag", actors: 1, contact: false, keep: true}
  - {id: 90, name: "take something out of a bag", actors: 1, contact: false, keep: true}
  - {id: 91, name: "open a box", actors: 1, contact: false, keep: true}
  - {id: 92, name: "move heavy objects", actors: 1, contact: false, keep: true}
  - {id: 93, name: "shake fist", actors: 1, contact: false, keep: true}
  - {id: 94, name: "throw up cap/hat", actors: 1, contact: false, keep: true}
  - {id: 95, name: "hands up (both hands)", actors: 1, contact: false, keep: true}
  - {id: 96, name: "cross arms", actors: 1, contact: false, keep: true}
  - {id: 97, name: "arm circles", actors: 1, contact: false, keep: true}
  - {id: 98, name: "arm swings", actors: 1, contact: false, keep: true}
  - {id: 99, name: "running on the spot", actors: 1, contact: false, keep: true}
  - {id: 100, name: "butt kicks (kick backward)", actors: 1, contact: false, keep: true}
  - {id: 101, name: "cross toe touch", actors: 1, contact: false, keep: true}
  - {id: 102, name: "side kick", actors: 1, contact: false, keep: true}
  - {id: 103, name: "yawn", actors: 1, contact: false, keep: true}
  - {id: 104, name: "stretch oneself", actors: 1, contact: false, keep: true}
  - {id: 105, name: "blow nose", actors: 1, contact: false, keep: true}
  - {id: 106, name: "hit other person with something", actors: 2, contact: true, keep: false, note: "the object hits the other"}
  - {id: 107, name: "wield knife towards other person", actors: 2, contact: false, keep: true, note: "the knife is wielded towards the other, not touching"}
  - {id: 108, name: "knock over other person (hit with body)", actors: 2, contact: true, keep: false, note: "bodies collide"}
  - {id: 109, name: "grab other person's stuff", actors: 2, contact: true, keep: false, note: "hands grab the other's belongings"}
  - {id: 110, name: "shoot at other person with a gun", actors: 2, contact: false, keep: true, note: "shooting happens at a distance"}
  - {id: 111, name: "step on foot", actors: 2, contact: true, keep: false, note: "foot on the other's foot"}
  - {id: 112, name: "high-five", actors: 2, contact: true, keep: false, note: "hands meet"}
  - {id: 113, name: "cheers and drink", actors: 2, contact: false, keep: true, note: "only the glasses touch"}
  - {id: 114, name: "carry something with other person", actors: 2, contact: true, keep: false, note: "both hold one object, usually touching"}
  - {id: 115, name: "take a photo of other person", actors: 2, contact: false, keep: true, note: "the photo is taken from a distance"}
  - {id: 116, name: "follow other person", actors: 2, contact: false, keep: true, note: "one actor follows the other at a distance"}
  - {id: 117, name: "whisper in other person's ear", actors: 2, contact: true, keep: false, note: "mouth at the other's ear, usually touching"}
  - {id: 118, name: "exchange things with other person", actors: 2, contact: true, keep: false, note: "hands meet over the objects"}
  - {id: 119, name: "support somebody with hand", actors: 2, contact: true, keep: false, note: "hand holds the other"}
  - {id: 120, name: "finger-guessing game (playing rock-paper-scissors)", actors: 2, contact: false, keep: true, note: "the hands play side by side without touching"}
