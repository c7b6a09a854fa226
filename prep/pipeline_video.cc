// dsag prep, one video (prep/pipeline.h ProcessVideo), stage by stage:
//   ReadVideo        the estimator files -> observations (or a reject)
//   ChooseActors     people -> tracks -> the class's actors, the others as rejects
//   AssembleSequence the actors' motion in the output frame, rest skeletons, FK
//   MeasureFilters   every filter measurement, stored as a filter_* column
//   FirstFailedFilter the thresholds, in the documented order
//   refine           refine::RefineSequence
#include <spdlog/spdlog.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/text.h"
#include "prep/expose_reader.h"
#include "prep/pipeline.h"
#include "prep/pipeline_stages.h"
#include "prep/vibe_reader.h"
#include "refine/refiner.h"

namespace dsag::prep {

namespace internal {

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

core::Reject MakeReject(const std::string& name, std::string reason, const std::string& detail) {
  return core::Reject{core::EscapeInvalidUtf8(name), std::move(reason),
                      core::EscapeInvalidUtf8(detail)};
}

}  // namespace internal

namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::UsageError;
using internal::Fixed;
using internal::kVibeFile;
using internal::MakeReject;

// The output frame: camera axes turned 180 degrees about x (+y up).
void ToOutputFrame(const double* in, double* out) {
  out[0] = in[0];
  out[1] = -in[1];
  out[2] = -in[2];
}

// Row-major 3x3: F * R with F = diag(1, -1, -1).
void RotateRootToOutputFrame(const double* R, double* out) {
  for (int c = 0; c < 3; ++c) {
    out[c] = R[c];
    out[3 + c] = -R[3 + c];
    out[6 + c] = -R[6 + c];
  }
}

double Median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

// One actor's motion over frames [first, first + T) from its track.
struct ActorBuild {
  core::ActorMotion motion;
  bool has_fingers = true;
  int64_t detections = 0;
};

ActorBuild BuildActor(const core::Skeleton& skeleton, const VideoObservations& obs,
                      const Track& track, int first, int T, const PrepOptions& options,
                      const BodyModel* body_model) {
  const int J = skeleton.num_joints();
  ActorBuild out;
  std::vector<double> rotations(static_cast<size_t>(T) * J * 9, 0.0);
  std::vector<double> rel_joints(static_cast<size_t>(T) * J * 3, 0.0);
  std::vector<double> root(static_cast<size_t>(T) * 3, 0.0);
  out.motion.valid.assign(T, 0);
  bool joints_everywhere = true;
  std::vector<double> heights;
  Eigen::Matrix<double, 10, 1> betas = Eigen::Matrix<double, 10, 1>::Zero();
  for (const int index : track.detections) {
    const Detection& d = obs.detections[index];
    const int t = d.frame - first;
    if (t < 0 || t >= T) continue;
    out.motion.valid[t] = 1;
    ++out.detections;
    out.has_fingers &= d.has_fingers;
    double* R = &rotations[static_cast<size_t>(t) * J * 9];
    std::copy(d.rotations.begin(), d.rotations.end(), R);
    RotateRootToOutputFrame(d.rotations.data(), R);
    ToOutputFrame(d.root.data(), &root[3 * t]);
    if (d.joints.size() == static_cast<size_t>(J) * 3) {
      for (int j = 0; j < J; ++j)
        ToOutputFrame(&d.joints[3 * j], &rel_joints[(static_cast<size_t>(t) * J + j) * 3]);
    } else {
      joints_everywhere = false;
    }
    heights.push_back(d.height_m);
    for (int k = 0; k < 10; ++k) betas[k] += d.betas[k];
  }
  if (out.detections > 0) betas /= static_cast<double>(out.detections);
  // Frames without a detection hold the last observed values, the first
  // observed ones before it (the refiner fills them; unrefined output keeps
  // valid = 0 there).
  const auto seen = std::find(out.motion.valid.begin(), out.motion.valid.end(), 1);
  if (seen == out.motion.valid.end())
    throw InputError(obs.source, "frames", "the track has no detection in the sequence's frames");
  int last = static_cast<int>(seen - out.motion.valid.begin());
  for (int t = 0; t < T; ++t) {
    if (out.motion.valid[t]) {
      last = t;
      continue;
    }
    const int from = last;
    std::copy_n(&rotations[static_cast<size_t>(from) * J * 9], J * 9,
                &rotations[static_cast<size_t>(t) * J * 9]);
    std::copy_n(&root[3 * from], 3, &root[3 * t]);
  }

  // The rest skeleton.
  std::string rest = options.rest_offsets;
  if (rest == "auto") rest = joints_everywhere ? "posed_joints" : "template";
  std::vector<double> offsets;
  if (rest == "posed_joints") {
    if (!joints_everywhere)
      throw InputError(obs.source, "joints",
                       "rest_offsets = posed_joints needs the estimator's joints in every "
                       "detection; this source has none (use template or body_model)");
    std::vector<double> global(static_cast<size_t>(T) * J * 9);
    std::vector<double> fk(static_cast<size_t>(T) * J * 3);
    const std::vector<double> unit = core::RestOffsets(skeleton);
    const std::vector<double> zero_root(static_cast<size_t>(T) * 3, 0.0);
    core::ForwardKinematicsMatrices(skeleton.parents, T, rotations.data(), unit.data(),
                                    zero_root.data(), fk.data(), global.data());
    offsets = core::RestOffsetsFromPosedJoints(skeleton, T, rel_joints.data(), global.data(),
                                               out.motion.valid.data());
  } else if (rest == "body_model") {
    if (body_model == nullptr)
      throw UsageError("rest_offsets = body_model needs --body-model FILE.npz");
    offsets = RestOffsetsFromBetas(*body_model, betas.data(), 10);
  } else {
    double height = Median(heights);
    if (!std::isfinite(height)) height = core::kDefaultHeightM;
    // The template takes [0.3, 3] m; outside, the estimate is broken.
    if (!(height >= 0.3 && height <= 3.0))
      throw InputError(obs.source, "height",
                       "the standing height estimated from the estimator's joints is " +
                           Fixed(height, 3) + " m, expected [0.3, 3] m");
    offsets = core::RestOffsets(skeleton, height);
  }

  core::ActorMotion& m = out.motion;
  m.rest_offsets.assign(offsets.begin(), offsets.end());
  m.root.assign(root.begin(), root.end());
  m.rotations_6d.resize(static_cast<size_t>(T) * J * 6);
  std::vector<double> sixd(static_cast<size_t>(T) * J * 6);
  core::RotationMatricesToSixd(rotations.data(), static_cast<int64_t>(T) * J, sixd.data());
  std::copy(sixd.begin(), sixd.end(), m.rotations_6d.begin());
  m.joints.resize(static_cast<size_t>(T) * J * 3);
  core::ForwardKinematicsSixd(skeleton.parents, T, m.rotations_6d.data(), m.rest_offsets.data(),
                              m.root.data(), m.joints.data());
  return out;
}

// Longest run of frames without the actor, leading and trailing runs included.
int LongestMissingRun(const std::vector<uint8_t>& valid) {
  int longest = 0, run = 0;
  for (const uint8_t v : valid) {
    run = v ? 0 : run + 1;
    longest = std::max(longest, run);
  }
  return longest;
}

bool ReleaseView(const FilterOptions& f, int camera, int replication) {
  for (size_t i = 0; i + 1 < f.release_views.size(); i += 2)
    if (f.release_views[i] == camera && f.release_views[i + 1] == replication) return true;
  return false;
}


// A stage's way out: the video's reject.
struct Rejection {
  std::string reason, detail;
};

// The estimator files of the video, or the reason there are none.
std::optional<Rejection> ReadVideo(const VideoJob& job, const PrepOptions& options,
                                   VideoObservations* obs) {
  try {
    if (options.source == "expose") {
      ExposeReadOptions read;
      read.camera = options.camera;
      read.first_frame_number = options.first_frame_number;
      *obs = ReadExposeVideo(job.folder, job.name, read);
    } else {
      VibeReadOptions read;
      read.camera = options.camera;
      const std::string pkl = (fs::path(job.folder) / kVibeFile).string();
      std::error_code ec;
      if (!fs::exists(pkl, ec))
        return Rejection{"empty_video", "no " + std::string(kVibeFile) + " in " + job.folder};
      *obs = ReadVibeVideo(pkl, job.name, read);
    }
  } catch (const InputError& e) {
    std::error_code ec;
    const bool empty = fs::is_directory(job.folder, ec) && fs::is_empty(job.folder, ec);
    return Rejection{empty ? "empty_video" : "bad_input", e.what()};
  }
  return std::nullopt;
}

// The class's actors among the tracked people; every person left out is a
// row of *rejects ("<video>/track <k>").
struct ChosenActors {
  std::vector<Track> tracks;
  ActorSelection selection;
  int first = 0, frames = 0;  // The actors' span of frame numbers.
};

std::optional<Rejection> ChooseActors(const VideoJob& job, const VideoObservations& obs,
                                      const PrepOptions& options, ChosenActors* out,
                                      std::vector<core::Reject>* rejects) {
  out->tracks = TrackDetections(obs, options.tracking);
  const std::vector<Track>& tracks = out->tracks;
  out->selection = SelectActors(tracks, obs, job.actors, options.tracking);
  const ActorSelection& selection = out->selection;
  for (size_t i = 0; i < selection.dropped.size(); ++i) {
    const int k = selection.dropped[i];
    const std::string& why = selection.dropped_reason[i];
    const size_t colon = why.find(':');
    rejects->push_back(
        MakeReject(job.name + "/track " + std::to_string(k), why.substr(0, colon),
                   "frames " + std::to_string(tracks[k].first_frame) + "-" +
                       std::to_string(tracks[k].last_frame) + ", " +
                       std::to_string(tracks[k].detections.size()) + " detections; " +
                       (colon == std::string::npos ? why : why.substr(colon + 2))));
  }
  if (static_cast<int>(selection.actors.size()) < job.actors)
    return Rejection{"missing_actor", "the class has " + std::to_string(job.actors) + " actor(s); " +
                                          std::to_string(selection.actors.size()) +
                                          " usable track(s) found among " +
                                          std::to_string(tracks.size())};
  int first = std::numeric_limits<int>::max(), last = -1;
  for (const int a : selection.actors) {
    first = std::min(first, tracks[a].first_frame);
    last = std::max(last, tracks[a].last_frame);
  }
  out->first = first;
  out->frames = last - first + 1;
  // Frame numbers come from the files: bound the allocation they drive.
  if (out->frames > options.filters.max_frames)
    return Rejection{"too_long", "the actors span frames " + std::to_string(first) + "-" +
                                     std::to_string(last) + ", more than filters.max_frames " +
                                     std::to_string(options.filters.max_frames)};
  return std::nullopt;
}

// The sequence of the chosen actors, with its ids and splits; *fingers says
// whether every actor had finger estimates, *used counts their detections.
core::Sequence AssembleSequence(const VideoJob& job, const VideoObservations& obs,
                                const ChosenActors& chosen, const PrepOptions& options,
                                const core::Skeleton& skeleton, const BodyModel* body_model,
                                bool* fingers, int64_t* used) {
  core::Sequence seq;
  seq.name = job.name;
  seq.label = job.label;
  seq.num_frames = chosen.frames;
  seq.fps = options.fps;
  seq.setup = job.setup, seq.camera = job.camera, seq.performer = job.performer,
  seq.replication = job.replication;
  seq.splits = job.splits;
  *fingers = true;
  *used = 0;
  for (const int a : chosen.selection.actors) {
    ActorBuild b = BuildActor(skeleton, obs, chosen.tracks[a], chosen.first, chosen.frames, options,
                              body_model);
    *fingers &= b.has_fingers;
    *used += b.detections;
    seq.actors.push_back(std::move(b.motion));
  }
  return seq;
}

// Every filter measurement of a sequence (also stored as its columns).
struct FilterMeasurements {
  int gap = 0, shared = 0;
  double outliers = 0, facing = std::numeric_limits<double>::quiet_NaN(), bone = 0;
  double distance = std::numeric_limits<double>::quiet_NaN();
  bool release = false;
  std::string text;  // "frames ..., longest gap ..., ..." for reject details
};

FilterMeasurements MeasureFilters(const VideoJob& job, const core::Skeleton& skeleton,
                                  const FilterOptions& f, core::Sequence* seq) {
  FilterMeasurements m;
  auto& col = seq->columns;
  const int T = seq->num_frames;
  // Gaps over the whole sequence: an actor missing at its start or end
  // counts too (two actors need not be seen from the same frames).
  for (const core::ActorMotion& a : seq->actors) {
    m.gap = std::max(m.gap, LongestMissingRun(a.valid));
    m.outliers = std::max(m.outliers, OutlierFraction(skeleton, a, f.outliers));
    for (size_t j = 0; j + 2 < a.rest_offsets.size(); j += 3)
      m.bone = std::max<double>(
          m.bone, std::hypot(a.rest_offsets[j], a.rest_offsets[j + 1], a.rest_offsets[j + 2]));
  }
  for (int t = 0; t < T; ++t) {
    bool all = true;
    for (const core::ActorMotion& a : seq->actors) all &= a.valid[t] != 0;
    m.shared += all;
  }
  col["filter_shared_frames"] = m.shared;
  col["filter_longest_bone_m"] = m.bone;
  // One actor faces the camera; two face each other, and the scene faces
  // the camera when they stand side by side in the image.
  m.facing = seq->actors.size() == 2 ? PairFacingAngleDeg(skeleton, seq->actors[0], seq->actors[1])
                                     : FacingAngleDeg(skeleton, seq->actors[0]);
  col["filter_longest_gap_frames"] = m.gap;
  col["filter_outlier_fraction"] = m.outliers;
  col["filter_facing_angle_deg"] = m.facing;
  m.release = ReleaseView(f, job.camera, job.replication);
  col["filter_release_view"] = m.release ? 1.0 : 0.0;
  if (seq->actors.size() == 2)
    m.distance = MinActorDistanceM(seq->actors[0], seq->actors[1], skeleton.num_joints(),
                                   f.contact_quantile);
  col["filter_min_actor_distance_m"] = m.distance;
  // A NaN column is "not measured"; the validator accepts NaN only as that.
  for (auto it = col.begin(); it != col.end();)
    it = std::isfinite(it->second) ? std::next(it) : col.erase(it);
  m.text = "frames " + std::to_string(T) + ", longest gap " + std::to_string(m.gap) +
           ", outlier fraction " + Fixed(m.outliers, 3) + ", facing angle " + Fixed(m.facing) +
           " deg, camera " + std::to_string(job.camera) + " replication " +
           std::to_string(job.replication) +
           (seq->actors.size() == 2 ? ", actor distance " + Fixed(m.distance, 3) + " m" : "");
  return m;
}

// The first threshold the measurements fail, in the documented order.
std::optional<Rejection> FirstFailedFilter(const FilterMeasurements& m, const FilterOptions& f,
                                           int frames, size_t actors) {
  const std::string& measured = m.text;
  if (!(m.bone <= f.max_bone_length_m))
    return Rejection{"bad_skeleton", "a rest bone is " + Fixed(m.bone, 3) + " m long, more than " +
                                         Fixed(f.max_bone_length_m, 3) + " m; measured: " + measured};
  if (frames < f.min_frames)
    return Rejection{"too_short", "fewer than " + std::to_string(f.min_frames) +
                                      " frames; measured: " + measured};
  if (actors == 2 && m.shared < f.min_frames)
    return Rejection{"too_short", "the actors are seen together in " + std::to_string(m.shared) +
                                      " frames, fewer than " + std::to_string(f.min_frames) +
                                      "; measured: " + measured};
  if (m.gap > f.max_gap_frames)
    return Rejection{"gap", "an actor is missing more than " + std::to_string(f.max_gap_frames) +
                                " frames in a row; measured: " + measured};
  if (m.outliers > f.max_outlier_fraction)
    return Rejection{"low_quality", "outlier fraction above " + Fixed(f.max_outlier_fraction, 3) +
                                        "; measured: " + measured};
  const bool check_release = f.front_facing_mode == "release" || f.front_facing_mode == "both";
  const bool check_angle = f.front_facing_mode == "geometric" || f.front_facing_mode == "both";
  if (check_release && !m.release)
    return Rejection{"not_front_facing",
                     "(camera, replication) is not a front view of the release rule; measured: " + measured};
  if (check_angle && !(m.facing <= f.max_facing_angle_deg))
    return Rejection{"not_front_facing", "facing angle above " + Fixed(f.max_facing_angle_deg) +
                                             " deg; measured: " + measured};
  if (f.contact_enabled && actors == 2 && m.distance < f.contact_min_distance_m)
    return Rejection{"contact", "actors closer than " + Fixed(f.contact_min_distance_m, 3) +
                                    " m (body contact); measured: " + measured};
  return std::nullopt;
}

}  // namespace

VideoResult ProcessVideo(const VideoJob& job, const PrepOptions& options,
                         const core::Skeleton& skeleton, const BodyModel* body_model) {
  VideoResult result;
  if (!job.rejects.empty()) {
    result.rejects = job.rejects;
    return result;
  }
  auto reject = [&](const Rejection& r) {
    result.rejects.push_back(MakeReject(job.name, r.reason, r.detail));
    return result;
  };
  try {
    VideoObservations obs;
    if (auto r = ReadVideo(job, options, &obs)) return reject(*r);
    for (const ObservationProblem& p : obs.problems)
      result.rejects.push_back(MakeReject(job.name + "/" + p.item, p.reason, p.detail));
    result.detections = static_cast<int64_t>(obs.detections.size());
    if (obs.detections.empty())
      return reject({"empty_video",
                     "no usable detection in " + std::to_string(obs.files) + " estimator file(s)"});

    ChosenActors chosen;
    if (auto r = ChooseActors(job, obs, options, &chosen, &result.rejects)) return reject(*r);

    bool fingers = true;
    int64_t used = 0;
    core::Sequence seq =
        AssembleSequence(job, obs, chosen, options, skeleton, body_model, &fingers, &used);
    auto& col = seq.columns;
    col["filter_detections"] = static_cast<double>(result.detections);
    col["filter_actor_detections"] = static_cast<double>(used);
    col["filter_tracks"] = static_cast<double>(chosen.tracks.size());
    col["filter_dropped_tracks"] = static_cast<double>(chosen.selection.dropped.size());
    col["filter_no_fingers"] = fingers ? 0.0 : 1.0;
    col["filter_start_frame"] = chosen.first;
    const FilterMeasurements m = MeasureFilters(job, skeleton, options.filters, &seq);
    if (auto r = FirstFailedFilter(m, options.filters, seq.num_frames, seq.actors.size()))
      return reject(*r);

    if (options.refine) {
      refine::RefineOptions r = options.refine_options;
      if (!fingers) r.fingers = "keep";  // No finger estimate: nothing to refine.
      const refine::SequenceSummary s = refine::RefineSequence(skeleton, &seq, r);
      if (s.rejected) return reject({"refine_failed", s.reject_detail});
    }
    result.sequences.push_back(std::move(seq));
  } catch (const InputError& e) {
    return reject({"bad_input", e.what()});
  } catch (const UsageError&) {
    throw;
  } catch (const core::EnvironmentError&) {
    throw;  // The machine's failure, not the video's: never a reject.
  } catch (const std::exception& e) {
    return reject({"internal_error", e.what()});
  }
  return result;
}

}  // namespace dsag::prep
