#pragma once
// The trainer's random state in a checkpoint (trainer_state.pt): the global CPU generator, the
// step it belongs to and the data-parallel world size, and the checked write of any LibTorch
// archive (optimizer.pt too).
#include <torch/torch.h>

#include <cstdint>
#include <string>

namespace egowam::train {

/// Serialises an archive in memory and writes it with checked I/O: LibTorch's own file writer
/// throws from its destructor when the disk fills (std::terminate, exit 134).
void save_archive(torch::serialize::OutputArchive& archive, const std::string& path);

/// Writes the global CPU generator's state with `step` and `world_size`.
void save_generator_state(const std::string& path, int64_t step, int world_size);

/// Restores the global CPU generator; returns the step and sets `world_size` to the run's (1 for
/// a state written before data-parallel runs). Throws naming the file on a bad state.
int64_t load_generator_state(const std::string& path, int* world_size);

}  // namespace egowam::train
