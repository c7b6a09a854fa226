#include "classifier/checkpoint.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "classifier/a2m_gru.h"
#include "classifier/ctrgcn.h"
#include "classifier/graph.h"
#include "core/error.h"
#include "formats/npy.h"

namespace dsag::classifier {

std::string SidecarPath(const std::string& weights_path) {
  std::string p = weights_path;
  const size_t slash = p.find_last_of('/');
  const size_t dot = p.find_last_of('.');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) p.resize(dot);
  return p + ".json";
}

std::string RunStem(const std::string& weights_path) {
  const std::string sidecar = SidecarPath(weights_path);
  return sidecar.substr(0, sidecar.size() - 5);
}

nlohmann::ordered_json ToJson(const ClassifierInfo& info) {
  nlohmann::ordered_json j;
  j["format"] = "dsag-classifier";
  j["format_version"] = 1;
  j["arch"] = info.spec.arch;
  j["channels"] = info.spec.channels;
  j["strides"] = info.spec.strides;
  j["in_channels"] = info.spec.in_channels;
  j["num_person"] = info.spec.num_person;
  j["window"] = info.spec.window;
  j["dropout"] = info.spec.dropout;
  if (info.spec.IsGru()) {
    j["features"] = info.spec.features;
    j["hidden_init"] = info.spec.hidden_init;
  }
  j["topology"] = info.skeleton.Id();
  j["num_joints"] = info.skeleton.num_joints();
  j["joint_names"] = info.skeleton.names;
  j["parents"] = info.skeleton.parents;
  nlohmann::ordered_json classes = nlohmann::ordered_json::array();
  for (size_t c = 0; c < info.class_names.size(); ++c)
    classes.push_back({{"index", c}, {"name", info.class_names[c]}, {"source_id", info.class_source_ids[c]}});
  j["classes"] = classes;
  j["transform"] = {{"window", info.transform.window},
                    {"num_person", info.transform.num_person},
                    {"center_joint", info.transform.center_joint},
                    {"center_joint_name", info.skeleton.names.at(info.transform.center_joint)},
                    {"crop_train", {info.transform.crop_min, info.transform.crop_max}},
                    {"crop_eval", info.transform.crop_eval},
                    {"rotation", info.transform.rotation},
                    {"consecutive", info.transform.consecutive},
                    {"face_front", info.transform.face_front},
                    {"hands_from_wrist", info.transform.hands_from_wrist},
                    {"resize", "linear, align_corners=False"}};
  j["training"] = info.training;
  j["results"] = info.results;
  j["dataset_checksum"] = info.dataset_checksum;
  j["dsag_version"] = info.dsag_version;
  return j;
}

ClassifierInfo InfoFromJson(const nlohmann::json& j, const std::string& source) {
  const auto field = [&](const char* key) -> const nlohmann::json& {
    if (!j.is_object() || !j.contains(key))
      throw core::InputError(source, key, "missing: the sidecar of a classifier must name it");
    return j.at(key);
  };
  try {
    if (field("format").get<std::string>() != "dsag-classifier")
      throw core::InputError(source, "format", "expected \"dsag-classifier\"");
    ClassifierInfo info;
    info.spec.arch = field("arch").get<std::string>();
    info.spec.channels = field("channels").get<std::vector<int>>();
    info.spec.strides = field("strides").get<std::vector<int>>();
    info.spec.in_channels = field("in_channels").get<int>();
    info.spec.num_person = field("num_person").get<int>();
    info.spec.window = field("window").get<int>();
    info.spec.dropout = field("dropout").get<double>();
    const std::vector<std::string> archs = ArchNames();
    if (std::find(archs.begin(), archs.end(), info.spec.arch) == archs.end())
      throw core::InputError(source, "arch", "'" + info.spec.arch + "': expected ctrgcn, ctrgcn-lite or a2m-gru");
    if (info.spec.IsGru()) {
      info.spec.features = field("features").get<int>();
      info.spec.hidden_init = field("hidden_init").get<std::string>();
    }
    if (const std::string why = info.spec.Check(); !why.empty())
      throw core::InputError(source, "channels", why);
    info.skeleton = core::SkeletonFromId(field("topology").get<std::string>());
    const auto parents = field("parents").get<std::vector<int>>();
    if (parents != info.skeleton.parents || field("num_joints").get<int>() != info.skeleton.num_joints())
      throw core::InputError(source, "parents",
                             "do not match the " + info.skeleton.Id() + " skeleton dsag knows");
    for (const auto& c : field("classes")) {
      info.class_names.push_back(c.at("name").get<std::string>());
      info.class_source_ids.push_back(c.at("source_id").get<int>());
    }
    if (info.class_names.empty()) throw core::InputError(source, "classes", "empty");
    const auto& t = field("transform");
    info.transform.window = t.at("window").get<int>();
    info.transform.num_person = t.at("num_person").get<int>();
    info.transform.center_joint = t.at("center_joint").get<int>();
    info.transform.crop_min = t.at("crop_train").at(0).get<double>();
    info.transform.crop_max = t.at("crop_train").at(1).get<double>();
    info.transform.crop_eval = t.at("crop_eval").get<double>();
    info.transform.rotation = t.at("rotation").get<double>();
    // Sidecars before a2m-gru have no "consecutive": the crop ratios.
    info.transform.consecutive = t.value("consecutive", false);
    // Sidecars before it have no "face_front": off. The facing joints come
    // from the skeleton by name.
    info.transform.face_front = t.value("face_front", false);
    info.transform.hands_from_wrist = t.value("hands_from_wrist", false);
    const InputTransform named = DefaultTransform(info.skeleton, info.transform.window, info.transform.num_person);
    std::copy(named.facing_joints, named.facing_joints + 4, info.transform.facing_joints);
    info.transform.wrist_of = named.wrist_of;
    if (const std::string why = info.transform.Check(); !why.empty())
      throw core::InputError(source, "transform", why);
    if (info.transform.center_joint >= info.skeleton.num_joints())
      throw core::InputError(source, "transform.center_joint", "not a joint of the skeleton");
    if (j.contains("training")) info.training = j.at("training");
    if (j.contains("results")) info.results = j.at("results");
    if (j.contains("dataset_checksum")) info.dataset_checksum = j.at("dataset_checksum").get<std::string>();
    if (j.contains("dsag_version")) info.dsag_version = j.at("dsag_version").get<std::string>();
    return info;
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(source, "", std::string("not a classifier sidecar: ") + e.what());
  } catch (const core::UsageError& e) {
    throw core::InputError(source, "topology", e.what());
  }
}

Network MakeNetwork(const ClassifierInfo& info) {
  const int classes = static_cast<int>(info.class_names.size());
  // a2m-gru keeps nn.GRU's and nn.Linear's own initialisation, as the reference.
  if (info.spec.IsGru()) return A2mGru(info.spec, classes, info.skeleton.num_joints()).ptr();
  CtrGcn model(info.spec, classes, info.skeleton.num_joints(), SpatialGraph(info.skeleton.parents));
  InitLikeReference(*model);
  return model.ptr();
}

std::vector<formats::TorchTensor> ExportState(torch::nn::Module& module) {
  std::vector<formats::TorchTensor> out;
  for (auto& [name, tensor] : NamedState(module)) {
    formats::TorchTensor t;
    t.name = name;
    const torch::Tensor c = tensor.detach().to(torch::kCPU).contiguous();
    if (c.scalar_type() == torch::kFloat32)
      t.dtype = "float32";
    else if (c.scalar_type() == torch::kInt64)
      t.dtype = "int64";
    else
      throw std::logic_error("state tensor " + name + " has an unexpected dtype");
    t.shape.assign(c.sizes().begin(), c.sizes().end());
    t.bytes.resize(c.numel() * c.element_size());
    std::memcpy(t.bytes.data(), c.data_ptr(), t.bytes.size());
    out.push_back(std::move(t));
  }
  return out;
}

void ImportState(torch::nn::Module& module, const std::vector<formats::TorchTensor>& tensors,
                 const std::string& source) {
  std::map<std::string, const formats::TorchTensor*> by_name;
  for (const auto& t : tensors) by_name[t.name] = &t;
  std::vector<std::string> missing, misshapen, unexpected;
  auto state = NamedState(module);
  std::set<std::string> expected;
  for (auto& [name, tensor] : state) {
    expected.insert(name);
    const auto it = by_name.find(name);
    if (it == by_name.end()) {
      missing.push_back(name);
      continue;
    }
    const formats::TorchTensor& t = *it->second;
    const std::vector<int64_t> want(tensor.sizes().begin(), tensor.sizes().end());
    if (t.shape != want) {
      std::ostringstream s;
      s << name << " (file (";
      for (size_t d = 0; d < t.shape.size(); ++d) s << (d ? ", " : "") << t.shape[d];
      s << "), model (";
      for (size_t d = 0; d < want.size(); ++d) s << (d ? ", " : "") << want[d];
      s << "))";
      misshapen.push_back(s.str());
    }
  }
  for (const auto& t : tensors)
    if (!expected.count(t.name)) unexpected.push_back(t.name);
  if (!missing.empty() || !misshapen.empty() || !unexpected.empty()) {
    const auto list = [](const std::vector<std::string>& v) {
      std::string s;
      for (size_t i = 0; i < v.size() && i < 10; ++i) s += (i ? ", " : "") + v[i];
      if (v.size() > 10) s += ", ... (" + std::to_string(v.size()) + " in all)";
      return s;
    };
    std::string msg = "the state_dict does not fit the network:";
    if (!missing.empty()) msg += " missing " + list(missing) + ";";
    if (!unexpected.empty()) msg += " unexpected " + list(unexpected) + ";";
    if (!misshapen.empty()) msg += " misshapen " + list(misshapen) + ";";
    throw core::InputError(source, "state_dict", msg);
  }
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : state) {
    const formats::TorchTensor& t = *by_name.at(name);
    if (tensor.scalar_type() == torch::kFloat32) {
      if (t.dtype != "float32" && t.dtype != "float64" && t.dtype != "float16")
        throw core::InputError(source, name, "expected a floating-point tensor, found " + t.dtype);
      std::vector<float> v = t.AsFloat();
      for (float x : v)
        if (!std::isfinite(x)) throw core::InputError(source, name, "holds a NaN or infinity");
      tensor.copy_(torch::from_blob(v.data(), tensor.sizes(), torch::kFloat32));
    } else {
      if (t.dtype != "int64" && t.dtype != "int32")
        throw core::InputError(source, name, "expected an integer tensor, found " + t.dtype);
      std::vector<int64_t> v = t.AsInt64();
      tensor.copy_(torch::from_blob(v.data(), tensor.sizes(), torch::kInt64));
    }
  }
}

void SaveOptimizerAtomic(const torch::optim::Optimizer& optimizer, const std::string& path) {
  std::ostringstream bytes;
  torch::save(optimizer, bytes);
  formats::WriteFileAtomic(path, bytes.str());
}

void SaveClassifier(const std::string& path, NetworkImpl& model, const ClassifierInfo& info) {
  const std::vector<uint8_t> bytes = formats::SerializeTorchStateDict(ExportState(model));
  formats::WriteFileAtomic(path, bytes.data(), bytes.size());
  const std::string text = ToJson(info).dump(2) + "\n";
  formats::WriteFileAtomic(SidecarPath(path), reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

LoadedClassifier LoadClassifier(const std::string& path) {
  const std::string sidecar = SidecarPath(path);
  std::ifstream in(sidecar);
  if (!in)
    throw core::InputError(sidecar, "",
                           "cannot open the sidecar of " + path +
                               " (a classifier is its weights and this JSON file beside them; "
                               "`dsag classifier import` makes one for PyTorch weights)");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(sidecar, "", std::string("not JSON: ") + e.what());
  }
  LoadedClassifier out;
  out.info = InfoFromJson(j, sidecar);
  out.model = MakeNetwork(out.info);
  ImportState(*out.model, formats::ReadTorchStateDict(path), path);
  out.model->eval();
  return out;
}

}  // namespace dsag::classifier
