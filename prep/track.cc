#include "prep/track.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <tuple>

#include "core/error.h"
#include "prep/assignment.h"

namespace dsag::prep {
namespace {

double Square(double x) { return x * x; }

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

const std::string& SourceOf(const VideoObservations& video, const Detection& d) {
  return d.source.empty() ? video.source : d.source;
}

void CheckDetection(const VideoObservations& video, const Detection& d, size_t index) {
  const std::string where =
      "detection " + std::to_string(index) + " (frame " + std::to_string(d.frame) + ")";
  if (d.frame < 0)
    throw core::InputError(
        SourceOf(video, d), "frame",
        where + ": expected a frame index >= 0, found " + std::to_string(d.frame));
  for (double v : d.box)
    if (!std::isfinite(v))
      throw core::InputError(SourceOf(video, d), "box",
                             where + ": expected finite values, found " + Num(v));
  if (!(d.box[3] > 0.0))
    throw core::InputError(SourceOf(video, d), "box",
                           where + ": expected a positive box height, found " + Num(d.box[3]));
  for (double v : d.root)
    if (!std::isfinite(v))
      throw core::InputError(SourceOf(video, d), "root",
                             where + ": expected finite values, found " + Num(v));
}

// One matched detection, as the prediction uses it.
struct Sample {
  int frame;
  double cx, cy, h;
  double root[3];
};

struct LiveTrack {
  std::vector<int> detections;
  std::vector<Sample> recent;  // The last velocity_window samples.
  int last_frame = 0;
};

struct Prediction {
  double cx, cy, h;
  double root[3];
};

Prediction Predict(const LiveTrack& track, int frame, const TrackerOptions& o) {
  const std::vector<Sample>& s = track.recent;
  const int n = static_cast<int>(s.size());
  Prediction p{};
  double fbar = 0, cx = 0, cy = 0, h = 0, r[3] = {0, 0, 0};
  for (const Sample& x : s) {
    fbar += x.frame;
    cx += x.cx;
    cy += x.cy;
    h += x.h;
    for (int k = 0; k < 3; ++k) r[k] += x.root[k];
  }
  fbar /= n;
  p.cx = cx / n;
  p.cy = cy / n;
  p.h = h / n;
  for (int k = 0; k < 3; ++k) p.root[k] = r[k] / n;
  const Sample& last = s.back();
  if (!o.constant_velocity || n < 2) {
    p.cx = last.cx;
    p.cy = last.cy;
    for (int k = 0; k < 3; ++k) p.root[k] = last.root[k];
    return p;
  }
  // Least-squares line per quantity, evaluated at the (capped) frame.
  double sff = 0, scx = 0, scy = 0, sr[3] = {0, 0, 0};
  for (const Sample& x : s) {
    const double df = x.frame - fbar;
    sff += df * df;
    scx += df * (x.cx - p.cx);
    scy += df * (x.cy - p.cy);
    for (int k = 0; k < 3; ++k) sr[k] += df * (x.root[k] - p.root[k]);
  }
  const double at = std::min(frame, last.frame + o.max_prediction_frames) - fbar;
  p.cx += scx / sff * at;
  p.cy += scy / sff * at;
  for (int k = 0; k < 3; ++k) p.root[k] += sr[k] / sff * at;
  return p;
}

double Distance3(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Mean root and box height of detections [begin, end) of a track.
struct Window {
  double root[3] = {0, 0, 0};
  double h = 0;
};

Window MeanOf(const VideoObservations& video, const std::vector<int>& dets, size_t begin,
              size_t end) {
  Window w;
  for (size_t i = begin; i < end; ++i) {
    const Detection& d = video.detections[dets[i]];
    for (int k = 0; k < 3; ++k) w.root[k] += d.root[k];
    w.h += d.box[3];
  }
  const double n = static_cast<double>(end - begin);
  for (double& v : w.root) v /= n;
  w.h /= n;
  return w;
}

Track Summarise(const VideoObservations& video, std::vector<int> dets, int fragments) {
  Track t;
  t.detections = std::move(dets);
  t.frames = static_cast<int>(t.detections.size());
  t.first_frame = video.detections[t.detections.front()].frame;
  t.last_frame = video.detections[t.detections.back()].frame;
  t.fragments = fragments;
  for (int i : t.detections) {
    const Detection& d = video.detections[i];
    t.mean_box_height += d.box[3];
    t.mean_center_x += d.box[0];
    for (int k = 0; k < 3; ++k) t.mean_root[k] += d.root[k];
  }
  t.mean_box_height /= t.frames;
  t.mean_center_x /= t.frames;
  for (double& v : t.mean_root) v /= t.frames;
  return t;
}

}  // namespace

std::string TrackerOptions::Check() const {
  auto pos = [](double v) { return v > 0.0 && std::isfinite(v); };
  auto nonneg = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (!pos(max_center_distance) || !nonneg(center_distance_growth))
    return "tracker max_center_distance must be > 0 and center_distance_growth >= 0";
  if (!(max_size_ratio >= 1.0) || !std::isfinite(max_size_ratio))
    return "tracker max_size_ratio must be >= 1, got " + Num(max_size_ratio);
  if (!pos(max_root_distance_m) || !nonneg(root_distance_growth_m))
    return "tracker max_root_distance_m must be > 0 and root_distance_growth_m >= 0";
  if (!nonneg(center_weight) || !nonneg(root_weight) || center_weight + root_weight <= 0.0)
    return "tracker center_weight and root_weight must be >= 0, not both 0";
  if (velocity_window < 2) return "tracker velocity_window must be >= 2";
  if (max_prediction_frames < 0) return "tracker max_prediction_frames must be >= 0";
  if (max_gap_frames < 0) return "tracker max_gap_frames must be >= 0";
  if (max_detections_per_frame < 1) return "tracker max_detections_per_frame must be >= 1";
  if (stitch_max_gap_frames < 0) return "tracker stitch_max_gap_frames must be >= 0";
  if (stitch_window < 1) return "tracker stitch_window must be >= 1";
  if (!pos(stitch_max_root_distance_m) || !nonneg(stitch_root_distance_growth_m))
    return "tracker stitch_max_root_distance_m must be > 0 and stitch_root_distance_growth_m >= 0";
  if (min_track_frames < 1) return "tracker min_track_frames must be >= 1";
  return "";
}

std::vector<Track> TrackDetections(const VideoObservations& video, const TrackerOptions& o) {
  const std::string problem = o.Check();
  if (!problem.empty()) throw core::UsageError(problem);
  const size_t n = video.detections.size();
  if (n > static_cast<size_t>(std::numeric_limits<int>::max()))
    throw core::InputError(video.source, "detections", "more than 2^31 detections");
  for (size_t i = 0; i < n; ++i) CheckDetection(video, video.detections[i], i);

  // Detections by frame, reading order within a frame.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return video.detections[a].frame < video.detections[b].frame;
  });

  std::vector<LiveTrack> live;          // In creation order.
  std::vector<std::vector<int>> ended;  // Detections of finished tracks.
  std::vector<int> creation;            // Creation index of each live track.
  std::vector<int> ended_creation;
  int created = 0;
  std::vector<double> cost;
  for (size_t begin = 0; begin < n;) {
    const int frame = video.detections[order[begin]].frame;
    size_t end = begin;
    while (end < n && video.detections[order[end]].frame == frame) ++end;
    const int cols = static_cast<int>(end - begin);
    if (cols > o.max_detections_per_frame) {
      const Detection& d = video.detections[order[begin]];
      throw core::InputError(SourceOf(video, d), "frame",
                             std::to_string(cols) + " detections in frame " +
                                 std::to_string(frame) + ", expected at most " +
                                 std::to_string(o.max_detections_per_frame) +
                                 " (max_detections_per_frame)");
    }

    // End tracks unseen for too long (keeps creation order).
    std::vector<LiveTrack> still;
    std::vector<int> still_creation;
    for (size_t k = 0; k < live.size(); ++k) {
      if (frame - live[k].last_frame > o.max_gap_frames) {
        ended.push_back(std::move(live[k].detections));
        ended_creation.push_back(creation[k]);
      } else {
        still.push_back(std::move(live[k]));
        still_creation.push_back(creation[k]);
      }
    }
    live = std::move(still);
    creation = std::move(still_creation);

    const int rows = static_cast<int>(live.size());
    cost.assign(static_cast<size_t>(rows) * cols, kInf);
    for (int r = 0; r < rows; ++r) {
      const Prediction p = Predict(live[r], frame, o);
      const int unseen = frame - live[r].last_frame - 1;
      const double center_gate = o.max_center_distance + o.center_distance_growth * unseen;
      const double root_gate = o.max_root_distance_m + o.root_distance_growth_m * unseen;
      for (int c = 0; c < cols; ++c) {
        const Detection& d = video.detections[order[begin + c]];
        const double dc = std::hypot(d.box[0] - p.cx, d.box[1] - p.cy) / p.h;
        const double ratio = std::max(d.box[3] / p.h, p.h / d.box[3]);
        const double dr = Distance3(d.root.data(), p.root);
        if (dc > center_gate || ratio > o.max_size_ratio || dr > root_gate) continue;
        cost[static_cast<size_t>(r) * cols + c] = o.center_weight * dc + o.root_weight * dr;
      }
    }
    const std::vector<int> match = SolveAssignment(rows, cols, cost, kInf);
    std::vector<char> taken(cols, 0);
    auto add = [&](LiveTrack* t, int index) {
      const Detection& d = video.detections[index];
      t->detections.push_back(index);
      t->last_frame = d.frame;
      t->recent.push_back(
          {d.frame, d.box[0], d.box[1], d.box[3], {d.root[0], d.root[1], d.root[2]}});
      if (static_cast<int>(t->recent.size()) > o.velocity_window)
        t->recent.erase(t->recent.begin());
    };
    for (int r = 0; r < rows; ++r) {
      if (match[r] < 0) continue;
      taken[match[r]] = 1;
      add(&live[r], order[begin + match[r]]);
    }
    for (int c = 0; c < cols; ++c) {
      if (taken[c]) continue;
      live.emplace_back();
      creation.push_back(created++);
      add(&live.back(), order[begin + c]);
    }
    begin = end;
  }
  for (size_t k = 0; k < live.size(); ++k) {
    ended.push_back(std::move(live[k].detections));
    ended_creation.push_back(creation[k]);
  }
  // Fragments in creation order: by first frame, then reading order.
  std::vector<std::vector<int>> pieces(ended.size());
  for (size_t k = 0; k < ended.size(); ++k) pieces[ended_creation[k]] = std::move(ended[k]);
  const int m = static_cast<int>(pieces.size());

  // Stitching: candidate (earlier, later) pairs, closest first.
  std::vector<int> next(m, -1), prev(m, -1);
  if (o.stitch) {
    std::vector<Window> head(m), tail(m);
    for (int k = 0; k < m; ++k) {
      const size_t len = pieces[k].size();
      const size_t w = std::min<size_t>(len, o.stitch_window);
      head[k] = MeanOf(video, pieces[k], 0, w);
      tail[k] = MeanOf(video, pieces[k], len - w, len);
    }
    std::vector<std::tuple<double, int, int>> candidates;
    for (int a = 0; a < m; ++a) {
      const int a_last = video.detections[pieces[a].back()].frame;
      for (int b = 0; b < m; ++b) {
        const int b_first = video.detections[pieces[b].front()].frame;
        const int gap = b_first - a_last - 1;
        if (gap < 0 || gap > o.stitch_max_gap_frames) continue;
        const double d = Distance3(tail[a].root, head[b].root);
        if (d > o.stitch_max_root_distance_m + o.stitch_root_distance_growth_m * gap) continue;
        if (std::max(tail[a].h / head[b].h, head[b].h / tail[a].h) > o.max_size_ratio) continue;
        candidates.emplace_back(d, a, b);
      }
    }
    std::sort(candidates.begin(), candidates.end());
    for (const auto& [d, a, b] : candidates) {
      if (next[a] >= 0 || prev[b] >= 0) continue;
      next[a] = b;
      prev[b] = a;
    }
  }
  std::vector<Track> tracks;
  for (int k = 0; k < m; ++k) {
    if (prev[k] >= 0) continue;  // Not the head of a chain.
    std::vector<int> dets;
    int fragments = 0;
    for (int j = k; j >= 0; j = next[j]) {
      dets.insert(dets.end(), pieces[j].begin(), pieces[j].end());
      ++fragments;
    }
    tracks.push_back(Summarise(video, std::move(dets), fragments));
  }
  std::sort(tracks.begin(), tracks.end(), [](const Track& a, const Track& b) {
    return std::tie(a.first_frame, a.detections.front()) <
           std::tie(b.first_frame, b.detections.front());
  });
  return tracks;
}

ActorSelection SelectActors(const std::vector<Track>& tracks, const VideoObservations& video,
                            int num_actors, const TrackerOptions& o) {
  const std::string problem = o.Check();
  if (!problem.empty()) throw core::UsageError(problem);
  if (num_actors < 1)
    throw core::UsageError("SelectActors: num_actors must be >= 1, got " +
                           std::to_string(num_actors));
  const int n = static_cast<int>(tracks.size());
  for (int k = 0; k < n; ++k) {
    if (tracks[k].detections.empty())
      throw core::InputError(video.source, "track " + std::to_string(k), "has no detections");
    int previous = std::numeric_limits<int>::min();
    for (int i : tracks[k].detections) {
      if (i < 0 || static_cast<size_t>(i) >= video.detections.size())
        throw core::InputError(video.source, "track " + std::to_string(k),
                               "detection index " + std::to_string(i) + " outside [0, " +
                                   std::to_string(video.detections.size()) + ")");
      const int f = video.detections[i].frame;
      if (f <= previous)
        throw core::InputError(video.source, "track " + std::to_string(k),
                               "expected increasing frames, found " + std::to_string(f) +
                                   " after " + std::to_string(previous));
      previous = f;
    }
  }

  ActorSelection out;
  std::vector<std::string> reason(n);
  std::vector<int> ranked;
  for (int k = 0; k < n; ++k) {
    if (tracks[k].frames < o.min_track_frames) {
      reason[k] = "short_track: " + std::to_string(tracks[k].frames) +
                  " frames seen, min_track_frames " + std::to_string(o.min_track_frames);
    } else {
      ranked.push_back(k);
    }
  }
  // Prominence: the sum over frames of the squared box height (the image
  // area a person covers scales with it), so nearness counts twice: a
  // bystander twice as far back needs four times the frames to win.
  std::vector<double> prominence(n, 0.0);
  for (int k = 0; k < n; ++k)
    for (const int d : tracks[k].detections) prominence[k] += Square(video.detections[d].box[3]);
  auto score = [&](int k) { return prominence[k]; };
  std::stable_sort(ranked.begin(), ranked.end(), [&](int a, int b) { return score(a) > score(b); });
  for (size_t r = 0; r < ranked.size(); ++r) {
    if (static_cast<int>(r) < num_actors) {
      out.actors.push_back(ranked[r]);
    } else {
      const int k = ranked[r];
      reason[k] = "not_actor: score " + Num(score(k)) +
                  " (sum of squared box heights, px^2) ranks " + std::to_string(r + 1) + " of " +
                  std::to_string(ranked.size()) + ", " + std::to_string(num_actors) +
                  " actor(s) kept";
    }
  }

  // Left to right over the frames every actor is seen in.
  const int a = static_cast<int>(out.actors.size());
  std::vector<double> x(a, 0.0);
  if (a > 1) {
    // (frame, actor, centre x), no per-frame arrays: frame numbers are
    // whatever the file said.
    std::vector<std::tuple<int, int, double>> seen;
    for (int i = 0; i < a; ++i)
      for (int det : tracks[out.actors[i]].detections)
        seen.emplace_back(video.detections[det].frame, i, video.detections[det].box[0]);
    std::sort(seen.begin(), seen.end());
    int shared = 0;
    for (size_t b = 0; b < seen.size();) {
      size_t e = b;
      while (e < seen.size() && std::get<0>(seen[e]) == std::get<0>(seen[b])) ++e;
      if (static_cast<int>(e - b) == a) {  // One detection per actor per frame.
        ++shared;
        for (size_t k = b; k < e; ++k) x[std::get<1>(seen[k])] += std::get<2>(seen[k]);
      }
      b = e;
    }
    for (int i = 0; i < a; ++i)
      x[i] = shared > 0 ? x[i] / shared : tracks[out.actors[i]].mean_center_x;
    std::vector<int> idx(a);
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](int p, int q) {
      return std::tie(x[p], out.actors[p]) < std::tie(x[q], out.actors[q]);
    });
    std::vector<int> ordered;
    for (int i : idx) ordered.push_back(out.actors[i]);
    out.actors = std::move(ordered);
  }
  for (int k = 0; k < n; ++k) {
    if (reason[k].empty()) continue;
    out.dropped.push_back(k);
    out.dropped_reason.push_back(reason[k]);
  }
  return out;
}

}  // namespace dsag::prep
