#include "classifier/extractor.h"

#include <torch/script.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "classifier/data.h"
#include "core/error.h"

namespace dsag::classifier {

struct ScriptExtractor::Module {
  torch::jit::script::Module module;
};

ScriptExtractor::ScriptExtractor() = default;
ScriptExtractor::ScriptExtractor(ScriptExtractor&&) noexcept = default;
ScriptExtractor& ScriptExtractor::operator=(ScriptExtractor&&) noexcept = default;
ScriptExtractor::~ScriptExtractor() = default;

ScriptExtractor ScriptExtractor::Load(const std::string& path) {
  ScriptExtractor e;
  e.path_ = path;
  const std::string side = SidecarPath(path);
  nlohmann::json j;
  {
    std::ifstream in(side);
    if (!in)
      throw core::InputError(side, "",
                             "missing: an --extractor needs the JSON beside it that names its classes and input "
                             "(docs/CLASSIFIER.md, \"Other evaluators\")");
    try {
      j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& err) {
      throw core::InputError(side, "", std::string("is not JSON: ") + err.what());
    }
  }
  if (!j.is_object()) throw core::InputError(side, "", "expected a JSON object");
  const auto need = [&](const nlohmann::json& o, const std::string& key, const std::string& where)
      -> const nlohmann::json& {
    if (!o.is_object() || !o.contains(key)) throw core::InputError(side, where + key, "missing");
    return o.at(key);
  };
  try {
    if (need(j, "format", "") != "dsag-extractor")
      throw core::InputError(side, "format", "expected \"dsag-extractor\"");
    const std::string topology = need(j, "topology", "").get<std::string>();
    try {
      e.info_.skeleton = core::SkeletonFromId(topology);
    } catch (const core::UsageError&) {
      throw core::InputError(side, "topology",
                             "'" + topology + "' is not a topology dsag knows (dsag topology lists them)");
    }
    const auto& classes = need(j, "classes", "");
    if (!classes.is_array() || classes.empty())
      throw core::InputError(side, "classes", "expected a non-empty list of class names");
    for (const auto& c : classes) e.info_.class_names.push_back(c.get<std::string>());
    if (j.contains("class_source_ids")) {
      const auto& ids = j.at("class_source_ids");
      if (!ids.is_array() || ids.size() != classes.size())
        throw core::InputError(side, "class_source_ids", fmt::format("expected {} integers, one per class",
                                                                     classes.size()));
      for (const auto& v : ids) e.info_.class_source_ids.push_back(v.get<int>());
    } else {
      e.info_.class_source_ids.assign(classes.size(), -1);
    }
    const auto& input = need(j, "input", "");
    e.layout_ = need(input, "layout", "input.").get<std::string>();
    if (e.layout_ != "nctvm" && e.layout_ != "ntc")
      throw core::InputError(side, "input.layout", "'" + e.layout_ + "': expected nctvm or ntc");
    InputTransform& t = e.info_.transform;
    t.window = need(input, "frames", "input.").get<int>();
    t.num_person = input.value("persons", 1);
    t.crop_eval = input.value("crop", 1.0);
    t.rotation = 0;
    if (t.window < 1 || t.window > 100000) throw core::InputError(side, "input.frames", "expected 1..100000");
    if (t.num_person < 1 || t.num_person > 8) throw core::InputError(side, "input.persons", "expected 1..8");
    const nlohmann::json centre = input.value("center_joint", nlohmann::json());
    if (centre.is_null()) {
      t.center = false;
      t.center_joint = 0;
    } else {
      const std::string name = centre.get<std::string>();
      t.center_joint = e.info_.skeleton.Find(name);
      if (t.center_joint < 0)
        throw core::InputError(side, "input.center_joint",
                               "'" + name + "' is not a joint of " + e.info_.skeleton.Id());
    }
    if (const std::string why = t.Check(); !why.empty()) throw core::InputError(side, "input", why);
    if (j.contains("features")) {
      e.features_ = j.at("features").get<int>();
      if (e.features_ < 1) throw core::InputError(side, "features", "expected a positive width");
    }
  } catch (const nlohmann::json::exception& err) {
    throw core::InputError(side, "", std::string("a field has the wrong type: ") + err.what());
  }
  e.sidecar_ = nlohmann::ordered_json::parse(j.dump());
  e.info_.spec.arch = "torchscript";
  e.info_.spec.num_person = e.info_.transform.num_person;
  e.info_.spec.window = e.info_.transform.window;
  if (e.features_ > 0) e.info_.spec.channels = {e.features_};
  e.module_ = std::make_unique<Module>();
  try {
    e.module_->module = torch::jit::load(path, torch::kCPU);
  } catch (const std::exception& err) {
    const std::string what = err.what();
    throw core::InputError(path, "", "is not a TorchScript module torch::jit::load reads (save one with "
                                     "torch.jit.trace(...).save): " + what.substr(0, what.find('\n')));
  }
  e.module_->module.eval();
  return e;
}

nlohmann::ordered_json ScriptExtractor::Json() const {
  nlohmann::ordered_json j;
  j["kind"] = "torchscript";
  j["path"] = path_;
  j["sidecar"] = sidecar_;
  j["features"] = features_;
  return j;
}

Inference ScriptExtractor::Run(const MotionSet& set, int batch_size) {
  torch::NoGradGuard no_grad;
  const InputTransform& tr = info_.transform;
  const int C = static_cast<int>(info_.class_names.size());
  Inference r;
  r.n = set.size();
  r.classes = C;
  std::vector<int> no_class(std::max<size_t>(1, std::max<size_t>(set.class_names().size(),
                                                                 static_cast<size_t>(set.num_label_values()))),
                            -1);
  const auto fail = [&](const std::string& what) {
    throw core::InputError(path_, "forward", what + " (docs/CLASSIFIER.md, \"Other evaluators\")");
  };
  for (int64_t s = 0; s < r.n; s += batch_size) {
    std::vector<int64_t> items;
    for (int64_t i = s; i < std::min(r.n, s + batch_size); ++i) items.push_back(i);
    const int64_t B = static_cast<int64_t>(items.size());
    torch::Tensor x = MakeBatch(set, items, no_class, tr, false, 0, 0).x;  // (B, 3, T, V, M)
    if (layout_ == "ntc") x = x.permute({0, 2, 4, 3, 1}).reshape({B, tr.window, -1}).contiguous();
    torch::IValue out;
    try {
      out = module_->module.forward({x});
    } catch (const std::exception& err) {
      const std::string what = err.what();
      fail(fmt::format("forward of an input {} failed: {}", fmt::join(x.sizes().vec(), "x"),
                       what.substr(0, what.find('\n'))));
    }
    if (!out.isTuple() || out.toTuple()->elements().size() != 2 || !out.toTuple()->elements()[0].isTensor() ||
        !out.toTuple()->elements()[1].isTensor())
      fail("forward must return a tuple (logits, features) of two tensors");
    const torch::Tensor logits = out.toTuple()->elements()[0].toTensor().to(torch::kFloat32).contiguous();
    const torch::Tensor features = out.toTuple()->elements()[1].toTensor().to(torch::kFloat32).contiguous();
    if (logits.dim() != 2 || logits.size(0) != B || logits.size(1) != C)
      fail(fmt::format("logits have shape ({}), expected ({}, {}): one score per class of the sidecar",
                       fmt::join(logits.sizes().vec(), ", "), B, C));
    if (features.dim() != 2 || features.size(0) != B)
      fail(fmt::format("features have shape ({}), expected ({}, F)", fmt::join(features.sizes().vec(), ", "), B));
    const int F = static_cast<int>(features.size(1));
    if (r.dim != 0 && F != r.dim) fail(fmt::format("features are {} wide in one batch and {} in another", r.dim, F));
    if (features_ > 0 && F != features_)
      fail(fmt::format("features are {} wide, the sidecar says {}", F, features_));
    if (r.dim == 0) {
      r.dim = F;
      r.logits.resize(static_cast<size_t>(r.n) * C);
      r.features.resize(static_cast<size_t>(r.n) * F);
    }
    if (!torch::isfinite(logits).all().item<bool>() || !torch::isfinite(features).all().item<bool>())
      fail(fmt::format("non-finite logits or features for sequences {}..{}", s, s + B - 1));
    std::copy(logits.data_ptr<float>(), logits.data_ptr<float>() + logits.numel(), r.logits.begin() + s * C);
    std::copy(features.data_ptr<float>(), features.data_ptr<float>() + features.numel(),
              r.features.begin() + s * r.dim);
  }
  if (features_ == 0 && r.dim > 0) {
    features_ = r.dim;
    info_.spec.channels = {r.dim};
  }
  return r;
}

}  // namespace dsag::classifier
