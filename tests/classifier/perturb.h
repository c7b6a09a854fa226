// Weights that exercise every path of a CTR-GCN in eval mode: the initial
// ones leave the graph branch out (alpha = 0, unit_gcn's bn = 1e-6) and the
// batch norms at the identity.
#pragma once

#include <string>

#include "classifier/ctrgcn.h"

namespace dsag::classifier {

inline void PerturbForEval(torch::nn::Module& model, double alpha) {
  torch::NoGradGuard g;
  for (auto& [n, t] : NamedState(model)) {
    if (n.find("running_mean") != std::string::npos) t.uniform_(-0.2, 0.2);
    if (n.find("running_var") != std::string::npos) t.uniform_(0.5, 2.0);
    if (n.find("alpha") != std::string::npos) t.fill_(alpha);
    if (n.find("gcn1.bn.weight") != std::string::npos) t.uniform_(0.05, 0.15);
  }
}

}  // namespace dsag::classifier
