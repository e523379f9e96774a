// ProcessGroupGloo.hpp declares its class only under USE_C10D_GLOO (Debian's LibTorch is built
// with Gloo; its CMake config does not export the definition).
// ProcessGroupNCCL.hpp likewise under USE_C10D_NCCL; EGOWAM_WITH_NCCL comes from CMake where the
// LibTorch has CUDA and nccl.h was found (src/train/sources.cmake).
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO 1
#endif
#if defined(EGOWAM_WITH_NCCL) && !defined(USE_C10D_NCCL)
#define USE_C10D_NCCL 1
#endif
#include "process_group.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#ifdef EGOWAM_WITH_NCCL
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/csrc/autograd/function.h>
#include <torch/csrc/autograd/variable.h>
#include <torch/version.h>

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <exception>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <utility>

#include "egowam/core/error.h"
#include "egowam/core/log.h"

namespace egowam::train {

bool nccl_available() {
#ifdef EGOWAM_WITH_NCCL
  return true;
#else
  return false;
#endif
}

// Gloo for every CPU tensor (the control values: agreement, checksums, losses) and, without
// NCCL, for CUDA tensors too (through host copies); NCCL, where chosen, for CUDA tensors.
struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
#ifdef EGOWAM_WITH_NCCL
  c10::intrusive_ptr<c10d::ProcessGroupNCCL> nccl;
#endif
  // `collective(group)` on the group that carries `tensors`.
  template <typename F>
  c10::intrusive_ptr<c10d::Work> on_group_of(const std::vector<at::Tensor>& tensors, F&& collective) {
#ifdef EGOWAM_WITH_NCCL
    if (nccl && tensors.front().is_cuda()) return collective(*nccl);
#endif
    return collective(*gloo);
  }
  c10::intrusive_ptr<c10d::Work> allreduce(std::vector<at::Tensor>& tensors) {
    return on_group_of(tensors, [&](auto& group) { return group.allreduce(tensors); });
  }
  c10::intrusive_ptr<c10d::Work> broadcast(std::vector<at::Tensor>& tensors) {
    return on_group_of(tensors, [&](auto& group) { return group.broadcast(tensors); });
  }
};

namespace {

std::string first_line(const char* text) {
  std::string s(text);
  const auto end = s.find('\n');
  return end == std::string::npos ? s : s.substr(0, end);
}

// Turns TCPStoreOptions::useLibUV (LibTorch 2.2 on) off; false where the option does not exist.
template <typename Options>
auto without_libuv(Options& o, int) -> decltype(o.useLibUV = false, true) {
  o.useLibUV = false;
  return true;
}
template <typename Options>
bool without_libuv(Options&, long) {
  return false;
}

bool is_loopback(const std::string& addr) { return addr == "localhost" || addr.rfind("127.", 0) == 0; }

// A process on this machine that has exited (or is a zombie waiting for its parent to reap it).
bool has_exited(int pid) {
  if (::kill(pid, 0) != 0) return errno == ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const auto paren = line.rfind(')');
  return paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] == 'Z';
}

}  // namespace

ProcessGroup::ProcessGroup(const WorldInfo& world, std::chrono::milliseconds timeout, bool nccl)
    : world_(world), timeout_(timeout), impl_(std::make_unique<Impl>()) {
  check(!nccl || nccl_available(), "train: rank ", world_.rank,
        ": train.dist.backend = nccl, but this build has no ProcessGroupNCCL (a CUDA LibTorch with nccl.h; "
        "see EGOWAM_NCCL in src/train/sources.cmake)");
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  hostname_ = host;
  const std::string where = world_.master_addr + ":" + std::to_string(world_.master_port);
  try {
    c10d::TCPStoreOptions options;
    options.port = static_cast<uint16_t>(world_.master_port);
    options.isServer = world_.rank == 0 && !world_.launcher_store;
    options.numWorkers = static_cast<size_t>(world_.world_size);
    options.waitWorkers = true;
    options.timeout = timeout_;
    try {
      impl_->store = c10::make_intrusive<c10d::TCPStore>(world_.master_addr, options);
    } catch (const std::exception& e) {
      // LibTorch 2.4 on asks for the libuv store by default, which a LibTorch built without
      // libuv (Debian's 2.6) refuses at once: the classic one then.
      if (std::string(e.what()).find("libuv") == std::string::npos || !without_libuv(options, 0)) throw;
      impl_->store = c10::make_intrusive<c10d::TCPStore>(world_.master_addr, options);
    }
  } catch (const std::exception& e) {
    const bool serving = world_.rank == 0 && !world_.launcher_store;
    fail("train: rank ", world_.rank, ": cannot ", serving ? "serve" : "reach", " the rendezvous at ", where,
         " (MASTER_ADDR:MASTER_PORT) within ", timeout_.count() / 1000.0, " s: ", first_line(e.what()));
  }
  try {
    const std::string me = hostname_ + " " + std::to_string(::getpid());
    impl_->store->set("egowam/pid/" + std::to_string(world_.rank), std::vector<uint8_t>(me.begin(), me.end()));
    for (int r = 0; r < world_.world_size; ++r) {
      const auto bytes = impl_->store->get("egowam/pid/" + std::to_string(r));
      std::istringstream in(std::string(bytes.begin(), bytes.end()));
      std::string peer_host;
      int pid = 0;
      in >> peer_host >> pid;
      peers_.emplace_back(peer_host, pid);
    }
    auto options = c10d::ProcessGroupGloo::Options::create(timeout_);
    if (const char* iface = std::getenv("GLOO_SOCKET_IFNAME"); iface && *iface)
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(iface));
    else if (is_loopback(world_.master_addr))
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    impl_->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, world_.rank, world_.world_size, options);
#ifdef EGOWAM_WITH_NCCL
    if (nccl) {
      // A blocking wait() throws after the timeout, so a dead peer gives this class's one line
      // (collective_failed) instead of the watchdog's abort. A launcher's own setting wins.
      // LibTorch reads TORCH_NCCL_BLOCKING_WAIT from 2.2 on, NCCL_BLOCKING_WAIT before (and
      // warns, deprecated, after).
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 2)
      ::setenv("TORCH_NCCL_BLOCKING_WAIT", "1", /*overwrite=*/0);
#else
      ::setenv("NCCL_BLOCKING_WAIT", "1", /*overwrite=*/0);
#endif
      auto nccl_options = c10d::ProcessGroupNCCL::Options::create();
      nccl_options->timeout = timeout_;
      auto nccl_store = c10::make_intrusive<c10d::PrefixStore>("egowam/nccl", impl_->store);
      impl_->nccl = c10::make_intrusive<c10d::ProcessGroupNCCL>(nccl_store, world_.rank, world_.world_size, nccl_options);
    }
#endif
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    collective_failed("the rendezvous at " + where, e);
  }
  log_info("train: rank ", world_.rank, " of ", world_.world_size, " joined at ", where, " (", world_.source, "; ",
           nccl ? "NCCL for CUDA tensors, Gloo for the rest" : "Gloo", ")");
}

ProcessGroup::~ProcessGroup() {
#if defined(EGOWAM_WITH_NCCL) && (TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 6))
  // A normal exit (LibTorch 2.6 on warns at a ProcessGroupNCCL destroyed without it). Not while
  // an error unwinds: shutdown() waits for every rank, and a dead one never comes.
  if (impl_ && impl_->nccl && std::uncaught_exceptions() == 0) {
    try {
      impl_->nccl->shutdown();
    } catch (const std::exception& e) {
      const std::string what = e.what();
      log_warn("train: NCCL shutdown: ", what.substr(0, what.find('\n')));
    }
  }
#endif
}

std::string ProcessGroup::peers_status() const {
  // A killed peer closes its sockets before it becomes a zombie: look again for up to a second.
  std::string dead;
  for (int attempt = 0; attempt < 20 && dead.empty(); ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    for (size_t r = 0; r < peers_.size(); ++r) {
      if (static_cast<int>(r) == world_.rank || peers_[r].first != hostname_) continue;
      if (has_exited(peers_[r].second))
        dead += (dead.empty() ? "" : ", ") + std::string("rank ") + std::to_string(r) + " (pid " +
                std::to_string(peers_[r].second) + ")";
    }
  }
  if (!dead.empty()) return dead + " has exited";
  return "no rank on this machine has exited: one hangs, runs longer than train.dist.timeout_s = " +
         std::to_string(timeout_.count() / 1000.0) + " s, or died on another machine";
}

void ProcessGroup::collective_failed(const std::string& what, const std::exception& e) const {
  fail("train: rank ", world_.rank, ": ", what, " failed: ", peers_status(), " (", first_line(e.what()), ")");
}

void ProcessGroup::broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what) {
  try {
    std::vector<c10::intrusive_ptr<c10d::Work>> works;
    std::vector<std::vector<at::Tensor>> held;
    held.reserve(tensors.size());
    for (const auto& t : tensors) {
      TORCH_CHECK(t.is_contiguous(), "broadcast needs contiguous tensors");
      held.push_back({t});
      works.push_back(impl_->broadcast(held.back()));
    }
    for (auto& w : works) w->wait();
  } catch (const std::exception& e) {
    collective_failed(what, e);
  }
}

struct GradientAverager::State {
  ProcessGroup& group;
  torch::Tensor flat;
  std::vector<torch::Tensor> slices;          // bucket b: a slice of flat
  std::vector<std::vector<int>> param_buckets;  // the buckets each parameter overlaps
  std::vector<int> needed, ready;             // per bucket: parameters overlapping it, accumulated so far
  std::vector<c10::intrusive_ptr<c10d::Work>> works;  // in start order
  // A std::shared_ptr to 2.x, a c10::intrusive_ptr in 2.14: the type grad_accumulator returns.
  using NodePtr = decltype(torch::autograd::impl::grad_accumulator(std::declval<const torch::Tensor&>()));
  std::vector<std::pair<NodePtr, uintptr_t>> hooks;
  std::mutex mutex;
  bool armed = false;
  int in_backward = 0, last_in_backward = 0;
  std::exception_ptr error;  // a start that threw inside the backward, rethrown by finish()

  explicit State(ProcessGroup& g) : group(g) {}
  int count() const { return static_cast<int>(slices.size()); }
  // The bucket started n-th: the last first.
  int bucket_at(size_t n) const { return count() - 1 - static_cast<int>(n); }
  void start_next() {
    std::vector<at::Tensor> tensors{slices[static_cast<size_t>(bucket_at(works.size()))]};
    works.push_back(group.impl_->allreduce(tensors));
  }
  // A parameter's gradient is accumulated: start every bucket whose turn it is and that is complete.
  void accumulated(size_t param) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!armed) return;
    for (int b : param_buckets[param]) ++ready[static_cast<size_t>(b)];
    try {
      while (static_cast<int>(works.size()) < count()) {
        const auto b = static_cast<size_t>(bucket_at(works.size()));
        if (ready[b] < needed[b]) break;
        start_next();
        ++in_backward;
      }
    } catch (...) {
      error = std::current_exception();
      armed = false;
    }
  }
};

namespace {

// Tells the averager that the backward has accumulated one parameter's gradient.
class AccumulatedHook : public torch::autograd::FunctionPostHook {
 public:
  AccumulatedHook(GradientAverager::State* state, size_t param) : state_(state), param_(param) {}
  torch::autograd::variable_list operator()(const torch::autograd::variable_list& outputs,
                                            const torch::autograd::variable_list& /*inputs*/) override {
    state_->accumulated(param_);
    return outputs;
  }

 private:
  GradientAverager::State* state_;
  size_t param_;
};

}  // namespace

GradientAverager::GradientAverager(ProcessGroup& group, torch::Tensor flat, const std::vector<torch::Tensor>& params,
                                   int64_t bucket_bytes, bool overlap)
    : state_(std::make_unique<State>(group)) {
  TORCH_CHECK(flat.dim() == 1 && flat.is_contiguous() && flat.scalar_type() == torch::kFloat,
              "GradientAverager needs one contiguous 1-D float tensor");
  group.check_same(static_cast<double>(flat.numel()), "the number of trained parameter values");
  State& s = *state_;
  s.flat = flat;
  const int64_t per_bucket = std::max<int64_t>(1, bucket_bytes / static_cast<int64_t>(flat.element_size()));
  for (int64_t offset = 0; offset < flat.numel(); offset += per_bucket)
    s.slices.push_back(flat.narrow(0, offset, std::min(per_bucket, flat.numel() - offset)));
  s.needed.assign(s.slices.size(), 0);
  s.ready.assign(s.slices.size(), 0);
  if (!overlap) return;
  const float* base = flat.data_ptr<float>();
  for (size_t i = 0; i < params.size(); ++i) {
    const auto& p = params[i];
    const auto& grad = p.grad();
    const int64_t offset = grad.defined() ? grad.data_ptr<float>() - base : -1;
    check(offset >= 0 && offset + p.numel() <= flat.numel(), "GradientAverager: parameter ", i, " of shape ",
          p.sizes(), ": its gradient is not a view of the flat buffer");
    std::vector<int> buckets;
    if (p.numel() > 0)
      for (int64_t b = offset / per_bucket; b <= (offset + p.numel() - 1) / per_bucket; ++b) buckets.push_back(static_cast<int>(b));
    for (int b : buckets) ++s.needed[static_cast<size_t>(b)];
    s.param_buckets.push_back(buckets);
    auto accumulator = torch::autograd::impl::grad_accumulator(p);
    check(accumulator != nullptr, "GradientAverager: parameter ", i, " has no gradient accumulator");
    const uintptr_t key = accumulator->add_post_hook(std::make_unique<AccumulatedHook>(&s, i));
    s.hooks.emplace_back(std::move(accumulator), key);
  }
}

GradientAverager::~GradientAverager() {
  for (auto& [node, key] : state_->hooks) node->del_post_hook(key);
}

void GradientAverager::arm() {
  State& s = *state_;
  std::lock_guard<std::mutex> lock(s.mutex);
  if (s.hooks.empty()) return;
  std::fill(s.ready.begin(), s.ready.end(), 0);
  s.works.clear();
  s.in_backward = 0;
  s.error = nullptr;
  s.armed = true;
}

void GradientAverager::finish() {
  State& s = *state_;
  std::lock_guard<std::mutex> lock(s.mutex);
  s.armed = false;
  try {
    if (s.error) std::rethrow_exception(s.error);
    while (static_cast<int>(s.works.size()) < s.count()) s.start_next();
    for (auto& w : s.works) w->wait();
  } catch (const std::exception& e) {
    s.works.clear();
    s.group.collective_failed("the gradient all-reduce", e);
  }
  s.works.clear();
  s.last_in_backward = s.in_backward;
  s.in_backward = 0;
  s.flat.mul_(1.0 / s.group.size());
}

int GradientAverager::buckets() const { return state_->count(); }
int GradientAverager::started_in_backward() const { return state_->last_in_backward; }

void ProcessGroup::all_reduce_sum(torch::Tensor& t, const std::string& what) {
  try {
    std::vector<at::Tensor> v{t};
    impl_->allreduce(v)->wait();
  } catch (const std::exception& e) {
    collective_failed(what, e);
  }
}

void ProcessGroup::barrier(const std::string& what) {
  try {
    impl_->gloo->barrier()->wait();
  } catch (const std::exception& e) {
    collective_failed(what, e);
  }
}

void ProcessGroup::agree(bool ok, const std::string& what) {
  auto failed = torch::tensor({ok ? 0.0 : 1.0}, torch::kFloat64);
  all_reduce_sum(failed, what);
  const int others = static_cast<int>(failed.item<double>()) - (ok ? 0 : 1);
  if (ok && others > 0) fail("train: rank ", world_.rank, ": ", what, " failed on ", others, " other rank(s)");
}

void ProcessGroup::check_same(double value, const std::string& what) {
  auto reference = torch::tensor({value}, torch::kFloat64);
  broadcast({reference}, what);
  const double expected = reference.item<double>();
  const bool same = expected == value;
  auto mismatches = torch::tensor({same ? 0.0 : 1.0}, torch::kFloat64);
  all_reduce_sum(mismatches, what);
  if (!same)
    fail("train: rank ", world_.rank, ": ", what, " differs from rank 0's (", value, " here, ", expected, " on rank 0)");
  if (mismatches.item<double>() > 0)
    fail("train: rank ", world_.rank, ": ", what, " differs between the ranks (", mismatches.item<double>(),
         " differ from rank 0)");
}

}  // namespace egowam::train
