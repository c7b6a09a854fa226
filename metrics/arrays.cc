#include "metrics/arrays.h"

#include <cstring>

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/resample.h"

namespace dsag::metrics {
namespace {

const char* DTypeName(formats::DType dtype) {
  switch (dtype) {
    case formats::DType::kFloat32:
      return "float32";
    case formats::DType::kFloat64:
      return "float64";
    case formats::DType::kInt32:
      return "int32";
    case formats::DType::kInt64:
      return "int64";
    case formats::DType::kUInt8:
      return "uint8";
    case formats::DType::kBool:
      return "bool";
    case formats::DType::kUnicode:
      return "unicode string";
    case formats::DType::kBytes:
      return "byte string";
  }
  return "unknown";
}

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::string out = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) out += ", ";
    out += std::to_string(shape[i]);
  }
  if (shape.size() == 1) out += ",";
  return out + ")";
}

void RequireFloat(const formats::NpyArray& array, const std::string& source,
                  const std::string& field) {
  if (array.dtype != formats::DType::kFloat32 && array.dtype != formats::DType::kFloat64)
    throw core::InputError(
        source, field,
        fmt::format("expected float32 or float64, found {}", DTypeName(array.dtype)));
}

// The first NaN or inf, reported with its index in the file's shape.
void RequireFinite(const std::vector<double>& values, const std::vector<int64_t>& shape,
                   const std::string& source, const std::string& field) {
  for (size_t flat = 0; flat < values.size(); ++flat) {
    if (std::isfinite(values[flat])) continue;
    std::vector<int64_t> index(shape.size());
    size_t rest = flat;
    for (size_t k = shape.size(); k-- > 0;) {
      index[k] = static_cast<int64_t>(rest % static_cast<size_t>(shape[k]));
      rest /= static_cast<size_t>(shape[k]);
    }
    std::string where = ShapeText(index);
    if (index.size() == 1) where = "(" + std::to_string(index[0]) + ")";
    throw core::InputError(source, field,
                           fmt::format("non-finite value {} at index {}", values[flat], where));
  }
}

bool IsZip(const std::vector<uint8_t>& bytes) {
  return bytes.size() >= 4 && bytes[0] == 'P' && bytes[1] == 'K' &&
         ((bytes[2] == 3 && bytes[3] == 4) || (bytes[2] == 5 && bytes[3] == 6));
}

}  // namespace

SequenceView MotionArray::View() const {
  return {Eigen::Map<const RowMatrix>(values.data(), n, frames * dim), frames};
}

MotionArray MotionArrayFromNpy(const formats::NpyArray& array, const std::string& source) {
  RequireFloat(array, source, "joints");
  const auto& shape = array.shape;
  const bool layout_ok =
      shape.size() == 3 || ((shape.size() == 4 || shape.size() == 5) && shape.back() == 3);
  if (!layout_ok)
    throw core::InputError(
        source, "joints",
        fmt::format("expected shape (N, T, D), (N, T, J, 3) or (N, T, P, J, 3), found {}",
                    ShapeText(shape)));
  for (int64_t extent : shape)
    if (extent < 1)
      throw core::InputError(
          source, "joints",
          fmt::format("expected no empty axis, found shape {}", ShapeText(shape)));
  MotionArray out;
  out.source = source;
  out.shape = shape;
  out.n = shape[0];
  out.frames = shape[1];
  out.dim = 1;
  for (size_t k = 2; k < shape.size(); ++k) out.dim *= shape[k];
  out.values = array.ToDouble();
  RequireFinite(out.values, shape, source, "joints");
  return out;
}

MotionArray LoadMotionArray(const std::string& path) {
  return MotionArrayFromNpy(formats::ReadNpy(path), path);
}

void CheckSameLayout(const MotionArray& real, const MotionArray& generated) {
  if (real.frames != generated.frames)
    throw core::InputError(generated.source, "joints",
                           fmt::format("T mismatch: {} has shape {} (T={}), this file {} (T={})",
                                       real.source, ShapeText(real.shape), real.frames,
                                       ShapeText(generated.shape), generated.frames));
  if (real.dim != generated.dim)
    throw core::InputError(
        generated.source, "joints",
        fmt::format("values per frame mismatch (J or P differ): {} has shape {} ({} per frame), "
                    "this file {} ({} per frame)",
                    real.source, ShapeText(real.shape), real.dim, ShapeText(generated.shape),
                    generated.dim));
}

std::vector<int64_t> LabelsFromNpy(const formats::NpyArray& array, const std::string& source,
                                   int64_t expected_count, int64_t num_classes) {
  if (array.dtype != formats::DType::kInt32 && array.dtype != formats::DType::kInt64 &&
      array.dtype != formats::DType::kUInt8)
    throw core::InputError(source, "labels",
                           fmt::format("expected integer labels (int32, int64 or uint8), found {}",
                                       DTypeName(array.dtype)));
  if (array.shape.size() != 1)
    throw core::InputError(source, "labels",
                           fmt::format("expected shape (N,), found {}", ShapeText(array.shape)));
  if (expected_count >= 0 && array.shape[0] != expected_count)
    throw core::InputError(source, "labels",
                           fmt::format("expected {} labels (one per sequence), found {}",
                                       expected_count, array.shape[0]));
  std::vector<int64_t> labels = array.ToInt64();
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0 || (num_classes > 0 && labels[i] >= num_classes))
      throw core::InputError(
          source, "labels",
          num_classes > 0
              ? fmt::format("label {} at index {} is outside [0, {})", labels[i], i, num_classes)
              : fmt::format("label {} at index {} is negative", labels[i], i));
  }
  return labels;
}

std::vector<int64_t> LoadLabels(const std::string& path, int64_t expected_count,
                                int64_t num_classes) {
  return LabelsFromNpy(formats::ReadNpy(path), path, expected_count, num_classes);
}

Eigen::Map<const RowMatrix> FeatureArray::View() const {
  return Eigen::Map<const RowMatrix>(values.data(), n, dim);
}

FeatureArray FeaturesFromNpy(const formats::NpyArray& array, const std::string& source) {
  RequireFloat(array, source, "features");
  if (array.shape.size() != 2 || array.shape[1] < 1)
    throw core::InputError(
        source, "features",
        fmt::format("expected shape (N, D) with D >= 1, found {}", ShapeText(array.shape)));
  FeatureArray out;
  out.source = source;
  out.n = array.shape[0];
  out.dim = array.shape[1];
  out.values = array.ToDouble();
  RequireFinite(out.values, array.shape, source, "features");
  return out;
}

FeatureArray LoadFeatures(const std::string& path) {
  return FeaturesFromNpy(formats::ReadNpy(path), path);
}

namespace {

constexpr const char* kFeaturesHint =
    "features come from a classifier: `dsag classifier features --data FILE --model clf.pt --out "
    "feats.npy`, or `dsag metrics score` for the whole row";

void RefuseDataset(const std::vector<uint8_t>& bytes, const std::string& path) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89HDF\r\n\x1a\n", 8) == 0)
    throw core::InputError(path, "", std::string("is an HDF5 dataset, not features; ") + kFeaturesHint);
}

// Features (N, D); an array of rank 3 or more is refused as joints, with the
// commands that make features of them.
FeatureArray FeaturesNotJoints(const formats::NpyArray& a, const std::string& source) {
  if (a.shape.size() >= 3)
    throw core::InputError(source, "features",
                           fmt::format("shape {} looks like joints, not (N, D) features; {}",
                                       ShapeText(a.shape), kFeaturesHint));
  return FeaturesFromNpy(a, source);
}

// The features member of an .npz: `key`, else "features", else the only member.
FeatureArray FeaturesFromNpz(const formats::NpzArchive& archive, const std::string& path,
                             const std::string& key) {
  std::string k = key;
  if (k.empty()) k = archive.count("features") || archive.size() != 1 ? "features" : archive.begin()->first;
  if (!archive.count(k)) {
    std::string members;
    for (const auto& [name, array] : archive) members += (members.empty() ? "" : ", ") + name;
    throw core::InputError(path, k,
                           "missing: expected (N, D) features under this name (--key names "
                           "another member; members: " + members + ")");
  }
  return FeaturesNotJoints(archive.at(k), path + ":" + k);
}

FeatureArray FeaturesFromBytes(const std::vector<uint8_t>& bytes, const std::string& path,
                               const std::string& key) {
  RefuseDataset(bytes, path);
  if (IsZip(bytes)) return FeaturesFromNpz(formats::ParseNpz(bytes.data(), bytes.size(), path), path, key);
  if (!key.empty()) throw core::InputError(path, "", "is an .npy: --key names a member of an .npz");
  return FeaturesNotJoints(formats::ParseNpy(bytes.data(), bytes.size(), path), path);
}

}  // namespace

FeatureArray LoadFeaturesAny(const std::string& path, const std::string& key) {
  return FeaturesFromBytes(formats::ReadFileBytes(path), path, key);
}

GaussianStats GaussianStatsFromNpz(const formats::NpzArchive& archive, const std::string& source) {
  for (const char* key : {"mu", "sigma"})
    if (!archive.count(key))
      throw core::InputError(source, key,
                             "missing: expected an .npz with mu (D,) and sigma (D, D)");
  const formats::NpyArray& mu = archive.at("mu");
  const formats::NpyArray& sigma = archive.at("sigma");
  RequireFloat(mu, source, "mu");
  RequireFloat(sigma, source, "sigma");
  if (mu.shape.size() != 1 || mu.shape[0] < 1)
    throw core::InputError(source, "mu",
                           fmt::format("expected shape (D,), found {}", ShapeText(mu.shape)));
  const int64_t d = mu.shape[0];
  if (sigma.shape != std::vector<int64_t>{d, d})
    throw core::InputError(
        source, "sigma",
        fmt::format("expected shape ({0}, {0}), found {1}", d, ShapeText(sigma.shape)));
  GaussianStats stats;
  const std::vector<double> mu_values = mu.ToDouble();
  const std::vector<double> sigma_values = sigma.ToDouble();
  RequireFinite(mu_values, mu.shape, source, "mu");
  RequireFinite(sigma_values, sigma.shape, source, "sigma");
  stats.mu = Eigen::Map<const Eigen::VectorXd>(mu_values.data(), d);
  stats.sigma = Eigen::Map<const RowMatrix>(sigma_values.data(), d, d);
  return stats;
}

GaussianStats LoadGaussianStats(const std::string& path, const std::string& key) {
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(path);
  RefuseDataset(bytes, path);
  if (IsZip(bytes)) {
    const formats::NpzArchive archive = formats::ParseNpz(bytes.data(), bytes.size(), path);
    // Statistics (mu and sigma; a lone one is named as missing its partner).
    if (key.empty() && (archive.count("mu") || archive.count("sigma")))
      return GaussianStatsFromNpz(archive, path);
    const FeatureArray features = FeaturesFromNpz(archive, path, key);
    return ComputeGaussianStats(features.View(), features.source);
  }
  const FeatureArray features = FeaturesFromBytes(bytes, path, key);
  return ComputeGaussianStats(features.View(), path);
}

void SaveGaussianStats(const std::string& path, const GaussianStats& stats) {
  std::error_code error;
  if (std::filesystem::exists(path, error))
    throw core::InputError(path, "", "exists; statistics are never overwritten (remove it first)");
  const int64_t d = stats.mu.size();
  const RowMatrix sigma = stats.sigma;  // C order for the file.
  formats::NpzArchive archive;
  archive["mu"] =
      formats::NpyArray::FromDouble({d}, std::vector<double>(stats.mu.data(), stats.mu.data() + d));
  archive["sigma"] = formats::NpyArray::FromDouble(
      {d, d}, std::vector<double>(sigma.data(), sigma.data() + d * d));
  formats::WriteNpz(path, archive, /*compressed=*/true);
}

const char* LengthPolicyName(LengthPolicy policy) {
  return policy == LengthPolicy::kPadLast ? "pad_last" : "resample_linear";
}

MotionArray MotionArrayFromSequences(const std::vector<core::Sequence>& sequences, int num_joints,
                                     int64_t frames, int actors, LengthPolicy policy,
                                     const std::string& source) {
  if (frames < 1 || num_joints < 1 || (actors != 1 && actors != 2))
    throw core::UsageError(
        "MotionArrayFromSequences: need frames >= 1, joints >= 1, actors 1 or 2");
  MotionArray m;
  m.source = source;
  m.n = static_cast<int64_t>(sequences.size());
  m.frames = frames;
  const int64_t per_actor = static_cast<int64_t>(num_joints) * 3;
  m.dim = actors * per_actor;
  m.shape = {m.n, frames, actors, num_joints, 3};
  m.values.assign(static_cast<size_t>(m.n * frames * m.dim), 0.0);
  core::ResampleOptions linear;  // Linear values, the default.
  std::vector<double> in, out(static_cast<size_t>(frames * per_actor));
  for (int64_t i = 0; i < m.n; ++i) {
    const core::Sequence& q = sequences[i];
    if (q.actors.empty() || q.num_frames < 1)
      throw core::InputError(source, "sequence '" + q.name + "'", "has no frames or no actor");
    for (int p = 0; p < actors; ++p) {
      const core::ActorMotion& a = q.actors[std::min<size_t>(p, q.actors.size() - 1)];
      if (a.joints.size() != static_cast<size_t>(q.num_frames * per_actor))
        throw core::InputError(source, "sequence '" + q.name + "' joints",
                               "expected " + std::to_string(q.num_frames) + " x " +
                                   std::to_string(num_joints) + " x 3 values, found " +
                                   std::to_string(a.joints.size()));
      in.assign(a.joints.begin(), a.joints.end());
      if (policy == LengthPolicy::kResample) {
        core::ResampleValues(in.data(), q.num_frames, per_actor, frames, linear, out.data());
      } else {
        for (int64_t t = 0; t < frames; ++t) {
          const int64_t src = std::min<int64_t>(t, q.num_frames - 1);
          std::copy_n(in.begin() + src * per_actor, per_actor, out.begin() + t * per_actor);
        }
      }
      for (int64_t t = 0; t < frames; ++t)
        std::copy_n(out.begin() + t * per_actor, per_actor,
                    m.values.begin() + (i * frames + t) * m.dim + p * per_actor);
    }
  }
  return m;
}

}  // namespace dsag::metrics
