#include "egowam/model/proprio_stem.h"

namespace egowam::model {

ProprioStemImpl::ProprioStemImpl(const ProprioStemOptions& options_) : options(options_) {
  fc1_ = register_module("fc1", Dense(options.input_dim(), options.hidden()));
  fc2_ = register_module("fc2", Dense(options.hidden(), options.tokens() * options.width()));
}

torch::Tensor ProprioStemImpl::forward(const torch::Tensor& proprio) {
  TORCH_CHECK(proprio.dim() == 2 && proprio.size(1) == options.input_dim(), "proprio stem expects [B, ",
              options.input_dim(), "], got ", proprio.sizes());
  auto y = fc2_->forward(torch::gelu(fc1_->forward(proprio)));  // [B, T D]
  return y.view({proprio.size(0), options.tokens(), options.width()});
}

}  // namespace egowam::model
