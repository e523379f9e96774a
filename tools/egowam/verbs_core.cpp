// Verbs of the core area: config inspection, what the build runs on.
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/core/options.h"
#include "egowam/model/model_config.h"
#ifndef EGOWAM_MODEL_SUBSET
#include "egowam/train/trainer.h"
#endif
#include "egowam/pipeline/info.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar config_verb("config", "print a preset or YAML file fully resolved, with overrides applied",
                          [](CLI::App& app) {
  auto preset = std::make_shared<std::string>("smoke");
  auto overrides = std::make_shared<std::vector<std::string>>();
  auto doc = std::make_shared<bool>(false);
  CLI::Option* preset_option = app.add_option("preset", *preset, "preset name under configs/ or a YAML path");
  app.add_option("overrides", *overrides, "dotted overrides, key=value");
  app.add_flag("--doc", *doc,
               "print the option tables instead (key, type, default, bound, what it sets): every setting, or with "
               "a key prefix in place of the preset those under it (egowam config --doc model.trunk)");
  app.callback([=] {
    if (*doc) {
      std::cout << options::format_options(preset_option->count() ? *preset : "");
      return;
    }
    Config config = Config::load(*preset);
    config.apply_overrides(*overrides);
    // The values the trainer and the model would refuse, refused here too (a file holding
    // other sections only, like configs/model/smoke.yaml, prints as it is).
#ifndef EGOWAM_MODEL_SUBSET
    if (config.has("train")) train::TrainerOptions::from_config(config);
#endif
    if (config.has("model") && config.has("data")) model::ModelConfig::from_config(config);
    std::cout << config.dump();
  });
});

VerbRegistrar info_verb("info", "what this build runs on: versions, threads, BLAS, oneDNN, CUDA, NCCL, GL renderer",
                        [](CLI::App& app) {
  auto json = std::make_shared<bool>(false);
  app.add_flag("--json", *json, "as one JSON object");
  app.callback([=] {
    const nlohmann::json info = pipeline::build_info();
    std::cout << (*json ? info.dump(2) + "\n" : pipeline::format_info(info));
  });
});

}  // namespace
}  // namespace egowam::cli
