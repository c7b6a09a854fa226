// The action classes of the synthetic corpus and the clean motion of one
// performance (issue 3): parameterised full-body actions on the smplh52
// skeleton, in a world frame with +y up (metres, the rest template's axes).
//
// Every joint rotation is built from elementary rotations about fixed axes of
// the parent's frame, so each finger joint bends about one axis for a whole
// sequence (what refinement's single-axis finger term assumes) and the right
// side is the exact mirror of the left (axis (x, y, z) -> (x, -y, -z)).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace dsag::synth {

// Which motion a class performs; the parameters of SynthClass shape it.
enum class SynthMotion {
  // Single person, arm and leg primitives.
  kArmWave,    // Arm raised to the side, shoulder and elbow oscillating.
  kArmRaise,   // Arm(s) raised forward and lowered, repeatedly.
  kArmCircle,  // Shoulder circling (two axes in quadrature).
  kClap,       // Both arms forward, hands meeting and parting.
  kLegKick,    // Hip flexion pulses with knee extension.
  kSquat,      // Hips, knees and ankles flexing together, root lowering.
  kLegRaise,   // Hip abduction pulses.
  kBow,        // Spine flexion.
  kJump,       // Knee bend and root lift.
  // Single person, finger patterns with the hand raised in front.
  kFist,    // All fingers closing and opening.
  kPoint,   // Index extended, the others closed, arm forward.
  kCount,   // Fingers extending one after another.
  kSpread,  // Fingers abducting in the palm plane.
  kPinch,   // Thumb and index flexing towards each other.
  // Single person, locomotion with root motion.
  kWalkForward,
  kWalkBack,
  kTurn,
  kSidestep,
  // Two people.
  kApproach,      // Walking towards each other.
  kRetreat,       // Walking apart, backwards.
  kPointAtOther,  // Actor 1 points at actor 2.
  kSideBySide,    // Walking forward together.
  kHandshake,     // Right hands meet and shake (body contact).
  kPush,          // Actor 1's hands on actor 2's chest, actor 2 steps back (body contact).
};

std::string_view SynthMotionName(SynthMotion motion);

// One action class. The parameters are fixed per class; within-class
// variation comes from SynthPerformance.
struct SynthClass {
  std::string name;      // e.g. "arm_wave_right"; unique within a catalogue.
  int source_id = 0;     // NTU action id: the A in SsssCcccPpppRrrrAaaa.
  int num_actors = 1;    // 2 for the two-person classes.
  bool contact = false;  // The two actors touch (handshake- and push-like classes).
  SynthMotion motion = SynthMotion::kArmWave;
  int side = 1;                 // 0 left, 1 right, 2 both sides.
  double frequency_hz = 1.0;    // Main cycle frequency at speed 1.
  double amplitude_deg = 45.0;  // Main joint amplitude at amplitude factor 1.
  double secondary_deg = 20.0;  // Amplitude of the coupled joint (elbow, knee, ...).
  double phase_rad = 0.0;       // Phase of the coupled joint or the other side.
  double axis_tilt_rad = 0.0;   // Tilt of the main axis; makes same-motion classes differ.
  double duration_s = 4.0;      // Typical duration at speed 1.
};

// The first `count` classes of the built-in catalogue (count in [1, 120]).
// The first 20 cover every motion: arm and leg primitives, all five finger
// patterns, the four locomotion kinds and six two-person classes (two with
// contact); later classes are variants with their own joints, frequencies,
// amplitudes and phases. NTU ids come from the single-person ranges
// (A001-A049, A061-A105) and the two-person ranges (A050-A060, A106-A120),
// the two-person motions taking the NTU class they imitate where there is
// one (approach A059, retreat A060, handshake A058, push A052, point A054,
// side by side A116). The catalogue does not depend on the corpus seed.
// Throws UsageError outside [1, 120].
std::vector<SynthClass> MakeSynthClasses(int count);

// Within-class variation of one performance.
struct SynthPerformance {
  int num_frames = 120;
  double fps = 30.0;
  double speed = 1.0;      // Tempo factor: frequencies and walking speeds scale with it.
  double amplitude = 1.0;  // Factor on every class amplitude.
  double heights_m[2] = {1.70, 1.70};  // Standing height of each actor.
  // World yaw (about +y, radians) of the stage's forward direction: a single
  // actor faces it; two-person scenes are laid out across it.
  double stage_yaw_rad = 0.0;
  double phase_rad = 0.0;  // Start phase of the class cycle.
  // Per actor, 22 body joints x 3 axis-angle (radians): the start pose's
  // offset from the class's, fading to 30% of it over the first second
  // (what remains is the performer's posture).
  std::vector<double> start_pose[2];
};

// The clean motion of one actor.
struct SynthActorMotion {
  double height_m = 1.70;
  std::vector<double> rest_offsets;  // 52*3: core::RestOffsets(smplh52, height_m).
  std::vector<double> rotations;  // T*52*9 local rotations, row-major; the root's is in the world.
  std::vector<double> root;       // T*3 pelvis position in the world, metres (+y up, floor y = 0).
};

// The actors of one performance of `action` (1 or 2 of them). Throws
// UsageError when the performance is unusable (num_frames < 2, fps <= 0, a
// height outside [0.3, 3] m).
std::vector<SynthActorMotion> PerformSynthClass(const SynthClass& action,
                                                const SynthPerformance& performance);

// A bystander standing at `position` (x, z on the floor) facing world yaw
// `yaw_rad`, swaying and shifting its arms slowly; `seed` picks its posture.
SynthActorMotion PerformBystander(int num_frames, double fps, double height_m, double x, double z,
                                  double yaw_rad, uint64_t seed);

// Joint indices of smplh52 used by the generator and its tests.
namespace smplh52 {
inline constexpr int kPelvis = 0, kLeftHip = 1, kRightHip = 2, kSpine1 = 3, kLeftKnee = 4,
                     kRightKnee = 5, kSpine2 = 6, kLeftAnkle = 7, kRightAnkle = 8, kSpine3 = 9,
                     kLeftFoot = 10, kRightFoot = 11, kNeck = 12, kLeftCollar = 13,
                     kRightCollar = 14, kHead = 15, kLeftShoulder = 16, kRightShoulder = 17,
                     kLeftElbow = 18, kRightElbow = 19, kLeftWrist = 20, kRightWrist = 21;
// First finger joint of each hand (index1); a hand has index, middle, pinky,
// ring, thumb, three joints each.
inline constexpr int kLeftHandFirst = 22, kRightHandFirst = 37;
inline constexpr int kNumJoints = 52, kNumBodyJoints = 22;
}  // namespace smplh52

}  // namespace dsag::synth
