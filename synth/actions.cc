#include "synth/actions.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <string>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/skeleton.h"
#include "synth/random.h"

namespace dsag::synth {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using namespace smplh52;

constexpr double kDeg = M_PI / 180.0;
// Seed of the class catalogue: classes are the same in every corpus.
constexpr uint64_t kCatalogueSeed = 0x5eed0c1a55e5ULL;

Matrix3d Rot(const Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// The right side's axis for a left-side axis: mirror in x of a pseudovector.
Vector3d Mirror(const Vector3d& a) { return {a.x(), -a.y(), -a.z()}; }

double Smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Minimum-jerk profile from 0 to 1 over u in [0, 1].
double MinJerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

// 0 at phase 0, 1 at phase pi: a smooth raise-and-lower pulse.
double Pulse(double phase) { return 0.5 - 0.5 * std::cos(phase); }

const Vector3d kX(1, 0, 0), kY(0, 1, 0), kZ(0, 0, 1);

// One frame of an actor: local rotations, root position and yaw.
struct Frame {
  std::array<Matrix3d, kNumJoints> R;
  Vector3d root = Vector3d::Zero();

  Frame() { R.fill(Matrix3d::Identity()); }

  // Rotation about `axis` of the parent's frame, on top of what is there.
  void Apply(int joint, const Vector3d& axis, double angle) {
    if (angle != 0.0) R[joint] = Rot(axis, angle) * R[joint];
  }
  // side 0: the left joint with `axis_left`; 1: the right one, mirrored; 2: both.
  void ApplySide(int side, int left, int right, const Vector3d& axis_left, double angle) {
    if (side != 1) Apply(left, axis_left, angle);
    if (side != 0) Apply(right, Mirror(axis_left), angle);
  }
};

// Per-hand finger plan: one fixed axis per finger joint (hand-local order
// index, middle, pinky, ring, thumb; three joints each) and angles set per
// frame. The rotation is set, not composed, so each joint stays on its axis.
struct Hand {
  std::array<Vector3d, 15> axes;
};

// Finger groups in the hand-local order.
constexpr int kIndex = 0, kMiddle = 1, kPinky = 2, kRing = 3, kThumb = 4;

// Relaxed and closed (fist) angles, radians, per joint of a finger and of the
// thumb (flexion is negative about +z for fingers of the left hand, positive
// about the thumb's axis).
constexpr double kRelaxedFinger[3] = {-10 * kDeg, -15 * kDeg, -10 * kDeg};
constexpr double kClosedFinger[3] = {-80 * kDeg, -95 * kDeg, -60 * kDeg};
constexpr double kRelaxedThumb[3] = {10 * kDeg, 5 * kDeg, 5 * kDeg};
constexpr double kClosedThumb[3] = {45 * kDeg, 35 * kDeg, 30 * kDeg};

// The pinch's thumb: about an axis along the hand (opposition), these angles
// beyond the relaxed ones at the pinch bring its distal joint to within 1.5 cm
// of the index finger's at closure kPinchIndex (on SMPL-H's rest hand; the
// tips, which the skeleton has not, then touch).
constexpr double kPinchThumb[3] = {68 * kDeg, 58 * kDeg, 49 * kDeg};
constexpr double kPinchIndex = 0.7;

enum class HandKind { kFlex, kSpread, kPinch };

// Left-hand flexion axes of a class: +z for the fingers (tilted about the
// finger, a little differently per finger), and for the thumb an axis across
// its rest direction so that positive angles bring it over the palm (a pinch:
// along the hand, so that it meets the index finger).
Hand MakeHand(double tilt, HandKind kind) {
  const bool spread = kind == HandKind::kSpread;
  Hand h;
  const double per_finger[4] = {0.05, 0.0, -0.06, -0.03};
  for (int f = 0; f < 4; ++f) {
    const Vector3d flex = Rot(kX, tilt + per_finger[f]) * kZ;
    for (int k = 0; k < 3; ++k) h.axes[3 * f + k] = flex;
    // Spreading moves the knuckle joint in the palm plane instead.
    if (spread) h.axes[3 * f] = Rot(kX, tilt + per_finger[f]) * kY;
  }
  const Vector3d thumb = Rot(kY, 0.5 * tilt) * (kind == HandKind::kPinch ? Vector3d(0.9926, -0.1096, 0.0520)
                                                                          : Vector3d(0.64, 0.0, -0.77));
  for (int k = 0; k < 3; ++k) h.axes[12 + k] = thumb.normalized();
  return h;
}

// Sets the fingers of one hand (0 left, 1 right) from 15 left-hand angles.
void SetHand(Frame* f, int hand, const Hand& h, const std::array<double, 15>& angles) {
  const int first = hand == 0 ? kLeftHandFirst : kRightHandFirst;
  for (int k = 0; k < 15; ++k) {
    const Vector3d axis = hand == 0 ? h.axes[k] : Mirror(h.axes[k]);
    f->R[first + k] = Rot(axis, angles[k]);
  }
}

// Angles with closure c_f in [0, 1] per finger (0 relaxed, 1 fist; values
// below 0 straighten the finger towards 0 rad).
std::array<double, 15> Closure(const std::array<double, 5>& c) {
  std::array<double, 15> a{};
  for (int f = 0; f < 5; ++f) {
    const double* relaxed = f == kThumb ? kRelaxedThumb : kRelaxedFinger;
    const double* closed = f == kThumb ? kClosedThumb : kClosedFinger;
    for (int k = 0; k < 3; ++k) {
      a[3 * f + k] =
          c[f] >= 0 ? relaxed[k] + c[f] * (closed[k] - relaxed[k]) : relaxed[k] * (1.0 + c[f]);
    }
  }
  return a;
}

std::array<double, 15> Relaxed() { return Closure({0, 0, 0, 0, 0}); }

// Standing posture every action starts from: arms hanging, elbows a little
// bent.
void Stance(Frame* f) {
  f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, -70 * kDeg);
  f->ApplySide(2, kLeftElbow, kRightElbow, kY, -15 * kDeg);
}

// Leg swing of walking at gait phase theta (radians), hip amplitude a and knee
// amplitude b (radians), with counter-swinging arms.
void Gait(Frame* f, double theta, double a, double b) {
  const double s = std::sin(theta), c = std::cos(theta);
  f->Apply(kLeftHip, kX, -a * s);
  f->Apply(kRightHip, kX, a * s);
  f->Apply(kLeftKnee, kX, b * std::max(0.0, c));
  f->Apply(kRightKnee, kX, b * std::max(0.0, -c));
  f->Apply(kLeftAnkle, kX, -0.3 * b * std::max(0.0, c));
  f->Apply(kRightAnkle, kX, -0.3 * b * std::max(0.0, -c));
  f->Apply(kLeftShoulder, kX, 0.5 * a * s);
  f->Apply(kRightShoulder, kX, -0.5 * a * s);
}

// Walking backwards looks different, not just reversed: shorter steps (the
// caller's job), the trunk leaning forward and the arms held forward with
// bent elbows for balance.
void BackwardStyle(Frame* f, double moving) {
  f->Apply(kSpine1, kX, 0.10 * moving);
  f->Apply(kSpine2, kX, 0.06 * moving);
  f->ApplySide(2, kLeftShoulder, kRightShoulder, kX, -0.35 * moving);
  f->ApplySide(2, kLeftElbow, kRightElbow, kY, -0.6 * moving);
}

// Geometry of one actor from its rest template.
struct Body {
  double height = 1.7;
  std::vector<double> offsets;  // 52*3.
  double pelvis_height = 1.0;   // Pelvis above the floor, standing.
  double leg_length = 0.9;      // Hip to ankle.
  double stride = 1.2;          // Length of one gait cycle (two steps).
};

Body MakeBody(double height) {
  static const core::Skeleton kSkeleton = core::MakeSkeleton(core::Topology::kSmplh52);
  Body b;
  b.height = height;
  b.offsets = core::RestOffsets(kSkeleton, height);
  const std::vector<double> pos = core::RestJointPositions(kSkeleton, height);
  // The foot joint is the ball of the foot, 1% of the height above the floor.
  b.pelvis_height = -pos[3 * kLeftFoot + 1] + 0.010 * height;
  b.leg_length = pos[3 * kLeftHip + 1] - pos[3 * kLeftAnkle + 1];
  b.stride = 1.35 * b.leg_length;
  return b;
}

// Forward kinematics of one frame; returns 52*3 positions.
std::vector<double> Positions(const Body& body, const Frame& f) {
  static const core::Skeleton kSkeleton = core::MakeSkeleton(core::Topology::kSmplh52);
  std::vector<double> rot(kNumJoints * 9), pos(kNumJoints * 3);
  for (int j = 0; j < kNumJoints; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rot[9 * j + 3 * r + c] = f.R[j](r, c);
  core::ForwardKinematicsMatrices(kSkeleton.parents, 1, rot.data(), body.offsets.data(),
                                  f.root.data(), pos.data());
  return pos;
}

Vector3d JointAt(const std::vector<double>& pos, int j) {
  return {pos[3 * j], pos[3 * j + 1], pos[3 * j + 2]};
}

// World direction of yaw (about +y): R_y(yaw) applied to the template's +z.
Vector3d Forward(double yaw) { return {std::sin(yaw), 0.0, std::cos(yaw)}; }
// World direction of the template's +x (the subject's left) at that yaw.
Vector3d Left(double yaw) { return {std::cos(yaw), 0.0, -std::sin(yaw)}; }

// What an actor does: its body, and its pose at frame t. The pose function
// writes rotations of body joints on top of the stance (which it applies) and
// the root; fingers and the start pose are added by the caller.
struct Script {
  Body body;
  double yaw = 0.0;                   // Base facing.
  Vector3d start = Vector3d::Zero();  // Floor position (x, 0, z) at the start.
  Hand hand;
  std::function<void(int t, Frame* f, std::array<double, 15>* left, std::array<double, 15>* right,
                     double* yaw, double* pitch, Vector3d* displacement, double* drop)>
      pose;
};

// Time helpers of one performance.
struct Clock {
  int frames;
  double fps, speed;
  double Tau(int t) const { return t / fps * speed; }  // Action time, seconds at speed 1.
  double Length() const { return (frames - 1) / fps * speed; }
  // 0 -> 1 over `ramp` seconds of action time at both ends.
  double Envelope(int t, double ramp = 0.45) const {
    const double tau = Tau(t);
    return Smoothstep(std::min(tau, Length() - tau) / ramp);
  }
};

// Distance walked by frame t when walking at speed v (m/s of action time)
// with the envelope's start and stop, for t = 0..T-1 (cumulative sum).
std::vector<double> WalkedDistance(const Clock& clock, double v) {
  std::vector<double> s(clock.frames, 0.0);
  for (int t = 1; t < clock.frames; ++t)
    s[t] = s[t - 1] + v * clock.Envelope(t, 0.6) * clock.speed / clock.fps;
  return s;
}

// Builds T frames of an actor from its script and the performance's start
// pose; fingers default to relaxed.
SynthActorMotion Render(const Script& script, const Clock& clock,
                        const std::vector<double>& start_pose) {
  SynthActorMotion m;
  m.height_m = script.body.height;
  m.rest_offsets = script.body.offsets;
  const int T = clock.frames;
  m.rotations.resize(static_cast<size_t>(T) * kNumJoints * 9);
  m.root.resize(static_cast<size_t>(T) * 3);
  for (int t = 0; t < T; ++t) {
    Frame f;
    Stance(&f);
    std::array<double, 15> left = Relaxed(), right = Relaxed();
    double yaw = 0.0, pitch = 0.0, drop = 0.0;
    Vector3d displacement = Vector3d::Zero();
    script.pose(t, &f, &left, &right, &yaw, &pitch, &displacement, &drop);
    SetHand(&f, 0, script.hand, left);
    SetHand(&f, 1, script.hand, right);
    // The start pose fades to the performer's lasting posture (30%).
    if (!start_pose.empty()) {
      const double w = 0.3 + 0.7 * std::max(0.0, 1.0 - t / clock.fps);
      for (int j = 1; j < kNumBodyJoints; ++j) {
        const Vector3d aa(start_pose[3 * j], start_pose[3 * j + 1], start_pose[3 * j + 2]);
        if (aa.norm() > 0) f.R[j] = Rot(aa, w * aa.norm()) * f.R[j];
      }
    }
    f.R[kPelvis] = Rot(kY, script.yaw + yaw) * Rot(kX, pitch) * f.R[kPelvis];
    const Vector3d root =
        script.start + displacement + Vector3d(0.0, script.body.pelvis_height - drop, 0.0);
    for (int j = 0; j < kNumJoints; ++j)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          m.rotations[(static_cast<size_t>(t) * kNumJoints + j) * 9 + 3 * r + c] = f.R[j](r, c);
    for (int k = 0; k < 3; ++k) m.root[3 * t + k] = root[k];
  }
  return m;
}

// One frame of a script, for the contact alignment.
Frame FrameOf(const Script& script, int t) {
  Frame f;
  Stance(&f);
  std::array<double, 15> left = Relaxed(), right = Relaxed();
  double yaw = 0.0, pitch = 0.0, drop = 0.0;
  Vector3d displacement = Vector3d::Zero();
  script.pose(t, &f, &left, &right, &yaw, &pitch, &displacement, &drop);
  SetHand(&f, 0, script.hand, left);
  SetHand(&f, 1, script.hand, right);
  f.R[kPelvis] = Rot(kY, script.yaw + yaw) * Rot(kX, pitch) * f.R[kPelvis];
  f.root = script.start + displacement + Vector3d(0.0, script.body.pelvis_height - drop, 0.0);
  return f;
}

// Finger closures of the five finger patterns at phase theta with envelope e.
std::array<double, 5> FingerPattern(SynthMotion motion, double theta, double e, double amp) {
  const double p = Pulse(theta);
  switch (motion) {
    case SynthMotion::kFist: {
      std::array<double, 5> c{};
      for (int f = 0; f < 5; ++f) c[f] = e * amp * Pulse(theta - 0.25 * f);
      return c;
    }
    case SynthMotion::kPoint:
      return {-e, e * amp, e * amp, e * amp, e * 0.8 * amp};
    case SynthMotion::kCount: {
      // One count per cycle: fingers open one after another, then all close.
      const double u = theta / (2 * M_PI) - std::floor(theta / (2 * M_PI));
      const int order[5] = {kIndex, kMiddle, kRing, kPinky, kThumb};
      std::array<double, 5> c{};
      const double close_all = Smoothstep((u - 0.86) / 0.1);
      for (int k = 0; k < 5; ++k) {
        const double open = Smoothstep((u - 0.12 * (k + 1)) / 0.08) * (1.0 - close_all);
        c[order[k]] = e * amp * (1.0 - 1.5 * open);
      }
      return c;
    }
    case SynthMotion::kPinch:
      // An "OK" hand: the index finger curls to kPinchIndex, the others stay
      // straight; the thumb's angles are set apart (PinchAngles). A pinch
      // closes as far as the fingers meet whatever the performance's
      // amplitude.
      return {e * kPinchIndex * std::min(1.0, amp) * p, -e, -e, -e, 0.0};
    default:
      return {0, 0, 0, 0, 0};
  }
}

// Places the arm(s) for a finger pattern: hand raised in front of the chest.
void HandInFront(Frame* f, int side, double e, double tilt) {
  f->ApplySide(side, kLeftShoulder, kRightShoulder, kX, -(55 * kDeg + tilt) * e);
  f->ApplySide(side, kLeftShoulder, kRightShoulder, kZ, 20 * kDeg * e);
  f->ApplySide(side, kLeftElbow, kRightElbow, kY, -75 * kDeg * e);
}

// The single-person scripts. `amp` is the performance's amplitude factor.
Script SinglePerson(const SynthClass& k, const SynthPerformance& perf, const Clock& clock) {
  Script s;
  s.body = MakeBody(perf.heights_m[0]);
  s.yaw = perf.stage_yaw_rad;
  s.hand = MakeHand(k.axis_tilt_rad, k.motion == SynthMotion::kSpread  ? HandKind::kSpread
                                     : k.motion == SynthMotion::kPinch ? HandKind::kPinch
                                                                       : HandKind::kFlex);
  const double A = k.amplitude_deg * kDeg * perf.amplitude;
  const double B = k.secondary_deg * kDeg * perf.amplitude;
  const double w = 2 * M_PI * k.frequency_hz;
  const double phase0 = perf.phase_rad;
  const int side = k.side;
  const double tilt = k.axis_tilt_rad;
  const SynthMotion motion = k.motion;

  // Locomotion: walked distance drives the gait phase, so legs move only
  // while the body travels.
  double v = s.body.stride * k.frequency_hz;  // m/s at speed 1.
  std::vector<double> walked;
  Vector3d direction = Vector3d::Zero();
  double turn = 0.0;
  if (motion == SynthMotion::kWalkForward || motion == SynthMotion::kWalkBack ||
      motion == SynthMotion::kSidestep) {
    if (motion == SynthMotion::kSidestep) v *= 0.45;
    if (motion == SynthMotion::kWalkBack) v *= 0.6;
    walked = WalkedDistance(clock, v);
    if (motion == SynthMotion::kWalkForward) direction = Forward(s.yaw);
    if (motion == SynthMotion::kWalkBack) direction = -Forward(s.yaw);
    if (motion == SynthMotion::kSidestep) direction = side == 0 ? Left(s.yaw) : -Left(s.yaw);
    // Centre the path on the stage.
    s.start = -0.5 * walked.back() * direction;
  }
  if (motion == SynthMotion::kTurn) {
    turn = (side == 0 ? 1.0 : -1.0) * (90 * kDeg + A);
    // Turning about the middle: the stage direction is met halfway.
    s.yaw -= 0.5 * turn;
  }
  const Body body = s.body;

  s.pose = [=](int t, Frame* f, std::array<double, 15>* left, std::array<double, 15>* right,
               double* yaw, double* pitch, Vector3d* displacement, double* drop) {
    const double tau = clock.Tau(t);
    const double e = clock.Envelope(t);
    const double theta = w * tau + phase0;
    const double phase2 = theta + k.phase_rad;  // The coupled joint or the other side.
    switch (motion) {
      case SynthMotion::kArmWave: {
        f->ApplySide(side, kLeftShoulder, kRightShoulder, kZ, 100 * kDeg * e);
        const Vector3d axis = Rot(kX, tilt) * kY;
        if (side != 1) f->Apply(kLeftShoulder, axis, A * e * std::sin(theta));
        if (side != 0)
          f->Apply(kRightShoulder, Mirror(axis), A * e * std::sin(theta + k.phase_rad));
        f->ApplySide(side, kLeftElbow, kRightElbow, kY, -B * e * (0.6 + 0.4 * std::sin(phase2)));
        break;
      }
      case SynthMotion::kArmRaise: {
        const Vector3d axis = Rot(kY, tilt) * kX;
        if (side != 1) f->Apply(kLeftShoulder, axis, -A * e * Pulse(theta));
        if (side != 0) f->Apply(kRightShoulder, Mirror(axis), -A * e * Pulse(theta + k.phase_rad));
        f->ApplySide(side, kLeftElbow, kRightElbow, kY, -B * e * Pulse(phase2));
        break;
      }
      case SynthMotion::kArmCircle: {
        f->ApplySide(side, kLeftShoulder, kRightShoulder, kZ, 70 * kDeg * e);
        const Vector3d a1 = Rot(kZ, tilt) * kX;
        f->ApplySide(side, kLeftShoulder, kRightShoulder, a1, A * e * std::sin(theta));
        f->ApplySide(side, kLeftShoulder, kRightShoulder, kY, A * e * std::cos(theta));
        f->ApplySide(side, kLeftElbow, kRightElbow, kY, -B * e);
        break;
      }
      case SynthMotion::kClap: {
        const double p = Pulse(theta);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, -20 * kDeg * e);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, Rot(kZ, tilt) * kX, -80 * kDeg * e);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kY, e * (A * (1.0 - p) - 10 * kDeg * p));
        f->ApplySide(2, kLeftElbow, kRightElbow, kY, -B * e);
        break;
      }
      case SynthMotion::kLegKick: {
        const Vector3d axis = Rot(kY, tilt) * kX;
        if (side != 1) f->Apply(kLeftHip, axis, -A * e * Pulse(theta));
        if (side != 0) f->Apply(kRightHip, Mirror(axis), -A * e * Pulse(theta));
        f->ApplySide(side, kLeftKnee, kRightKnee, kX, B * e * Pulse(phase2));
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, 25 * kDeg * e);
        break;
      }
      case SynthMotion::kSquat: {
        const double a = A * e * Pulse(theta);
        f->ApplySide(2, kLeftHip, kRightHip, Rot(kZ, tilt) * kX, -a);
        f->ApplySide(2, kLeftKnee, kRightKnee, kX, 2.0 * a);
        f->ApplySide(2, kLeftAnkle, kRightAnkle, kX, -0.8 * a);
        f->Apply(kSpine1, kX, 0.25 * a);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kX, -B * e * Pulse(phase2));
        *drop = body.leg_length * (1.0 - std::cos(a));
        break;
      }
      case SynthMotion::kLegRaise: {
        const Vector3d axis = Rot(kX, tilt) * kZ;
        if (side != 1) f->Apply(kLeftHip, axis, A * e * Pulse(theta));
        if (side != 0) f->Apply(kRightHip, Mirror(axis), A * e * Pulse(theta + k.phase_rad));
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, B * e);
        *pitch = 0.05 * e * std::sin(theta);
        break;
      }
      case SynthMotion::kBow: {
        const double a = A * e * Pulse(theta);
        const Vector3d axis = Rot(kY, tilt) * kX;
        f->Apply(kSpine1, axis, a / 3);
        f->Apply(kSpine2, axis, a / 3);
        f->Apply(kSpine3, axis, a / 3);
        f->Apply(kNeck, kX, B * e * Pulse(phase2));
        *pitch = 0.3 * a;
        f->ApplySide(2, kLeftHip, kRightHip, kX, -0.3 * a);
        break;
      }
      case SynthMotion::kJump: {
        const double up = std::max(0.0, std::sin(theta));
        const double crouch = std::max(0.0, -std::sin(theta));
        const double a = B * e * crouch;
        f->ApplySide(2, kLeftHip, kRightHip, kX, -a);
        f->ApplySide(2, kLeftKnee, kRightKnee, kX, 2.0 * a);
        f->ApplySide(2, kLeftAnkle, kRightAnkle, kX, -0.8 * a);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, Rot(kZ, tilt) * kX, -A * e * up);
        *drop = body.leg_length * (1.0 - std::cos(a)) - 0.25 * body.leg_length * e * up;
        break;
      }
      case SynthMotion::kFist:
      case SynthMotion::kCount:
      case SynthMotion::kPinch:
      case SynthMotion::kSpread:
      case SynthMotion::kPoint: {
        if (motion == SynthMotion::kPoint) {
          f->ApplySide(side, kLeftShoulder, kRightShoulder, kX, -(80 * kDeg + tilt) * e);
          f->ApplySide(side, kLeftShoulder, kRightShoulder, kZ, 20 * kDeg * e);
          f->ApplySide(side, kLeftWrist, kRightWrist, kZ, 0.25 * A * e * std::sin(theta));
        } else {
          HandInFront(f, side, e, tilt);
          f->ApplySide(side, kLeftWrist, kRightWrist, kX, 0.15 * A * e * std::sin(phase2));
        }
        std::array<double, 15> angles;
        if (motion == SynthMotion::kSpread) {
          angles = Relaxed();
          const double spread[5] = {-1.0, -0.2, 1.0, 0.5, 0.0};  // index middle pinky ring thumb
          const double p = e * Pulse(theta);
          for (int g = 0; g < 4; ++g) angles[3 * g] = spread[g] * A * p;
          for (int j = 0; j < 3; ++j) angles[12 + j] = kRelaxedThumb[j] * (1.0 - 2.0 * p);
        } else {
          angles = Closure(FingerPattern(motion, theta, e, perf.amplitude));
          if (motion == SynthMotion::kPinch) {
            // The thumb swings across to the index finger (HandKind::kPinch's axis).
            const double p = e * std::min(1.0, perf.amplitude) * Pulse(theta);
            for (int j = 0; j < 3; ++j) angles[12 + j] = kRelaxedThumb[j] + p * kPinchThumb[j];
          }
        }
        if (side != 1) *left = angles;
        if (side != 0) *right = angles;
        break;
      }
      case SynthMotion::kWalkForward:
      case SynthMotion::kWalkBack: {
        const bool back = motion == SynthMotion::kWalkBack;
        const double stride = back ? 0.6 * body.stride : body.stride;
        const double gait = (back ? -1.0 : 1.0) * 2 * M_PI * walked[t] / stride + phase0;
        const double moving = clock.Envelope(t, 0.6);
        Gait(f, gait, (back ? 0.6 : 1.0) * A * moving, B * moving);
        if (back) BackwardStyle(f, moving);
        *displacement = walked[t] * direction;
        *drop = -0.012 * body.height * std::abs(std::sin(gait)) * moving;
        *yaw = 0.04 * std::sin(gait) * moving;
        break;
      }
      case SynthMotion::kSidestep: {
        const double gait = 2 * M_PI * walked[t] / (0.5 * body.stride) + phase0;
        const double moving = clock.Envelope(t, 0.6);
        f->Apply(kLeftHip, Rot(kX, tilt) * kZ, A * moving * std::max(0.0, std::sin(gait)));
        f->Apply(kRightHip, Mirror(Rot(kX, tilt) * kZ),
                 A * moving * std::max(0.0, -std::sin(gait)));
        f->ApplySide(2, kLeftKnee, kRightKnee, kX, 0.3 * B * moving);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, B * moving);
        *displacement = walked[t] * direction;
        break;
      }
      case SynthMotion::kTurn: {
        const double u = MinJerk((tau - 0.3) / std::max(0.1, clock.Length() - 0.6));
        *yaw = turn * u;
        // Steps in place while turning: the gait follows the angle turned.
        const double gait = 2 * M_PI * std::abs(turn * u) * 0.6 / body.stride + phase0;
        const double moving = 4.0 * u * (1.0 - u);
        Gait(f, gait, 0.6 * B * moving, B * moving);
        f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, 0.2 * A * e);
        break;
      }
      default:
        break;
    }
  };
  return s;
}

// Newton steps on a scalar script parameter so that f(parameter) = target.
void SolveScalar(double* parameter, double target, const std::function<double()>& f) {
  for (int i = 0; i < 6; ++i) {
    const double y0 = f();
    const double h = 1e-3;
    *parameter += h;
    const double y1 = f();
    *parameter -= h;
    const double slope = (y1 - y0) / h;
    if (std::abs(slope) < 1e-9) return;
    *parameter = std::clamp(*parameter - (y0 - target) / slope, -0.6, 1.6);
  }
}

std::vector<SynthActorMotion> TwoPeople(const SynthClass& k, const SynthPerformance& perf,
                                        const Clock& clock) {
  Script s[2];
  for (int a = 0; a < 2; ++a) {
    s[a].body = MakeBody(perf.heights_m[a]);
    s[a].hand = MakeHand(k.axis_tilt_rad, HandKind::kFlex);
  }
  const double A = k.amplitude_deg * kDeg * perf.amplitude;
  const double B = k.secondary_deg * kDeg * perf.amplitude;
  const double w = 2 * M_PI * k.frequency_hz;
  const double phase0 = perf.phase_rad;
  const double stage = perf.stage_yaw_rad;
  const Vector3d across = Left(stage);  // From actor 1 to actor 2 in face-to-face scenes.
  const SynthMotion motion = k.motion;
  const bool face_to_face = motion != SynthMotion::kSideBySide;
  // Actor 1 faces +across, actor 2 faces -across; side by side both face the stage.
  s[0].yaw = face_to_face ? stage + M_PI / 2 : stage;
  s[1].yaw = face_to_face ? stage - M_PI / 2 : stage;

  double d0 = 2.2, d1 = 2.2;  // Distance between the actors at the start and the end.
  if (motion == SynthMotion::kApproach) d0 = 3.6, d1 = 1.1;
  if (motion == SynthMotion::kRetreat) d0 = 1.1, d1 = 3.6;
  if (motion == SynthMotion::kHandshake) d0 = 1.9, d1 = 1.3;
  if (motion == SynthMotion::kPush) d0 = 1.8, d1 = 1.0;

  // Walked distance of each actor: min-jerk over the middle of the sequence.
  auto walked = [&](int a, int t) {
    const double tau = clock.Tau(t), len = clock.Length();
    switch (motion) {
      case SynthMotion::kApproach:
      case SynthMotion::kRetreat:
        return 0.5 * std::abs(d0 - d1) * MinJerk((tau - 0.3) / std::max(0.1, len - 0.6));
      case SynthMotion::kHandshake:
        return 0.5 * (d0 - d1) * MinJerk(tau / std::max(0.1, 0.3 * len));
      case SynthMotion::kPush:
        // Actor 1 closes in; actor 2 is pushed back after the contact.
        return a == 0 ? (d0 - d1) * MinJerk(tau / std::max(0.1, 0.35 * len))
                      : 0.6 * MinJerk((tau - 0.55 * len) / std::max(0.1, 0.3 * len));
      case SynthMotion::kSideBySide: {
        const double v = s[a].body.stride * k.frequency_hz;
        return 0.6 * v * len * MinJerk((tau - 0.2) / std::max(0.1, len - 0.4));
      }
      default:
        return 0.0;
    }
  };
  for (int a = 0; a < 2; ++a) {
    const double sgn = a == 0 ? -1.0 : 1.0;
    s[a].start = face_to_face ? sgn * 0.5 * d0 * across : sgn * 0.6 * across;
    if (motion == SynthMotion::kSideBySide) {
      const double total = walked(a, clock.frames - 1);
      s[a].start -= 0.5 * total * Forward(stage);
    }
  }

  // Arm elevations of the contact classes, solved below for matching heights.
  double elevation[2] = {0.3, 0.3};
  const int contact_frame = static_cast<int>(
      std::lround((motion == SynthMotion::kPush ? 0.45 : 0.55) * (clock.frames - 1)));

  for (int a = 0; a < 2; ++a) {
    const Body body = s[a].body;
    const double actor_yaw = s[a].yaw;
    const Vector3d forward = Forward(actor_yaw);
    const double* lift = &elevation[a];
    s[a].pose = [=, &walked](int t, Frame* f, std::array<double, 15>* left,
                             std::array<double, 15>* right, double* yaw, double* pitch,
                             Vector3d* displacement, double* drop) {
      const double tau = clock.Tau(t), len = clock.Length();
      const double e = clock.Envelope(t);
      const double theta = w * tau + phase0 + (a == 1 ? k.phase_rad : 0.0);
      const double dist = walked(a, t);
      // Backwards for retreat and for the pushed actor.
      const bool backwards =
          motion == SynthMotion::kRetreat || (motion == SynthMotion::kPush && a == 1);
      const double sgn = backwards ? -1.0 : 1.0;
      *displacement = sgn * dist * forward;
      const double stride = backwards ? 0.6 * body.stride : body.stride;
      const double gait = sgn * 2 * M_PI * dist / stride + phase0;
      // Gait amplitude follows the walking speed (finite difference).
      const double next = walked(a, std::min(t + 1, clock.frames - 1));
      const double prev = walked(a, std::max(t - 1, 0));
      const double v = (next - prev) * clock.fps / (2.0 * std::max(1e-6, clock.speed));
      const double moving = std::clamp(v / (stride * 0.8), 0.0, 1.0);
      Gait(f, gait, (backwards ? 15 : 25) * kDeg * moving * perf.amplitude,
           45 * kDeg * moving * perf.amplitude);
      if (backwards) BackwardStyle(f, moving);
      *drop = -0.012 * body.height * std::abs(std::sin(gait)) * moving;
      switch (motion) {
        case SynthMotion::kPointAtOther:
          if (a == 0) {
            const double e2 =
                Smoothstep((tau - 0.25 * len) / 0.4) * Smoothstep((0.85 * len - tau) / 0.4);
            f->Apply(kRightShoulder, kX, -(A + 0.1 * std::sin(theta)) * e2);
            f->Apply(kRightShoulder, Mirror(kZ), 15 * kDeg * e2);
            *right = Closure({-e2, e2, e2, e2, 0.8 * e2});
          } else {
            f->ApplySide(2, kLeftShoulder, kRightShoulder, kX, -B * e * Pulse(theta));
            f->ApplySide(2, kLeftElbow, kRightElbow, kY, -60 * kDeg * e * Pulse(theta));
          }
          break;
        case SynthMotion::kHandshake: {
          const double e2 =
              Smoothstep((tau - 0.3 * len) / 0.35) * Smoothstep((0.85 * len - tau) / 0.35);
          // Undo the stance, point the arm forward and a little inwards,
          // then lower it by the solved angle; the elbow shakes.
          f->ApplySide(1, kLeftShoulder, kRightShoulder, kZ, 70 * kDeg * e2);
          f->ApplySide(1, kLeftShoulder, kRightShoulder, kY, -95 * kDeg * e2);
          f->Apply(kRightShoulder, kX, (*lift) * e2);
          f->ApplySide(1, kLeftElbow, kRightElbow, kY,
                       -(10 * kDeg + 0.3 * B * std::sin(theta)) * e2);
          *right = Closure({0.5 * e2, 0.5 * e2, 0.5 * e2, 0.5 * e2, 0.3 * e2});
          break;
        }
        case SynthMotion::kPush:
          if (a == 0) {
            const double e2 =
                Smoothstep((tau - 0.2 * len) / 0.3) * Smoothstep((0.85 * len - tau) / 0.3);
            f->ApplySide(2, kLeftShoulder, kRightShoulder, kZ, 70 * kDeg * e2);
            f->ApplySide(2, kLeftShoulder, kRightShoulder, kY, -100 * kDeg * e2);
            f->Apply(kLeftShoulder, kX, (*lift) * e2);
            f->Apply(kRightShoulder, kX, (*lift) * e2);
            f->ApplySide(2, kLeftElbow, kRightElbow, kY, -15 * kDeg * e2);
            *pitch = 0.08 * e2;
          } else {
            const double hit = Smoothstep((tau - 0.5 * len) / 0.2);
            *pitch = -0.12 * hit * (1.0 - Smoothstep((tau - 0.8 * len) / 0.3));
            f->ApplySide(2, kLeftShoulder, kRightShoulder, kX, -B * hit);
          }
          break;
        case SynthMotion::kSideBySide:
          // Heads turn towards each other now and then; arms only swing.
          f->Apply(kNeck, kY, (a == 0 ? -1.0 : 1.0) * 0.3 * A * e * Pulse(theta));
          break;
        default:
          f->ApplySide(2, kLeftShoulder, kRightShoulder, Rot(kZ, k.axis_tilt_rad) * kX,
                       0.3 * A * e * std::sin(theta));
          break;
      }
      (void)yaw;
    };
  }

  // Contact: solve the arm elevations so that the hands (handshake) or actor
  // 1's hands and actor 2's chest (push) are at one height, then move actor 2
  // so they meet.
  if (motion == SynthMotion::kHandshake || motion == SynthMotion::kPush) {
    // Middle knuckle of the right hand (handshake), or the midpoint of both.
    auto hand = [&](int a) -> Vector3d {
      const std::vector<double> pos = Positions(s[a].body, FrameOf(s[a], contact_frame));
      if (motion == SynthMotion::kHandshake) return JointAt(pos, kRightHandFirst + 3);
      return 0.5 * (JointAt(pos, kLeftHandFirst + 3) + JointAt(pos, kRightHandFirst + 3));
    };
    auto chest = [&]() {
      const Frame f = FrameOf(s[1], contact_frame);
      const std::vector<double> pos = Positions(s[1].body, f);
      // The front of the chest: spine3 plus a chest depth along actor 2's facing.
      return Vector3d(JointAt(pos, kSpine3) + 0.08 * s[1].body.height / 1.7 * Forward(s[1].yaw));
    };
    if (motion == SynthMotion::kHandshake) {
      const double target = 0.62 * std::min(s[0].body.height, s[1].body.height);
      for (int a = 0; a < 2; ++a)
        SolveScalar(&elevation[a], target, [&, a]() { return hand(a).y(); });
      const Vector3d d = hand(0) - hand(1) - 0.04 * across;
      s[1].start += Vector3d(d.x(), 0.0, d.z());
    } else {
      const double target = chest().y();
      SolveScalar(&elevation[0], target, [&]() { return hand(0).y(); });
      const Vector3d d = hand(0) - chest();
      s[1].start += Vector3d(d.x(), 0.0, d.z());
    }
  }

  std::vector<SynthActorMotion> out;
  for (int a = 0; a < 2; ++a) out.push_back(Render(s[a], clock, perf.start_pose[a]));
  return out;
}

struct ClassTemplate {
  SynthMotion motion;
  const char* name;
  int side;
};

// The first 20 classes: every motion family once or twice.
constexpr ClassTemplate kFirstClasses[20] = {
    {SynthMotion::kArmWave, "arm_wave_right", 1},
    {SynthMotion::kLegKick, "kick_left", 0},
    {SynthMotion::kFist, "fist_right", 1},
    {SynthMotion::kWalkForward, "walk_forward", 2},
    {SynthMotion::kApproach, "approach", 2},
    {SynthMotion::kArmRaise, "raise_both_arms", 2},
    {SynthMotion::kPoint, "point_right", 1},
    {SynthMotion::kWalkBack, "walk_back", 2},
    {SynthMotion::kHandshake, "handshake", 1},
    {SynthMotion::kSquat, "squat", 2},
    {SynthMotion::kCount, "count_left", 0},
    {SynthMotion::kTurn, "turn_left", 0},
    {SynthMotion::kPointAtOther, "point_at_other", 1},
    {SynthMotion::kArmCircle, "arm_circle_left", 0},
    {SynthMotion::kSpread, "spread_both_hands", 2},
    {SynthMotion::kSidestep, "sidestep_right", 1},
    {SynthMotion::kPush, "push", 2},
    {SynthMotion::kPinch, "pinch_right", 1},
    {SynthMotion::kRetreat, "retreat", 2},
    {SynthMotion::kSideBySide, "walk_side_by_side", 2},
};

constexpr SynthMotion kSingleMotions[] = {
    SynthMotion::kArmWave,  SynthMotion::kArmRaise, SynthMotion::kArmCircle,
    SynthMotion::kClap,     SynthMotion::kLegKick,  SynthMotion::kSquat,
    SynthMotion::kLegRaise, SynthMotion::kBow,      SynthMotion::kJump,
    SynthMotion::kFist,     SynthMotion::kPoint,    SynthMotion::kCount,
    SynthMotion::kSpread,   SynthMotion::kPinch,    SynthMotion::kWalkForward,
    SynthMotion::kWalkBack, SynthMotion::kTurn,     SynthMotion::kSidestep,
};
constexpr SynthMotion kPairMotions[] = {
    SynthMotion::kApproach,   SynthMotion::kRetreat,   SynthMotion::kPointAtOther,
    SynthMotion::kSideBySide, SynthMotion::kHandshake, SynthMotion::kPush,
};

bool IsTwoPerson(SynthMotion m) {
  return m == SynthMotion::kApproach || m == SynthMotion::kRetreat ||
         m == SynthMotion::kPointAtOther || m == SynthMotion::kSideBySide ||
         m == SynthMotion::kHandshake || m == SynthMotion::kPush;
}

bool IsLocomotion(SynthMotion m) {
  return m == SynthMotion::kWalkForward || m == SynthMotion::kWalkBack || m == SynthMotion::kTurn ||
         m == SynthMotion::kSidestep;
}

// NTU action ids a two-person motion imitates.
int PreferredNtuId(SynthMotion m) {
  switch (m) {
    case SynthMotion::kApproach:
      return 59;
    case SynthMotion::kRetreat:
      return 60;
    case SynthMotion::kHandshake:
      return 58;
    case SynthMotion::kPush:
      return 52;
    case SynthMotion::kPointAtOther:
      return 54;
    case SynthMotion::kSideBySide:
      return 116;
    default:
      return 0;
  }
}

// Class parameters by motion, drawn from ranges that keep the motion
// plausible.
void DrawParameters(SynthClass* c, SynthRng* rng) {
  const SynthMotion m = c->motion;
  c->frequency_hz = rng->Uniform(0.45, 1.3);
  c->amplitude_deg = rng->Uniform(30.0, 70.0);
  c->secondary_deg = rng->Uniform(15.0, 60.0);
  c->phase_rad = rng->Uniform(0.0, 2 * M_PI);
  c->axis_tilt_rad = rng->Uniform(-0.35, 0.35);
  // Log-uniform: most actions last 2-4 s as in NTU, a few up to 8 s, so the
  // corpus spans 40-300 frames.
  c->duration_s = std::exp(rng->Uniform(std::log(1.3), std::log(8.0)));
  if (m == SynthMotion::kArmRaise) c->amplitude_deg = rng->Uniform(80.0, 150.0);
  if (m == SynthMotion::kSquat || m == SynthMotion::kBow)
    c->amplitude_deg = rng->Uniform(35.0, 65.0);
  if (m == SynthMotion::kSpread) c->amplitude_deg = rng->Uniform(12.0, 25.0);
  if (IsLocomotion(m)) {
    c->frequency_hz = rng->Uniform(0.6, 0.95);  // Gait cycles per second.
    c->amplitude_deg = rng->Uniform(15.0, 28.0);
    c->secondary_deg = rng->Uniform(30.0, 55.0);
    c->duration_s = rng->Uniform(2.5, 4.5);
  }
  if (m == SynthMotion::kTurn) c->amplitude_deg = rng->Uniform(0.0, 90.0);  // Beyond 90 degrees.
  if (IsTwoPerson(m)) {
    c->duration_s = rng->Uniform(3.0, 5.5);
    c->frequency_hz = rng->Uniform(0.5, 1.0);
    if (m == SynthMotion::kPointAtOther) c->amplitude_deg = rng->Uniform(75.0, 95.0);
    if (m == SynthMotion::kHandshake) c->frequency_hz = rng->Uniform(1.5, 2.5);
  }
}

}  // namespace

std::string_view SynthMotionName(SynthMotion motion) {
  switch (motion) {
    case SynthMotion::kArmWave:
      return "arm_wave";
    case SynthMotion::kArmRaise:
      return "arm_raise";
    case SynthMotion::kArmCircle:
      return "arm_circle";
    case SynthMotion::kClap:
      return "clap";
    case SynthMotion::kLegKick:
      return "kick";
    case SynthMotion::kSquat:
      return "squat";
    case SynthMotion::kLegRaise:
      return "leg_raise";
    case SynthMotion::kBow:
      return "bow";
    case SynthMotion::kJump:
      return "jump";
    case SynthMotion::kFist:
      return "fist";
    case SynthMotion::kPoint:
      return "point";
    case SynthMotion::kCount:
      return "count";
    case SynthMotion::kSpread:
      return "spread";
    case SynthMotion::kPinch:
      return "pinch";
    case SynthMotion::kWalkForward:
      return "walk_forward";
    case SynthMotion::kWalkBack:
      return "walk_back";
    case SynthMotion::kTurn:
      return "turn";
    case SynthMotion::kSidestep:
      return "sidestep";
    case SynthMotion::kApproach:
      return "approach";
    case SynthMotion::kRetreat:
      return "retreat";
    case SynthMotion::kPointAtOther:
      return "point_at_other";
    case SynthMotion::kSideBySide:
      return "walk_side_by_side";
    case SynthMotion::kHandshake:
      return "handshake";
    case SynthMotion::kPush:
      return "push";
  }
  return "unknown";
}

std::vector<SynthClass> MakeSynthClasses(int count) {
  if (count < 1 || count > 120)
    throw core::UsageError("synth: classes must be in [1, 120], got " + std::to_string(count));
  // NTU id pools, in order; the two-person motions take their own id first.
  std::vector<int> single_ids, pair_ids;
  for (int a = 1; a <= 49; ++a) single_ids.push_back(a);
  for (int a = 61; a <= 105; ++a) single_ids.push_back(a);
  for (int a = 50; a <= 60; ++a) pair_ids.push_back(a);
  for (int a = 106; a <= 120; ++a) pair_ids.push_back(a);
  std::vector<bool> used(121, false);
  std::vector<SynthClass> classes;
  size_t next_single = 0, next_pair = 0;
  for (int c = 0; c < count; ++c) {
    SynthClass k;
    SynthRng rng(DeriveSeed(kCatalogueSeed, c, 0));
    if (c < 20) {
      k.motion = kFirstClasses[c].motion;
      k.name = kFirstClasses[c].name;
      k.side = kFirstClasses[c].side;
    } else {
      // One class in five is a two-person variant: with the first 20 that
      // makes 26 by class 120, exactly NTU's two-person id range.
      const bool pair = c % 5 == 4;
      k.motion = pair ? kPairMotions[(c / 5) % 6] : kSingleMotions[(c - c / 5) % 18];
      k.side = k.motion == SynthMotion::kClap || IsTwoPerson(k.motion) ? 2 : rng.UniformInt(0, 2);
      if (IsLocomotion(k.motion) && k.motion != SynthMotion::kTurn &&
          k.motion != SynthMotion::kSidestep)
        k.side = 2;
      if (k.motion == SynthMotion::kTurn || k.motion == SynthMotion::kSidestep)
        k.side = rng.UniformInt(0, 1);
      static const char* kSides[3] = {"_left", "_right", ""};
      k.name =
          std::string(SynthMotionName(k.motion)) + kSides[k.side] + "_v" + std::to_string(c + 1);
      if (IsTwoPerson(k.motion))
        k.name = std::string(SynthMotionName(k.motion)) + "_v" + std::to_string(c + 1);
    }
    k.num_actors = IsTwoPerson(k.motion) ? 2 : 1;
    k.contact = k.motion == SynthMotion::kHandshake || k.motion == SynthMotion::kPush;
    DrawParameters(&k, &rng);
    int id = 0;
    if (k.num_actors == 2) {
      const int preferred = PreferredNtuId(k.motion);
      if (!used[preferred]) {
        id = preferred;
      } else {
        while (used[pair_ids[next_pair]]) ++next_pair;
        id = pair_ids[next_pair];
      }
    } else {
      while (used[single_ids[next_single]]) ++next_single;
      id = single_ids[next_single];
    }
    used[id] = true;
    k.source_id = id;
    classes.push_back(k);
  }
  return classes;
}

std::vector<SynthActorMotion> PerformSynthClass(const SynthClass& action,
                                                const SynthPerformance& performance) {
  if (performance.num_frames < 2)
    throw core::UsageError("synth: a performance needs at least 2 frames, got " +
                           std::to_string(performance.num_frames));
  if (!(performance.fps > 0) || !(performance.speed > 0))
    throw core::UsageError("synth: fps and speed must be positive");
  for (int a = 0; a < action.num_actors; ++a)
    if (!(performance.heights_m[a] >= 0.3 && performance.heights_m[a] <= 3.0))
      throw core::UsageError("synth: actor height must be in [0.3, 3] m, got " +
                             std::to_string(performance.heights_m[a]));
  for (int a = 0; a < action.num_actors; ++a) {
    const size_t n = performance.start_pose[a].size();
    if (n != 0 && n != 3 * kNumBodyJoints)
      throw core::UsageError("synth: a start pose needs 22 x 3 values, got " + std::to_string(n));
  }
  const Clock clock{performance.num_frames, performance.fps, performance.speed};
  if (action.num_actors == 2) return TwoPeople(action, performance, clock);
  Script s = SinglePerson(action, performance, clock);
  return {Render(s, clock, performance.start_pose[0])};
}

SynthActorMotion PerformBystander(int num_frames, double fps, double height_m, double x, double z,
                                  double yaw_rad, uint64_t seed) {
  SynthRng rng(seed);
  Script s;
  s.body = MakeBody(height_m);
  s.yaw = yaw_rad;
  s.start = Vector3d(x, 0.0, z);
  s.hand = MakeHand(0.0, HandKind::kFlex);
  const double arm = rng.Uniform(0.0, 40.0) * kDeg;
  const double sway = rng.Uniform(0.2, 0.5);
  const double phase = rng.Uniform(0.0, 2 * M_PI);
  const double fold = rng.Uniform(10.0, 90.0) * kDeg;
  s.pose = [=](int t, Frame* f, std::array<double, 15>*, std::array<double, 15>*, double* yaw,
               double*, Vector3d* displacement, double*) {
    const double tau = t / fps;
    f->ApplySide(2, kLeftShoulder, kRightShoulder, kX, -arm);
    f->ApplySide(2, kLeftElbow, kRightElbow, kY, -fold);
    *yaw = 0.15 * std::sin(2 * M_PI * 0.1 * tau + phase);
    *displacement = Vector3d(0.03 * std::sin(2 * M_PI * sway * tau + phase), 0.0, 0.0);
  };
  const Clock clock{num_frames, fps, 1.0};
  return Render(s, clock, {});
}

}  // namespace dsag::synth
