// The study verb: the whole simulator study as one resumable command.
#include <iostream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/pipeline/study.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar study_verb("study", "run (or resume) the BC vs WAM study on the simulator and write its report",
                         [](CLI::App& app) {
  auto o = std::make_shared<pipeline::StudyOptions>();
  o->jobs = 0;  // one stage per core
  app.add_option("--preset", o->preset, "smoke | sim-small | paper, or a YAML path");
  app.add_option("--task", o->task, "simulator task");
  app.add_option("--arms", o->arms,
                 "core (robot-only BC, BC + wild, WAM-3D-Flow + wild and the one-factor controls) | heads (core with "
                 "the other world heads) | ablation (the unaligned-human ablation) | all | comma list of arm names");
  app.add_flag("--pilot", o->pilot,
               "the pilot that sizes the study: the primary comparison's arms on study.pilot.seeds training seeds "
               "and study.pilot.episodes calibration episodes; writes pilot.md (variance components, seeds needed)");
  app.add_option("--out", o->out, "study folder (default: study/<preset>-<task>)");
  app.add_option("--jobs", o->jobs,
                 "stages at once after data collection, each a process with its share of the cores (0: one per core)");
  app.add_option("--stage", o->stage, "run one stage only (how --jobs runs them)")->group("");
  app.add_option("--launcher", o->launcher,
                 "local (stages as processes here) | slurm (each stage an sbatch job; docs/cluster.md)")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  app.add_flag("--wait", o->wait, "with --launcher slurm: stay until every job has ended and print the report");
  app.add_option("--sbatch-arg", o->sbatch_args, "with --launcher slurm: one more sbatch argument for every job (repeatable)")
      ->allow_extra_args(false);
  auto status = std::make_shared<std::string>();
  auto cancel = std::make_shared<std::string>();
  app.add_option("--status", *status, "print the state of every stage a study queued on SLURM; exit 0 only if all are done");
  app.add_option("--cancel", *cancel, "scancel every queued or running SLURM job of a study");
  app.add_option("overrides", o->overrides, "dotted overrides, key=value");
  app.callback([=] {
    if (!status->empty()) {
      if (!pipeline::study_status(*status, std::cout)) {
        std::cout.flush();  // the table before the error line
        fail(*status, ": not every stage is done (see the table above)");
      }
      return;
    }
    if (!cancel->empty()) {
      std::cout << "cancelled " << pipeline::study_cancel(*cancel) << " SLURM jobs of " << *cancel << "\n";
      return;
    }
    if (global_options().allow_unknown) o->program_args.push_back("--allow-unknown");
    if (global_options().verbose) o->program_args.push_back("--verbose");
    if (!o->stage.empty()) {
      pipeline::run_study(*o);
      return;
    }
    auto result = pipeline::run_study(*o);
    if (result.report.empty()) return;  // queued on SLURM, not waited for
    std::cout << fs::read_text(result.report) << "\n" << (o->pilot ? "pilot" : "report") << ": " << result.report
              << "\n";
  });
});

}  // namespace
}  // namespace egowam::cli
