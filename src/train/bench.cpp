#include "egowam/train/bench.h"

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/percentile.h"
#include "egowam/data/synthetic.h"
#include "egowam/train/metrics_log.h"

namespace egowam::train {

namespace {

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::string run_train_bench(const TrainBenchOptions& o) {
  check(!o.binary.empty() && fs::exists(o.binary), "bench train: egowam binary '", o.binary, "' not found");
  check(o.steps >= 10, "bench train: --steps ", o.steps, " must be at least 10");
  check(!o.nproc.empty(), "bench train: no --nproc values");
  const bool temporary = o.dir.empty();
  std::string dir = o.dir;
  if (temporary) {
    std::string pattern = (std::filesystem::temp_directory_path() / "egowam_bench_train_XXXXXX").string();
    check(mkdtemp(pattern.data()) != nullptr, "bench train: cannot create a temporary folder");
    dir = pattern;
  }
  const std::string data_dir = fs::join(dir, "data");
  if (!fs::exists(fs::join(data_dir, "dataset.json"))) {
    data::SyntheticOptions synthetic;
    synthetic.length = 60;
    data::write_synthetic_dataset(data_dir, o.episodes, o.episodes, /*seed=*/1, synthetic, /*overwrite=*/true, 0.0);
  }
  struct Row {
    int nproc;
    double steps_per_s, samples_per_s, allreduce_s;
  };
  std::vector<Row> rows;
  const int64_t log_every = std::max<int64_t>(1, o.steps / 10);
  for (int n : o.nproc) {
    check(n >= 1, "bench train: --nproc ", n, " must be at least 1");
    const std::string run = fs::join(dir, "run_np" + std::to_string(n));
    std::filesystem::remove_all(run);
    std::ostringstream cmd;
    cmd << quoted(o.binary) << " -q --threads " << n * o.threads_per_rank << " train " << quoted(o.config);
    for (const auto& ov : o.overrides) cmd << " " << quoted(ov);
    for (const char* e : {"robot", "human"}) cmd << " " << quoted(std::string("train.data.") + e + "=" + data_dir);
    cmd << " train.steps=" << o.steps << " train.log_every=" << log_every << " train.checkpoint_every=0"
        << " train.diagnostics_every=0 --out " << quoted(run) << " --nproc " << n << " > /dev/null";
    log_info("bench train: ", n, " rank(s), ", o.threads_per_rank, " thread(s) each, ", o.steps, " steps");
    const int status = std::system(cmd.str().c_str());
    check(status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0, "bench train: ", cmd.str(), " failed");
    auto table = read_metrics_csv(fs::join(run, "metrics.csv"));
    const auto& steps = table.at("step");
    const auto& rate = table.at("samples_per_s");
    std::vector<double> rates, reduces;
    for (size_t i = 0; i < steps.size(); ++i) {
      if (steps[i] < o.steps / 5) continue;  // warm-up: allocator, caches, first checkpoints
      rates.push_back(rate[i]);
      if (table.count("allreduce_s")) reduces.push_back(table.at("allreduce_s")[i]);
    }
    // Samples per step over every rank: each rank takes train.batch of every embodiment.
    const Config config = Config::load(fs::join(run, "config.yaml"));
    int64_t per_step = 0;
    for (const char* e : {"robot", "human"}) per_step += config.get<int64_t>(std::string("train.batch.") + e, 8);
    per_step *= n;
    const double samples = percentile(rates, 0.5);
    rows.push_back({n, samples / static_cast<double>(per_step), samples, percentile(reduces, 0.5)});
  }
  std::ostringstream out;
  out << std::fixed;
  out << "| ranks | threads/rank | steps/s | samples/s | scaling efficiency | all-reduce ms/step |\n"
      << "|---|---|---|---|---|---|\n";
  const double base = rows.front().samples_per_s / rows.front().nproc;  // samples/s per rank at the first count
  for (const auto& r : rows) {
    out << "| " << r.nproc << " | " << o.threads_per_rank << " | " << std::setprecision(2) << r.steps_per_s << " | "
        << std::setprecision(1) << r.samples_per_s << " | " << std::setprecision(2)
        << r.samples_per_s / (base * r.nproc) << " | " << std::setprecision(2) << r.allreduce_s * 1e3 << " |\n";
  }
  out << "\nconfig " << o.config << ", " << o.steps << " steps per run (median over the logged intervals after step "
      << o.steps / 5 << "), synthetic data (" << o.episodes << " episodes per embodiment)\n";
  if (temporary) std::filesystem::remove_all(dir);
  return out.str();
}

}  // namespace egowam::train
