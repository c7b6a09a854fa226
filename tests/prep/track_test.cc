// Tracking and actor selection: hand-made scenes (crossing paths, gaps,
// spurious detections, ties, bad input) and the synth corpus, whose every
// detection knows the person it belongs to.
#include "prep/track.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "synth/corpus.h"
#include "tests/synth/detections.h"

namespace dsag::prep {
namespace {

constexpr double kFocal = 1050.0;

// A person whose pelvis is at (x, y, z) in the camera frame (metres), as a
// detection with the box a 1.7 m tall person there would have.
Detection PersonAt(int frame, double x, double y, double z) {
  Detection d;
  d.frame = frame;
  d.root = {x, y, z};
  d.box = {kFocal * x / z + 960.0, kFocal * (y - 0.1) / z + 540.0, kFocal * 0.6 / z,
           kFocal * 1.7 / z};
  d.source = "scene";
  return d;
}

// Detections sorted by frame; within a frame in the order given.
VideoObservations Video(std::vector<Detection> dets) {
  std::stable_sort(dets.begin(), dets.end(),
                   [](const Detection& a, const Detection& b) { return a.frame < b.frame; });
  VideoObservations v;
  v.video = "scene";
  v.source = "scene";
  for (const Detection& d : dets) v.num_frames = std::max(v.num_frames, d.frame + 1);
  v.detections = std::move(dets);
  return v;
}

// Which hand-made person (the tag we keep in source_track) each track holds.
std::vector<std::set<int>> PeopleOf(const std::vector<Track>& tracks, const VideoObservations& v) {
  std::vector<std::set<int>> out;
  for (const Track& t : tracks) {
    std::set<int> people;
    for (int i : t.detections) people.insert(v.detections[i].source_track);
    out.push_back(people);
  }
  return out;
}

void ExpectWellFormed(const std::vector<Track>& tracks, const VideoObservations& v) {
  std::vector<int> owner(v.detections.size(), -1);
  for (size_t k = 0; k < tracks.size(); ++k) {
    const Track& t = tracks[k];
    ASSERT_FALSE(t.detections.empty());
    EXPECT_EQ(t.frames, static_cast<int>(t.detections.size()));
    EXPECT_EQ(t.first_frame, v.detections[t.detections.front()].frame);
    EXPECT_EQ(t.last_frame, v.detections[t.detections.back()].frame);
    for (size_t i = 0; i < t.detections.size(); ++i) {
      const int d = t.detections[i];
      EXPECT_EQ(owner[d], -1) << "detection " << d << " in two tracks";
      owner[d] = static_cast<int>(k);
      if (i > 0) {
        EXPECT_LT(v.detections[t.detections[i - 1]].frame, v.detections[d].frame);
      }
    }
    if (k > 0) {
      const Track& p = tracks[k - 1];
      EXPECT_TRUE(p.first_frame < t.first_frame ||
                  (p.first_frame == t.first_frame && p.detections[0] < t.detections[0]));
    }
  }
  for (size_t d = 0; d < owner.size(); ++d) EXPECT_GE(owner[d], 0) << "detection " << d;
}

TEST(TrackerOptionsTest, DefaultsAreSoundAndBadValuesAreNamed) {
  EXPECT_EQ(TrackerOptions().Check(), "");
  TrackerOptions o;
  o.max_gap_frames = -1;
  EXPECT_NE(o.Check().find("max_gap_frames"), std::string::npos);
  o = TrackerOptions();
  o.max_size_ratio = 0.5;
  EXPECT_NE(o.Check().find("max_size_ratio"), std::string::npos);
  o = TrackerOptions();
  o.velocity_window = 1;
  EXPECT_NE(o.Check(), "");
  EXPECT_THROW(TrackDetections(Video({PersonAt(0, 0, 0, 3)}), o), core::UsageError);
}

TEST(TrackTest, CrossingPathsKeepTheirIdentities) {
  // Two people walk across each other, 0.3 m apart in depth, over 80 frames;
  // the detector reports them in alternating order.
  std::vector<Detection> dets;
  for (int t = 0; t < 80; ++t) {
    const double s = -1.6 + 3.2 * t / 79.0;
    Detection a = PersonAt(t, s, 0.0, 3.5), b = PersonAt(t, -s, 0.0, 3.8);
    a.source_track = 0;
    b.source_track = 1;
    if (t % 2 == 0) std::swap(a, b);
    dets.push_back(a);
    dets.push_back(b);
  }
  const VideoObservations v = Video(dets);
  const std::vector<Track> tracks = TrackDetections(v, TrackerOptions());
  ExpectWellFormed(tracks, v);
  ASSERT_EQ(tracks.size(), 2u);
  const auto people = PeopleOf(tracks, v);
  EXPECT_EQ(people[0].size(), 1u);
  EXPECT_EQ(people[1].size(), 1u);
  EXPECT_NE(*people[0].begin(), *people[1].begin());
  EXPECT_EQ(tracks[0].frames, 80);
  EXPECT_EQ(tracks[1].frames, 80);
}

TEST(TrackTest, ShortGapContinuesAndLongGapIsStitchedWhenPositionsAgree) {
  std::vector<Detection> dets;
  auto walk = [](int t) { return -1.0 + 0.01 * t; };  // 0.3 m/s to the right.
  for (int t = 0; t < 200; ++t) {
    const bool short_gap = t >= 30 && t < 40;   // 10 frames <= max_gap_frames.
    const bool long_gap = t >= 100 && t < 150;  // 50 frames > max_gap_frames.
    if (short_gap || long_gap) continue;
    dets.push_back(PersonAt(t, walk(t), 0.0, 3.5));
  }
  const VideoObservations v = Video(dets);
  TrackerOptions o;
  std::vector<Track> tracks = TrackDetections(v, o);
  ExpectWellFormed(tracks, v);
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].fragments, 2);
  EXPECT_EQ(tracks[0].frames, 140);
  EXPECT_EQ(tracks[0].first_frame, 0);
  EXPECT_EQ(tracks[0].last_frame, 199);

  o.stitch = false;
  tracks = TrackDetections(v, o);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].last_frame, 99);
  EXPECT_EQ(tracks[1].first_frame, 150);
}

TEST(TrackTest, LongGapIsNotStitchedWhenThePersonReappearsElsewhere) {
  std::vector<Detection> dets;
  for (int t = 0; t < 60; ++t) dets.push_back(PersonAt(t, -1.0, 0.0, 3.5));
  for (int t = 120; t < 180; ++t) dets.push_back(PersonAt(t, 1.5, 0.0, 3.5));  // 2.5 m away.
  const VideoObservations v = Video(dets);
  const std::vector<Track> tracks = TrackDetections(v, TrackerOptions());
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].fragments, 1);
  EXPECT_EQ(tracks[1].fragments, 1);
}

TEST(SelectActorsTest, SpuriousFiveFrameTrackIsDroppedAsShort) {
  std::vector<Detection> dets;
  for (int t = 0; t < 100; ++t) {
    dets.push_back(PersonAt(t, -0.6, 0.0, 3.5));
    dets.push_back(PersonAt(t, 0.6, 0.0, 3.5));
    if (t >= 40 && t < 45) dets.push_back(PersonAt(t, 0.0, 0.0, 2.0));  // Close, large boxes.
  }
  const VideoObservations v = Video(dets);
  const TrackerOptions o;
  const std::vector<Track> tracks = TrackDetections(v, o);
  ASSERT_EQ(tracks.size(), 3u);
  const ActorSelection s = SelectActors(tracks, v, 2, o);
  ASSERT_EQ(s.actors.size(), 2u);
  ASSERT_EQ(s.dropped.size(), 1u);
  EXPECT_EQ(tracks[s.dropped[0]].frames, 5);
  EXPECT_EQ(s.dropped_reason[0].rfind("short_track:", 0), 0u) << s.dropped_reason[0];
  // Asking for three actors leaves the video short of one.
  const ActorSelection three = SelectActors(tracks, v, 3, o);
  EXPECT_EQ(three.actors.size(), 2u);
}

TEST(SelectActorsTest, BystanderFurtherBackIsNotAnActorAndActorsGoLeftToRight) {
  std::vector<Detection> dets;
  for (int t = 0; t < 120; ++t) {
    // The right-hand performer is read first and starts first.
    Detection right = PersonAt(t, 0.7, 0.0, 3.4);
    right.source_track = 0;
    dets.push_back(right);
    if (t >= 2) {
      Detection left = PersonAt(t, -0.7, 0.0, 3.6);
      left.source_track = 1;
      dets.push_back(left);
    }
    Detection bystander = PersonAt(t, 0.2, 0.0, 5.6);  // In every frame, 2 m further back.
    bystander.source_track = 2;
    dets.push_back(bystander);
  }
  const VideoObservations v = Video(dets);
  const TrackerOptions o;
  const std::vector<Track> tracks = TrackDetections(v, o);
  ASSERT_EQ(tracks.size(), 3u);
  const ActorSelection s = SelectActors(tracks, v, 2, o);
  ASSERT_EQ(s.actors.size(), 2u);
  EXPECT_EQ(v.detections[tracks[s.actors[0]].detections[0]].source_track, 1);  // Left first.
  EXPECT_EQ(v.detections[tracks[s.actors[1]].detections[0]].source_track, 0);
  ASSERT_EQ(s.dropped.size(), 1u);
  EXPECT_EQ(v.detections[tracks[s.dropped[0]].detections[0]].source_track, 2);
  EXPECT_EQ(s.dropped_reason[0].rfind("not_actor:", 0), 0u) << s.dropped_reason[0];
}

TEST(TrackTest, TiesGoToTheLowerIndexAndRepeatIdentically) {
  // Two identical people in the same place in every frame: the first track
  // keeps the first detection of each frame.
  std::vector<Detection> dets;
  for (int t = 0; t < 30; ++t) {
    dets.push_back(PersonAt(t, 0.0, 0.0, 3.5));
    dets.push_back(PersonAt(t, 0.0, 0.0, 3.5));
  }
  const VideoObservations v = Video(dets);
  const TrackerOptions o;
  const std::vector<Track> tracks = TrackDetections(v, o);
  ASSERT_EQ(tracks.size(), 2u);
  for (int t = 0; t < 30; ++t) {
    EXPECT_EQ(tracks[0].detections[t], 2 * t);
    EXPECT_EQ(tracks[1].detections[t], 2 * t + 1);
  }
  const ActorSelection s = SelectActors(tracks, v, 2, o);
  EXPECT_EQ(s.actors, (std::vector<int>{0, 1}));  // Equal score and x: track order.
  for (int k = 0; k < 3; ++k) {
    const std::vector<Track> again = TrackDetections(v, o);
    ASSERT_EQ(again.size(), tracks.size());
    for (size_t i = 0; i < again.size(); ++i) EXPECT_EQ(again[i].detections, tracks[i].detections);
  }
}

TEST(TrackTest, BadDetectionsThrowInputErrorNamingTheField) {
  const TrackerOptions o;
  std::vector<Detection> dets = {PersonAt(0, 0, 0, 3), PersonAt(1, 0, 0, 3)};
  dets[1].root[2] = std::numeric_limits<double>::quiet_NaN();
  try {
    TrackDetections(Video(dets), o);
    FAIL() << "no throw";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "root");
    EXPECT_EQ(e.source(), "scene");
  }
  dets = {PersonAt(0, 0, 0, 3)};
  dets[0].box[3] = 0.0;
  EXPECT_THROW(TrackDetections(Video(dets), o), core::InputError);
  dets = {PersonAt(0, 0, 0, 3)};
  dets[0].frame = -4;
  EXPECT_THROW(TrackDetections(Video(dets), o), core::InputError);
  // A frame with more people than any video has.
  TrackerOptions few;
  few.max_detections_per_frame = 3;
  dets.clear();
  for (int k = 0; k < 4; ++k) dets.push_back(PersonAt(7, 0.5 * k, 0, 3));
  try {
    TrackDetections(Video(dets), few);
    FAIL() << "no throw";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "frame");
    EXPECT_NE(std::string(e.what()).find("4 detections in frame 7"), std::string::npos);
  }
  dets.pop_back();
  EXPECT_EQ(TrackDetections(Video(dets), few).size(), 3u);
  // A track naming a detection the video lacks.
  Track bad;
  bad.detections = {5};
  bad.frames = 1;
  EXPECT_THROW(SelectActors({bad}, Video({PersonAt(0, 0, 0, 3)}), 1, o), core::InputError);
  EXPECT_THROW(SelectActors({}, Video({}), 0, o), core::UsageError);
  EXPECT_TRUE(TrackDetections(Video({}), o).empty());
}

// ---------------------------------------------------------------------------
// The synth corpus.
// ---------------------------------------------------------------------------

synth::SynthOptions CorpusOptions() {
  synth::SynthOptions o;
  o.corpus.classes = 20;  // Includes the six two-person classes.
  o.corpus.per_class = 12;
  o.corpus.seed = 5;
  o.corruption.spurious_probability = 0.5;  // More bystanders than the default.
  o.corruption.gap_probability = 0.5;
  return o;
}

struct CorpusScore {
  int sequences = 0, two_person = 0, with_bystander = 0, with_gap = 0;
  int64_t actor_detections = 0;  // Ground-truth actor detections.
  int64_t assigned = 0;          // Detections in the selected actor tracks.
  int64_t correct = 0;           // ... of the actor the track stands for.
  int64_t bystander_in_actor = 0;
  int wrong_order = 0;  // Two-person sequences not ordered left to right.
};

TEST(TrackSynthTest, SelectsTheActorsOfEverySequenceFrameByFrame) {
  const synth::SynthOptions options = CorpusOptions();
  const auto classes = synth::MakeSynthClasses(options.corpus.classes);
  const auto plans = synth::PlanSynthCorpus(options, classes);
  const TrackerOptions o;
  CorpusScore score;
  for (const synth::SynthSequencePlan& plan : plans) {
    const synth::SynthSequence s = synth::MakeSynthSequence(options, classes, plan);
    const synth::SynthObservation& obs = s.observation;
    const SynthVideo sv = VideoFromSynth(obs, plan.name);
    const int A = s.row.actors;
    ++score.sequences;
    score.two_person += A == 2;
    score.with_bystander += static_cast<int>(obs.people.size()) > A;
    score.with_gap +=
        std::any_of(obs.defects.begin(), obs.defects.end(),
                    [&](const synth::SynthDefect& d) { return d.kind == "gap" && d.person < A; });

    const std::vector<Track> tracks = TrackDetections(sv.video, o);
    ExpectWellFormed(tracks, sv.video);
    const ActorSelection sel = SelectActors(tracks, sv.video, A, o);
    ASSERT_EQ(static_cast<int>(sel.actors.size()), A) << plan.name;

    // Each actor track stands for the person most of its detections are:
    // one permutation per sequence.
    std::vector<int> stands_for;
    for (int k : sel.actors) {
      std::map<int, int> votes;
      for (int i : tracks[k].detections) ++votes[sv.person[i]];
      int best = -1, most = -1;
      for (const auto& [p, n] : votes)
        if (n > most) best = p, most = n;
      stands_for.push_back(best);
    }
    std::set<int> distinct(stands_for.begin(), stands_for.end());
    EXPECT_EQ(static_cast<int>(distinct.size()), A) << plan.name;
    for (int p : stands_for) EXPECT_LT(p, A) << plan.name << ": a bystander selected";

    for (size_t i = 0; i < sv.person.size(); ++i) score.actor_detections += sv.person[i] < A;
    for (int a = 0; a < A; ++a) {
      for (int i : tracks[sel.actors[a]].detections) {
        ++score.assigned;
        score.correct += sv.person[i] == stands_for[a];
        score.bystander_in_actor += sv.person[i] >= A;
      }
    }
    if (A == 2) {
      // The rule: actor 1 is further left in the image, over the frames both
      // are seen (from the ground truth of each detection).
      std::map<int, double> x[2];
      for (size_t i = 0; i < sv.person.size(); ++i)
        if (sv.person[i] < 2)
          x[sv.person[i]][sv.video.detections[i].frame] = sv.video.detections[i].box[0];
      double mean[2] = {0, 0};
      int shared = 0;
      for (const auto& [f, v0] : x[0]) {
        auto it = x[1].find(f);
        if (it == x[1].end()) continue;
        mean[0] += v0;
        mean[1] += it->second;
        ++shared;
      }
      const int left = mean[0] <= mean[1] ? 0 : 1;
      score.wrong_order += stands_for[0] != left;
    }
  }
  const double precision = static_cast<double>(score.correct) / score.assigned;
  const double coverage = static_cast<double>(score.correct) / score.actor_detections;
  std::printf(
      "synth tracking: %d sequences (%d two-person, %d with a bystander, %d with gaps), "
      "precision %.5f, coverage %.5f, bystander detections in actor tracks %lld\n",
      score.sequences, score.two_person, score.with_bystander, score.with_gap, precision, coverage,
      static_cast<long long>(score.bystander_in_actor));
  EXPECT_EQ(score.sequences, 240);
  EXPECT_GE(score.two_person, 60);
  EXPECT_GE(score.with_bystander, 80);
  EXPECT_GE(score.with_gap, 80);
  EXPECT_GE(precision, 0.99);
  EXPECT_GE(coverage, 0.99);
  EXPECT_EQ(score.bystander_in_actor, 0);
  EXPECT_EQ(score.wrong_order, 0);
}

// Fraction of the actors' detections that land in their own actor track
// (the track's majority person), over a corpus.
double ActorCoverage(const synth::SynthOptions& options, const TrackerOptions& o) {
  const auto classes = synth::MakeSynthClasses(options.corpus.classes);
  int64_t total = 0, correct = 0;
  for (const synth::SynthSequencePlan& plan : synth::PlanSynthCorpus(options, classes)) {
    const synth::SynthSequence s = synth::MakeSynthSequence(options, classes, plan);
    const SynthVideo sv = VideoFromSynth(s.observation, plan.name);
    const int A = s.row.actors;
    const std::vector<Track> tracks = TrackDetections(sv.video, o);
    for (int p : sv.person) total += p < A;
    for (int k : SelectActors(tracks, sv.video, A, o).actors) {
      std::map<int, int> votes;
      for (int i : tracks[k].detections) ++votes[sv.person[i]];
      int most = 0;
      for (const auto& [p, n] : votes)
        if (p < A) most = std::max(most, n);
      correct += most;
    }
  }
  return static_cast<double>(correct) / total;
}

TEST(TrackSynthTest, StitchingRejoinsTracksThatEndedInAGap) {
  // With tracks ending after 5 unseen frames, every planted gap (3..15
  // frames) splits an actor; stitching puts the pieces back together.
  synth::SynthOptions options = CorpusOptions();
  options.corpus.per_class = 4;
  TrackerOptions o;
  o.max_gap_frames = 5;
  const double stitched = ActorCoverage(options, o);
  o.stitch = false;
  const double unstitched = ActorCoverage(options, o);
  std::printf("coverage with max_gap_frames 5: stitched %.4f, not stitched %.4f\n", stitched,
              unstitched);
  EXPECT_GE(stitched, 0.98);
  EXPECT_LT(unstitched, 0.93);
}

TEST(TrackSynthTest, ResultDoesNotDependOnTheDetectorOrderWithinAFrame) {
  const synth::SynthOptions options = CorpusOptions();
  const auto classes = synth::MakeSynthClasses(options.corpus.classes);
  const auto plans = synth::PlanSynthCorpus(options, classes);
  const TrackerOptions o;
  std::mt19937 rng(11);
  int compared = 0;
  for (size_t k = 0; k < plans.size(); k += 11) {
    const synth::SynthSequence s = synth::MakeSynthSequence(options, classes, plans[k]);
    synth::SynthObservation shuffled = s.observation;
    for (size_t b = 0; b < shuffled.detections.size();) {
      size_t e = b;
      while (e < shuffled.detections.size() &&
             shuffled.detections[e].frame == shuffled.detections[b].frame)
        ++e;
      std::shuffle(shuffled.detections.begin() + b, shuffled.detections.begin() + e, rng);
      b = e;
    }
    // Tracks as sets of (frame, person): the same whatever the order.
    auto content = [](const synth::SynthObservation& obs) {
      const SynthVideo sv = VideoFromSynth(obs, "v");
      std::set<std::vector<std::pair<int, int>>> out;
      for (const Track& t : TrackDetections(sv.video, TrackerOptions())) {
        std::vector<std::pair<int, int>> items;
        for (int i : t.detections) items.emplace_back(sv.video.detections[i].frame, sv.person[i]);
        out.insert(items);
      }
      return out;
    };
    EXPECT_EQ(content(s.observation), content(shuffled)) << plans[k].name;
    ++compared;
  }
  EXPECT_GE(compared, 15);
}

}  // namespace
}  // namespace dsag::prep
