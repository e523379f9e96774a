// `--checkpoint` for the verbs that load a policy (not in the EGOWAM_SUBSET=model build).
#include "egowam/run/run_dir.h"
#include "verbs.h"

namespace egowam::cli {

CLI::Option* add_checkpoint_option(CLI::App& app, std::string& target, const std::string& help) {
  return app.add_option("--checkpoint", target, help + "; a run folder means its latest checkpoint")
      ->transform([](const std::string& path) { return run::resolve_checkpoint(path); }, "", "checkpoint");
}

}  // namespace egowam::cli
