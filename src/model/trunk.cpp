#include "egowam/model/trunk.h"
#include "egowam/model/norm.h"

namespace egowam::model {

TrunkImpl::TrunkImpl(const TrunkOptions& options_) : options(options_) {
  const int64_t d = options.width();
  blocks_ = torch::nn::ModuleList();
  for (int64_t i = 0; i < options.depth(); ++i) {
    // Stochastic depth grows linearly to drop_path at the last block.
    double rate = options.depth() > 1 ? options.drop_path() * static_cast<double>(i) / (options.depth() - 1) : 0.0;
    blocks_->push_back(Block(BlockOptions(d, options.heads())
                                 .mlp_ratio(options.mlp_ratio())
                                 .dropout(options.dropout())
                                 .drop_path(rate)
                                 .draw_site(static_cast<uint64_t>(i))));
  }
  register_module("blocks", blocks_);
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(1e-6)));
  embodiment_ = register_module("embodiment", torch::nn::Embedding(options.embodiments(), d));
  {
    torch::NoGradGuard no_grad;
    embodiment_->weight.normal_(0.0, 0.02);
  }
  const char* names[4] = {"pos_ego", "pos_wrist_left", "pos_wrist_right", "pos_proprio"};
  const int64_t sizes[4] = {options.vision_tokens(), options.vision_tokens(), options.vision_tokens(),
                            options.proprio_tokens()};
  for (int g = 0; g < 4; ++g) group_pos_.push_back(register_parameter(names[g], torch::randn({sizes[g], d}) * 0.02));
  action_tokens_ = register_parameter("action_tokens", torch::randn({options.action_tokens(), d}) * 0.02);
  if (options.future_tokens() > 0)
    future_tokens_ = register_parameter("future_tokens", torch::randn({options.future_tokens(), d}) * 0.02);
}

TrunkOutput TrunkImpl::forward(const std::vector<std::pair<TokenGroup, torch::Tensor>>& stem_tokens,
                               int64_t embodiment, const torch::Tensor& seeds) {
  TORCH_CHECK(!stem_tokens.empty(), "trunk needs at least one stem's tokens");
  const int64_t b = stem_tokens.front().second.size(0), d = options.width(), nf = options.future_tokens();
  std::vector<torch::Tensor> parts;
  for (const auto& [group, tokens] : stem_tokens) {
    const auto& pos = group_pos_[static_cast<size_t>(group)];
    TORCH_CHECK(tokens.dim() == 3 && tokens.size(0) == b && tokens.size(1) == pos.size(0) && tokens.size(2) == d,
                "trunk group ", static_cast<int>(group), " expects [", b, ", ", pos.size(0), ", ", d, "], got ",
                tokens.sizes());
    parts.push_back(tokens + pos.unsqueeze(0));
  }
  parts.push_back(action_tokens_.unsqueeze(0).expand({b, -1, -1}));
  if (nf > 0) parts.push_back(future_tokens_.unsqueeze(0).expand({b, -1, -1}));
  auto x = torch::cat(parts, 1);  // [B, N, D]
  x = x + embodiment_->weight[embodiment].view({1, 1, d});
  for (const auto& block : *blocks_) x = block->as<Block>()->forward(x, torch::Tensor(), torch::Tensor(), seeds);
  x = normed(norm_, x);
  const int64_t n = x.size(1), na = options.action_tokens();
  return {x.narrow(1, n - na - nf, na), nf > 0 ? x.narrow(1, n - nf, nf) : torch::Tensor()};
}

}  // namespace egowam::model
