#include "classifier/distributed.h"

#ifdef DSAG_WITH_GLOO
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

#include <cstdlib>
#include <string>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "core/error.h"

namespace dsag::classifier {

#ifdef DSAG_WITH_GLOO
struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};
#else
struct ProcessGroup::Impl {};
#endif

namespace {

std::string Where(const core::LaunchInfo& info) {
  return fmt::format("rank {} of {} ({}), master {}:{}", info.rank, info.world_size, info.launcher,
                     info.master_addr, info.master_port);
}

#ifdef DSAG_WITH_GLOO
// A collective's wait; PeerError when another rank failed or timed out.
void Wait(const c10::intrusive_ptr<c10d::Work>& work, const char* what, const core::LaunchInfo& info) {
  try {
    work->wait();
  } catch (const std::exception& e) {
    const std::string text = e.what();
    throw core::PeerError(fmt::format("{} of {} failed: {} (another rank stopped, or took longer than "
                                      "DSAG_RENDEZVOUS_TIMEOUT = {} s)",
                                      what, Where(info), text.substr(0, text.find('\n')), info.rendezvous_timeout_s));
  }
}
#endif

[[maybe_unused]] bool IsLoopback(const std::string& addr) {
  return addr == "localhost" || addr == "::1" || addr.rfind("127.", 0) == 0;
}

}  // namespace

std::shared_ptr<ProcessGroup> ProcessGroup::Join(const core::LaunchInfo& info) {
  const std::chrono::milliseconds timeout(static_cast<int64_t>(info.rendezvous_timeout_s) * 1000);
  std::shared_ptr<ProcessGroup> g(new ProcessGroup());
  g->info_ = info;
  if (!info.distributed()) return g;
#ifndef DSAG_WITH_GLOO
  throw core::UsageError(fmt::format("{}: this dsag was built without libtorch's Gloo engine (libgloo-dev), so it "
                                     "trains in one process only; set DSAG_DISTRIBUTED=0 or rebuild",
                                     Where(info)));
#else
  g->impl_ = std::make_unique<Impl>();
  try {
    c10d::TCPStoreOptions store;
    store.port = static_cast<std::uint16_t>(info.master_port);
    store.isServer = info.rank == 0;
    store.numWorkers = static_cast<size_t>(info.world_size);
    store.waitWorkers = true;
    store.timeout = timeout;
    g->impl_->store = c10::make_intrusive<c10d::TCPStore>(info.master_addr, store);
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // The interface: GLOO_SOCKET_IFNAME as PyTorch reads it, loopback for a
    // job on one machine, else the address this host's name resolves to.
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname)
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else if (IsLoopback(info.master_addr))
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    options->threads = 2;
    g->impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(g->impl_->store, info.rank, info.world_size,
                                                                   options);
  } catch (const std::exception& e) {
    const std::string what = e.what();
    throw core::PeerError(fmt::format(
        "data-parallel rendezvous of {} failed: {}; every rank must start within {} s "
        "(DSAG_RENDEZVOUS_TIMEOUT) with the same MASTER_ADDR, MASTER_PORT and WORLD_SIZE, and "
        "DSAG_DISTRIBUTED=0 runs one process",
        Where(info), what.substr(0, what.find('\n')),
        std::chrono::duration_cast<std::chrono::seconds>(timeout).count()));
  }
  spdlog::info("data-parallel: {}", Where(info));
  return g;
#endif
}

ProcessGroup::~ProcessGroup() = default;

#ifdef DSAG_WITH_GLOO
void ProcessGroup::AverageGradients(const std::vector<torch::Tensor>& parameters, std::vector<double>* extra) {
  if (!impl_) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat;
  for (const auto& p : parameters)
    if (p.grad().defined()) flat.push_back(p.grad().reshape({-1}).to(torch::kFloat32));
  if (extra && !extra->empty())
    flat.push_back(torch::tensor(*extra, torch::TensorOptions().dtype(torch::kFloat64)).to(torch::kFloat32));
  if (flat.empty()) return;
  // One buffer in the gradients' float32, as PyTorch's DDP reduces them;
  // Gloo's ring sums in a fixed rank order, so every rank gets the same bits.
  std::vector<torch::Tensor> buffer = {torch::cat(flat)};
  Wait(impl_->group->allreduce(buffer), "the gradient all-reduce", info_);
  buffer[0].div_(static_cast<double>(info_.world_size));
  int64_t at = 0;
  for (const auto& p : parameters) {
    if (!p.grad().defined()) continue;
    const int64_t n = p.grad().numel();
    p.grad().copy_(buffer[0].narrow(0, at, n).view(p.grad().sizes()));
    at += n;
  }
  if (extra)
    for (size_t k = 0; k < extra->size(); ++k) (*extra)[k] = buffer[0][at + static_cast<int64_t>(k)].item<double>();
}

std::vector<double> ProcessGroup::Sum(const std::vector<double>& values) {
  if (!impl_ || values.empty()) return values;
  std::vector<torch::Tensor> buffer = {torch::tensor(values, torch::TensorOptions().dtype(torch::kFloat64))};
  Wait(impl_->group->allreduce(buffer), "an all-reduce", info_);
  const torch::Tensor t = buffer[0].contiguous();
  return std::vector<double>(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
}

void ProcessGroup::Broadcast(const std::vector<torch::Tensor>& tensors) {
  if (!impl_ || tensors.empty()) return;
  torch::NoGradGuard no_grad;
  for (const auto& t : tensors) {
    std::vector<torch::Tensor> one = {t.is_contiguous() ? t : t.contiguous()};
    Wait(impl_->group->broadcast(one), "the weights' broadcast", info_);
    if (!t.is_contiguous()) t.copy_(one[0]);
  }
}

void ProcessGroup::Barrier() {
  if (!impl_) return;
  Wait(impl_->group->barrier(), "a barrier", info_);
}

#else
// Without Gloo, Join never makes a group of more than one rank.
void ProcessGroup::AverageGradients(const std::vector<torch::Tensor>&, std::vector<double>*) {}
std::vector<double> ProcessGroup::Sum(const std::vector<double>& values) { return values; }
void ProcessGroup::Broadcast(const std::vector<torch::Tensor>&) {}
void ProcessGroup::Barrier() {}
#endif

}  // namespace dsag::classifier
