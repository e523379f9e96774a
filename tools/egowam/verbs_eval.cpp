// Verbs of the evaluation area: eval.
#include <iostream>

#include "egowam/eval/rollout.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar eval_verb("eval", "action-only rollouts of a checkpoint in the simulator, with 95% bounds",
                        [](CLI::App& app) {
  auto checkpoint = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto o = std::make_shared<eval::EvalOptions>();
  add_checkpoint_option(app, *checkpoint,
                 "checkpoint folder (a run's checkpoints/step_N); with --server optional (then checked against "
                 "the served one)");
  app.add_option("--server", o->server,
                 "ws://HOST:PORT of `egowam serve`: the rollouts query it instead of loading the policy");
  app.add_option("--api-key", o->api_key, "the server's api key (serve --api-key)");
  app.add_option("--task", o->task, "simulator task");
  app.add_option("--split", o->split,
                 "id | wild (the wild human data's scenes and cups) | ood (fully novel) | wide (the lab on its own "
                 "seeds, for another --placement) | calib (the lab on seeds no split uses)")
      ->check(CLI::IsMember({"id", "wild", "ood", "wide", "calib"}));
  app.add_flag("--blind", o->blind, "black camera images: what the policy does without vision");
  app.add_option("--episodes", o->episodes, "episodes (the split's first N fixed seeds)");
  auto seeds = std::make_shared<std::string>();
  app.add_option("--seeds", *seeds,
                 "FIRST:COUNT: evaluate seeds FIRST .. FIRST+COUNT-1 instead of the split's fixed list (same scene "
                 "and placement distributions; the fixed lists start at 1000000 id, 2000000 ood, 3000000 wild, 4000000 wide, 8000000 calib)");
  app.add_option("--execute-s", o->execute_s, "seconds of each chunk executed before re-planning (0: half the horizon)");
  app.add_option("--videos", o->videos, "rollout videos for the first N episodes");
  o->workers = 0;
  app.add_option("--workers", o->workers,
                 "episodes in parallel, each worker with its own simulator and policy and a share of --threads "
                 "(0: every core; the results do not depend on it)");
  o->batch_episodes = eval::kDefaultBatchEpisodes;
  app.add_option("--batch-episodes", o->batch_episodes,
                 "episodes each worker steps in lockstep, one batched policy call for all at each chunk (in "
                 "process only; the chunks differ from one-by-one ones by rounding, which rollouts amplify)")
      ->check(CLI::PositiveNumber);
  app.add_option("--image-size", o->image_size, "observation size (must match training)");
  app.add_option("--max-duration-s", o->max_duration_s, "episode time limit (0: the task's, 15 s cup-on-saucer, 30 s bag-grocery)");
  app.add_option("--placement", o->placement, "object placement range scale (as the training data was collected)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--seed", o->policy_seed, "policy noise seed");
  app.add_option("--device", o->device, "the policy's device: cpu | cuda | cuda:N");
  app.add_option("--weights", o->weights, "auto (EMA when the checkpoint has it) | raw | ema")
      ->check(CLI::IsMember({"auto", "raw", "ema"}));
  app.add_option("--out", *out, "folder for episodes.csv, summary.json and videos/ (default: <checkpoint>/eval_<split>)");
  app.callback([=] {
    if (checkpoint->empty() && o->server.empty()) throw CLI::RequiredError("--checkpoint (or --server)");
    if (checkpoint->empty() && out->empty()) throw CLI::RequiredError("--out (with --server and no --checkpoint)");
    if (!seeds->empty()) {
      const auto colon = seeds->find(':');
      try {
        if (colon == std::string::npos) throw std::invalid_argument("no colon");
        size_t used = 0;
        o->first_seed = std::stoll(seeds->substr(0, colon), &used);
        if (used != colon) throw std::invalid_argument("first");
        const std::string count = seeds->substr(colon + 1);
        o->episodes = std::stoi(count, &used);
        if (used != count.size()) throw std::invalid_argument("count");
      } catch (const std::exception&) {
        throw CLI::ValidationError("--seeds", "'" + *seeds + "' is not FIRST:COUNT (e.g. 5000000:50)");
      }
      if (o->first_seed < 0 || o->episodes < 1)
        throw CLI::ValidationError("--seeds", "'" + *seeds + "': FIRST must be >= 0 and COUNT >= 1");
    }
    std::string dir = out->empty() ? *checkpoint + "/eval_" + o->split : *out;
    auto summary = eval::evaluate(*checkpoint, *o, dir);
    std::cout << eval::format_summary(summary) << "\nresults: " << dir << "\n";
  });
});

}  // namespace
}  // namespace egowam::cli
