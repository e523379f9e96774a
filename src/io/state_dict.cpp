#include "egowam/io/state_dict.h"

#include <set>

#include "egowam/core/error.h"
#include "egowam/core/log.h"

namespace egowam::io {

void copy_state_tensor(const std::map<std::string, torch::Tensor>& state, const std::string& name,
                       torch::Tensor& dst, const std::string& source, const std::string& what, bool exact_dtype) {
  auto it = state.find(name);
  check(it != state.end(), source, ": ", what, " lack key '", name, "'");
  const torch::Tensor& value = it->second;
  check(value.sizes() == dst.sizes(), source, ": ", what, " '", name, "' has shape ", format_shape(value.sizes().vec()),
        ", the model expects ", format_shape(dst.sizes().vec()));
  check(!exact_dtype || value.scalar_type() == dst.scalar_type(), source, ": ", what, " '", name, "' has dtype ",
        value.scalar_type(), ", the model expects ", dst.scalar_type());
  torch::NoGradGuard no_grad;
  dst.copy_(exact_dtype ? value : value.to(dst.scalar_type()));
}

std::map<std::string, torch::Tensor> module_state(const torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : module.named_parameters(true)) out[p.key()] = p.value().detach();
  for (const auto& b : module.named_buffers(true)) out[b.key()] = b.value().detach();
  return out;
}

void load_state(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& state,
                const std::string& source, const LoadStateOptions& options) {
  std::set<std::string> names;
  auto copy = [&](const torch::OrderedDict<std::string, torch::Tensor>& items) {
    for (const auto& item : items) {
      if (item.key().rfind(options.prefix, 0) != 0) continue;
      names.insert(item.key());
      torch::Tensor dst = item.value();  // shares the parameter's storage
      copy_state_tensor(state, item.key(), dst, source, options.what, options.exact_dtype);
    }
  };
  copy(module.named_parameters(true));
  if (options.buffers) copy(module.named_buffers(true));
  if (!options.strict) return;
  std::string unexpected;
  for (const auto& [name, value] : state)
    if (!names.count(name)) unexpected += (unexpected.empty() ? "" : ", ") + name;
  if (!unexpected.empty()) fail(source, ": unexpected ", options.what, ": ", unexpected.substr(0, 300));
}

}  // namespace egowam::io
