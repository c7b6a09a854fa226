#include "synth/landmarks.h"

#include <Eigen/Core>
#include <cmath>

namespace dsag::synth {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// SMPL-X joint indices used here.
constexpr int kPelvis = 0, kLeftHip = 1, kRightHip = 2, kLeftKnee = 4, kRightKnee = 5, kSpine2 = 6,
              kLeftAnkle = 7, kRightAnkle = 8, kSpine3 = 9, kLeftFoot = 10, kRightFoot = 11,
              kNeck = 12, kHead = 15, kLeftShoulder = 16, kRightShoulder = 17, kLeftElbow = 18,
              kRightElbow = 19, kLeftWrist = 20, kRightWrist = 21, kJaw = 22;
// Last joint of thumb, index, middle, ring, pinky (smplx's fingertip order),
// left hand; the right hand's are 15 higher.
constexpr int kLeftTipParents[5] = {39, 27, 30, 36, 33};

class Pose {
 public:
  explicit Pose(const PosedSmplx& b) : b_(b), s_(b.height_m) {}

  Vector3d P(int j) const {
    return {b_.positions[3 * j], b_.positions[3 * j + 1], b_.positions[3 * j + 2]};
  }
  Matrix3d G(int j) const {
    Matrix3d g;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) g(r, c) = b_.global_rotations[9 * j + 3 * r + c];
    return g;
  }
  // Joint j plus a point of its frame given in fractions of the height.
  Vector3d At(int j, double x, double y, double z) const {
    return P(j) + G(j) * (s_ * Vector3d(x, y, z));
  }
  // The tip beyond last joint j: 0.8 of its own bone along its direction.
  Vector3d Tip(int j) const {
    const Vector3d bone(b_.rest_offsets[3 * j], b_.rest_offsets[3 * j + 1],
                        b_.rest_offsets[3 * j + 2]);
    return P(j) + G(j) * (0.8 * bone);
  }

 private:
  const PosedSmplx& b_;
  double s_;
};

void Put(std::vector<float>* out, const Vector3d& p) {
  for (int k = 0; k < 3; ++k) out->push_back(static_cast<float>(p[k]));
}

// Face points, head frame, fractions of the height (x towards the subject's
// left): nose tip and ears; eyes come from the SMPL-X eye joints.
Vector3d Nose(const Pose& p) { return p.At(kHead, 0.0, 0.012, 0.066); }
Vector3d Ear(const Pose& p, int side) { return p.At(kHead, side * 0.045, 0.018, 0.0); }
Vector3d Eye(const Pose& p, int side) { return p.At(kHead, side * 0.019, 0.026, 0.052); }
// Feet: side +1 left, -1 right.
Vector3d BigToe(const Pose& p, int side) {
  return p.At(side > 0 ? kLeftFoot : kRightFoot, -side * 0.012, -0.004, 0.032);
}
Vector3d SmallToe(const Pose& p, int side) {
  return p.At(side > 0 ? kLeftFoot : kRightFoot, side * 0.020, -0.004, 0.020);
}
Vector3d Heel(const Pose& p, int side) {
  return p.At(side > 0 ? kLeftAnkle : kRightAnkle, 0.0, -0.030, -0.035);
}

// Both eyes and ears, then each foot's big toe, small toe and heel: the run
// both OpenPose-style lists share.
void PutEyesEarsFeet(const Pose& p, std::vector<float>* out) {
  Put(out, Eye(p, -1));
  Put(out, Eye(p, 1));
  Put(out, Ear(p, -1));
  Put(out, Ear(p, 1));
  Put(out, BigToe(p, 1));
  Put(out, SmallToe(p, 1));
  Put(out, Heel(p, 1));
  Put(out, BigToe(p, -1));
  Put(out, SmallToe(p, -1));
  Put(out, Heel(p, -1));
}

}  // namespace

std::vector<float> ExposeJoints(const PosedSmplx& body) {
  const Pose p(body);
  std::vector<float> out(body.positions, body.positions + 55 * 3);
  out.reserve(kExposeJoints * 3);
  Put(&out, Nose(p));
  PutEyesEarsFeet(p, &out);
  for (int hand = 0; hand < 2; ++hand)
    for (int f = 0; f < 5; ++f) Put(&out, p.Tip(kLeftTipParents[f] + 15 * hand));
  // Brows: five points per side, inner to outer.
  for (int side : {-1, 1})
    for (int i = 0; i < 5; ++i)
      Put(&out, p.At(kHead, side * (0.008 + 0.007 * i), 0.040 + 0.002 * std::sin(i * 0.8), 0.056));
  // Nose: bridge (4) from between the eyes down, then the base (5) across.
  for (int i = 0; i < 4; ++i) Put(&out, p.At(kHead, 0.0, 0.030 - 0.006 * i, 0.058 + 0.002 * i));
  for (int i = 0; i < 5; ++i) Put(&out, p.At(kHead, -0.010 + 0.005 * i, 0.004, 0.062));
  // Eyes: six points on an ellipse around each eye.
  for (int side : {-1, 1})
    for (int i = 0; i < 6; ++i) {
      const double a = M_PI * i / 3.0;
      Put(&out,
          p.At(kHead, side * 0.019 + 0.008 * std::cos(a), 0.026 + 0.004 * std::sin(a), 0.052));
    }
  // Lips: outer (12) and inner (8) contours, in front of the jaw.
  for (int i = 0; i < 12; ++i) {
    const double a = 2 * M_PI * i / 12.0;
    Put(&out, p.At(kJaw, 0.016 * std::cos(a), -0.004 + 0.007 * std::sin(a), 0.045));
  }
  for (int i = 0; i < 8; ++i) {
    const double a = 2 * M_PI * i / 8.0;
    Put(&out, p.At(kJaw, 0.010 * std::cos(a), -0.004 + 0.003 * std::sin(a), 0.046));
  }
  return out;
}

std::vector<float> SpinJoints(const PosedSmplx& body) {
  const Pose p(body);
  std::vector<float> out;
  out.reserve(kSpinJoints * 3);
  // OpenPose BODY_25, as SPIN regresses it: "OP Neck" and "OP MidHip" are
  // SMPL's neck and pelvis joints themselves (SPIN's JOINT_MAP), which is
  // where VIBE users (and vibe_reader.h) take the root from.
  Put(&out, Nose(p));
  Put(&out, p.P(kNeck));
  for (int j : {kRightShoulder, kRightElbow, kRightWrist, kLeftShoulder, kLeftElbow, kLeftWrist})
    Put(&out, p.P(j));
  Put(&out, p.P(kPelvis));
  for (int j : {kRightHip, kRightKnee, kRightAnkle, kLeftHip, kLeftKnee, kLeftAnkle})
    Put(&out, p.P(j));
  PutEyesEarsFeet(p, &out);
  // SPIN's extra joints (LSP, MPII, H36M).
  for (int j : {kRightAnkle, kRightKnee, kRightHip, kLeftHip, kLeftKnee, kLeftAnkle, kRightWrist,
                kRightElbow, kRightShoulder, kLeftShoulder, kLeftElbow, kLeftWrist})
    Put(&out, p.P(j));
  Put(&out, p.P(kNeck));
  Put(&out, p.At(kHead, 0.0, 0.075, 0.010));  // Head top.
  Put(&out, p.P(kPelvis));
  Put(&out, p.P(kSpine3));                    // Thorax.
  Put(&out, p.P(kSpine2));                    // Spine.
  Put(&out, p.At(kJaw, 0.0, -0.020, 0.040));  // Jaw (chin).
  Put(&out, p.At(kHead, 0.0, 0.040, 0.020));  // Head (H36M).
  Put(&out, Nose(p));
  Put(&out, Eye(p, 1));
  Put(&out, Eye(p, -1));
  Put(&out, Ear(p, 1));
  Put(&out, Ear(p, -1));
  return out;
}

}  // namespace dsag::synth
