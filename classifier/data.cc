#include "classifier/data.h"

#include <tbb/parallel_for.h>

#include <cstring>

#include "core/error.h"

namespace dsag::classifier {

Batch MakeBatch(const MotionSet& set, const std::vector<int64_t>& items,
                const std::vector<int>& class_of_label, const InputTransform& transform,
                bool train, uint64_t seed, int64_t epoch) {
  const int64_t B = static_cast<int64_t>(items.size());
  const int V = set.skeleton().num_joints();
  const int64_t per = static_cast<int64_t>(3) * transform.window * V * transform.num_person;
  Batch b;
  b.x = torch::empty({B, 3, transform.window, V, transform.num_person}, torch::kFloat32);
  b.y = torch::empty({B}, torch::kInt64);
  float* x = b.x.data_ptr<float>();
  int64_t* y = b.y.data_ptr<int64_t>();
  tbb::parallel_for(int64_t{0}, B, [&](int64_t k) {
    std::vector<float> buffer;
    const JointsView view = set.Joints(items[k], &buffer);
    BuildSample(view, transform, train, SampleKey(seed, epoch, items[k]), x + k * per);
    y[k] = class_of_label.at(set.label(items[k]));
  });
  return b;
}

}  // namespace dsag::classifier
