#include "egowam/model/conv.h"

#include <torch/version.h>

#include <variant>

namespace egowam::model {
namespace {

// The options' variants: c10::variant in LibTorch 1.x, std::variant from 2.0.
#if TORCH_VERSION_MAJOR >= 2
namespace variants = std;
#else
namespace variants = c10;
#endif

// The explicit padding of `o`, or nothing for 'valid' / 'same'.
c10::optional<std::vector<int64_t>> explicit_padding(const torch::nn::detail::ConvNdOptions<2>& o) {
  if (const auto* p = variants::get_if<torch::ExpandingArray<2>>(&o.padding())) return std::vector<int64_t>((*p)->begin(), (*p)->end());
  return c10::nullopt;
}

std::vector<int64_t> vec(const torch::ExpandingArray<2>& a) { return std::vector<int64_t>(a->begin(), a->end()); }

}  // namespace

void ConvImpl::pack() {
  const auto padding = explicit_padding(options);
  if (!at::hasMKLDNN() || !padding || !variants::holds_alternative<torch::enumtype::kZeros>(options.padding_mode()) ||
      !weight.device().is_cpu() || weight.scalar_type() != torch::kFloat) {
    unpack();
    return;
  }
  torch::NoGradGuard no_grad;
  packed_ = at::mkldnn_reorder_conv2d_weight(weight.detach().contiguous().to_mkldnn(), *padding, vec(options.stride()),
                                             vec(options.dilation()), options.groups());
  packed_data_ = weight.data_ptr();
  packed_version_ = weight._version();
  padding_ = *padding;
  stride_ = vec(options.stride());
  dilation_ = vec(options.dilation());
}

void ConvImpl::unpack() {
  packed_ = torch::Tensor();
  packed_data_ = nullptr;
}

torch::Tensor ConvImpl::forward(const torch::Tensor& input) {
  if (packed_.defined() && !torch::GradMode::is_enabled() && !is_training() && input.device().is_cpu() &&
      input.scalar_type() == torch::kFloat && input.dim() == 4 && weight.data_ptr() == packed_data_ &&
      weight._version() == packed_version_) {
    return at::mkldnn_convolution(input.contiguous(), packed_, bias, padding_, stride_, dilation_, options.groups());
  }
  return torch::nn::Conv2dImpl::forward(input);
}

int64_t pack_convolutions(torch::nn::Module& module, bool pack) {
  int64_t n = 0;
  for (const auto& m : module.modules(/*include_self=*/true)) {
    if (auto* conv = m->as<ConvImpl>()) {
      pack ? conv->pack() : conv->unpack();
      n += conv->packed() == pack;
    }
  }
  return n;
}

}  // namespace egowam::model
