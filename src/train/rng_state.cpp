#include "rng_state.h"

#include <mutex>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/io/npy.h"

namespace egowam::train {

void save_archive(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;
  archive.save_to(bytes);
  const std::string data = bytes.str();
  io::write_binary_file_atomic(path, data.data(), data.size());
}

void save_generator_state(const std::string& path, int64_t step, int world_size) {
  auto gen = at::detail::getDefaultCPUGenerator();
  torch::Tensor state;
  {
    std::lock_guard<std::mutex> lock(gen.mutex());
    state = gen.get_state();
  }
  torch::serialize::OutputArchive archive;
  archive.write("cpu_rng", state, true);
  archive.write("step", torch::tensor({step}, torch::kInt64), true);
  archive.write("world_size", torch::tensor({int64_t{world_size}}, torch::kInt64), true);
  save_archive(archive, path);
}

int64_t load_generator_state(const std::string& path, int* world_size) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    fail(path, ": cannot read trainer state: ", e.msg());
  }
  torch::Tensor state, step;
  check(archive.try_read("cpu_rng", state, true), path, ": no 'cpu_rng' in trainer state");
  check(archive.try_read("step", step, true), path, ": no 'step' in trainer state");
  torch::Tensor world;
  *world_size = archive.try_read("world_size", world, true) ? static_cast<int>(world.item<int64_t>()) : 1;
  auto gen = at::detail::getDefaultCPUGenerator();
  {
    std::lock_guard<std::mutex> lock(gen.mutex());
    gen.set_state(state);
  }
  return step.item<int64_t>();
}

}  // namespace egowam::train
