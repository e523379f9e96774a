#pragma once
// Checked copies of saved tensors into a module's parameters and buffers: one implementation
// for checkpoints, EMA weights and the encoders' weight files (library egowam_io_torch).
#include <torch/torch.h>

#include <map>
#include <string>

namespace egowam::io {

/// Copies state[name] into dst. The tensor must exist and have dst's shape; its dtype must be
/// dst's when `exact_dtype`, else it is converted. Errors name `source`, what the tensors are
/// (`what`: "ViT weights", "EMA weights", ...), the name and both shapes:
///   "<source>: <what> lack key '<name>'"
///   "<source>: <what> '<name>' has shape [a,b], the model expects [c,d]"
void copy_state_tensor(const std::map<std::string, torch::Tensor>& state, const std::string& name,
                       torch::Tensor& dst, const std::string& source, const std::string& what,
                       bool exact_dtype = false);

struct LoadStateOptions {
  std::string what = "weights";  ///< for messages
  std::string prefix;            ///< only module entries whose name starts with it
  bool buffers = true;           ///< buffers too, not only parameters
  bool exact_dtype = false;      ///< dtypes must match (else converted)
  bool strict = false;           ///< names in `state` the module does not have are an error
};

/// Every parameter and buffer of `module` by dotted name (detached, sharing storage).
std::map<std::string, torch::Tensor> module_state(const torch::nn::Module& module);

/// copy_state_tensor for every parameter (and buffer) of `module` under `options.prefix`.
void load_state(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& state,
                const std::string& source, const LoadStateOptions& options = {});

}  // namespace egowam::io
