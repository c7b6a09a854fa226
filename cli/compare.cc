// dsag compare: a candidate dataset against a reference (e.g. prep's output
// against the synth corpus's truth.h5); prep/compare.h does the work.
#include <cmath>
#include <cstdio>

#include "cli/commands.h"
#include "cli/common.h"
#include "prep/compare.h"

namespace dsag::cli {
namespace {

nlohmann::ordered_json Errors(const refine::MotionErrors& e) {
  return nlohmann::ordered_json{{"frames", e.frames},
                                {"mpjpe_mm", JsonNumber(e.mpjpe_mm)},
                                {"body_mpjpe_mm", JsonNumber(e.body_mpjpe_mm)},
                                {"hand_mpjpe_mm", JsonNumber(e.hand_mpjpe_mm)},
                                {"accel_error_mm", JsonNumber(e.accel_error_mm)},
                                {"finger_off_axis_deg", JsonNumber(e.finger_off_axis_deg)},
                                {"axis_error_deg", JsonNumber(e.axis_error_deg)}};
}

}  // namespace

int RunCompare(int argc, char** argv) {
  CLI::App app("Compare a candidate dataset with a reference, sequence by sequence",
               "dsag compare");
  CommonOptions common;
  std::string reference, candidate, align = "rigid";
  bool json = false, per_sequence = false;
  double max_distance = 0.5, max_pose_error = 0.25;
  AddCommonOptions(&app, &common);
  app.add_option("--reference", reference, "Reference dataset (e.g. truth.h5)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--candidate", candidate, "Candidate dataset (e.g. prep's output)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--align", align, "rigid (one rotation + translation per sequence) | none")
      ->check(CLI::IsMember({"rigid", "none"}));
  app.add_option("--assignment-max-distance", max_distance,
                 "Metres: a candidate actor farther from its reference actor is a wrong person");
  app.add_option("--assignment-max-pose-error", max_pose_error,
                 "Metres, mean per body joint: a candidate actor moving unlike its reference "
                 "actor is a wrong person");
  app.add_flag("--json", json, "Print JSON (default: a short text summary)");
  app.add_flag("--per-sequence", per_sequence, "Include one entry per matched sequence");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    prep::CompareOptions options;
    options.align = align;
    options.assignment_max_distance_m = max_distance;
    options.assignment_max_pose_error_m = max_pose_error;
    const prep::CompareReport r = prep::CompareDatasets(reference, candidate, options);
    nlohmann::ordered_json out{{"reference", reference},
                               {"candidate", candidate},
                               {"reference_sequences", r.reference_sequences},
                               {"candidate_sequences", r.candidate_sequences},
                               {"matched", r.matched},
                               {"missing", r.missing},
                               {"extra", r.extra}};
    const nlohmann::ordered_json errors = Errors(r.errors);
    for (auto it = errors.begin(); it != errors.end(); ++it) out[it.key()] = it.value();
    out["actor_frames"] = r.actor_frames;
    out["actor_assignment_accuracy"] = r.actor_assignment_accuracy;
    out["two_actor_sequences"] = r.two_actor_sequences;
    out["actor_order_accuracy"] =
        JsonNumber(r.two_actor_sequences > 0 ? r.actor_order_accuracy : NAN);
    out["missing_names"] = r.missing_names;
    if (per_sequence) {
      nlohmann::ordered_json rows = nlohmann::ordered_json::array();
      for (const prep::SequenceComparison& s : r.sequences) {
        nlohmann::ordered_json row{{"name", s.name}, {"offset", s.offset}};
        const nlohmann::ordered_json e = Errors(s.errors);
        for (auto it = e.begin(); it != e.end(); ++it) row[it.key()] = it.value();
        row["actor_frames"] = s.actor_frames;
        row["assigned_frames"] = s.assigned_frames;
        row["swapped"] = s.swapped;
        row["alignment_rms_mm"] = s.alignment_rms_mm;
        rows.push_back(row);
      }
      out["sequences"] = rows;
    }
    if (json) {
      PrintJson(out);
    } else {
      std::printf("matched %lld of %lld reference sequences (%lld missing, %lld extra)\n",
                  static_cast<long long>(r.matched), static_cast<long long>(r.reference_sequences),
                  static_cast<long long>(r.missing), static_cast<long long>(r.extra));
      std::printf("mpjpe %.2f mm (body %.2f, hands %.2f), accel error %.2f mm\n", r.errors.mpjpe_mm,
                  r.errors.body_mpjpe_mm, r.errors.hand_mpjpe_mm, r.errors.accel_error_mm);
      std::printf("finger off-axis %.2f deg, axis error %.2f deg\n", r.errors.finger_off_axis_deg,
                  r.errors.axis_error_deg);
      std::printf("actor assignment %.4f of %lld actor-frames\n", r.actor_assignment_accuracy,
                  static_cast<long long>(r.actor_frames));
    }
    return kExitOk;
  });
}

}  // namespace dsag::cli
