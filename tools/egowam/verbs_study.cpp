// The study verb: the whole simulator study as one resumable command.
#include <iostream>

#include "egowam/core/fs.h"
#include "egowam/pipeline/study.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar study_verb("study", "run (or resume) the BC vs WAM study on the simulator and write its report",
                         [](CLI::App& app) {
  auto o = std::make_shared<pipeline::StudyOptions>();
  app.add_option("--preset", o->preset, "smoke | sim-small | paper, or a YAML path");
  app.add_option("--task", o->task, "simulator task");
  app.add_option("--arms", o->arms, "core | all | comma list of arm names");
  app.add_option("--out", o->out, "study folder (default: study/<preset>-<task>)");
  app.add_option("overrides", o->overrides, "dotted overrides, key=value");
  app.callback([=] {
    auto result = pipeline::run_study(*o);
    std::cout << fs::read_text(result.report) << "\nreport: " << result.report << "\n";
  });
});

}  // namespace
}  // namespace egowam::cli
