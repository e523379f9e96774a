// Data-parallel training (train/distributed.h): the launcher's environment, the loader's
// shards, and whole runs of the egowam binary as 2 ranks on loopback Gloo.
#include "egowam/train/distributed.h"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <thread>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/stats.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/safetensors.h"
#include "egowam/model/checkpoint.h"
#include "egowam/train/loader.h"
#include "egowam/train/metrics_log.h"
#include "error_message.h"
#include "ranks.h"
#include "shell.h"
#include "train/tiny_dataset.h"

namespace egowam::train {
namespace {

namespace stdfs = std::filesystem;
using testing::error_of;

TEST(WorldFromEnvironment, ReadsTorchrunAndSlurmNamesAndRejectsBadValues) {
  auto world = [](std::map<std::string, std::string> env) {
    return world_from_environment([env](const char* name) -> const char* {
      auto it = env.find(name);
      return it == env.end() ? nullptr : it->second.c_str();
    });
  };
  EXPECT_FALSE(world({}).distributed());
  EXPECT_EQ(world({}).source, "none");

  auto t = world({{"RANK", "1"}, {"WORLD_SIZE", "4"}, {"LOCAL_RANK", "1"}, {"MASTER_ADDR", "10.0.0.2"},
                  {"MASTER_PORT", "29555"}});
  EXPECT_EQ(t.source, "torchrun");
  EXPECT_EQ(t.rank, 1);
  EXPECT_EQ(t.world_size, 4);
  EXPECT_EQ(t.local_rank, 1);
  EXPECT_EQ(t.master_addr, "10.0.0.2");
  EXPECT_EQ(t.master_port, 29555);
  EXPECT_FALSE(t.launcher_store);
  EXPECT_TRUE(world({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"TORCHELASTIC_USE_AGENT_STORE", "True"}}).launcher_store);

  auto s = world({{"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "8"}, {"SLURM_LOCALID", "1"}, {"MASTER_ADDR", "node01"}});
  EXPECT_EQ(s.source, "slurm");
  EXPECT_EQ(s.rank, 5);
  EXPECT_EQ(s.world_size, 8);
  EXPECT_EQ(s.local_rank, 1);
  EXPECT_EQ(s.master_port, 29500);
  // torchrun's names win over SLURM's (torchrun inside an allocation).
  EXPECT_EQ(world({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"SLURM_PROCID", "3"}, {"SLURM_NTASKS", "8"}}).world_size, 2);

  auto error = [&](std::map<std::string, std::string> env) { return error_of([&] { world(env); }); };
  EXPECT_EQ(error({{"RANK", "x"}, {"WORLD_SIZE", "2"}}), "train: environment RANK='x' is not an integer >= 0");
  EXPECT_EQ(error({{"RANK", "2"}, {"WORLD_SIZE", "2"}}), "train: environment RANK=2 is not below WORLD_SIZE=2");
  EXPECT_EQ(error({{"RANK", "0"}}), "train: environment sets RANK but not WORLD_SIZE (a launcher sets both)");
  EXPECT_EQ(error({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "70000"}}),
            "train: environment MASTER_PORT=70000 is not a TCP port (1-65535)");
  EXPECT_NE(error({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}}).find("neither MASTER_ADDR nor SLURM_JOB_NODELIST"),
            std::string::npos);
  // Under srun with nothing set: the step's first node, and a port of the job's own.
  auto srun = world({{"SLURM_PROCID", "1"}, {"SLURM_NTASKS", "2"}, {"SLURM_JOB_NODELIST", "gpu[03-05,9],cpu1"},
                     {"SLURM_STEP_NODELIST", "gpu[04-05]"}, {"SLURM_JOB_ID", "123456"}});
  EXPECT_EQ(srun.master_addr, "gpu04");
  EXPECT_EQ(srun.master_port, 20000 + 123456 % 20000);
  EXPECT_EQ(world({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}, {"SLURM_JOB_NODELIST", "vm"}}).master_addr, "vm");
  EXPECT_EQ(first_host("a,b"), "a");
  EXPECT_EQ(first_host("node[7]"), "node7");
  EXPECT_EQ(first_host("n[]"), "");
}

// A tiny robot + human synthetic dataset with 3D tracks.
class DataParallel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    configure_runtime(2);
    root_ = testing::write_tiny_training_dataset("egowam_distributed_test");
  }
  static void TearDownTestSuite() { stdfs::remove_all(root_); }

  // `egowam train smoke` overrides: 6 steps of a flow3d WAM, `batch` samples per embodiment per rank.
  static std::vector<std::string> overrides(int batch, const std::string& extra = "") {
    std::vector<std::string> o = {"train.data.robot=" + fs::join(root_, "data"),
                                  "train.data.human=" + fs::join(root_, "data"),
                                  "train.steps=6",
                                  "train.warmup_steps=2",
                                  "train.batch.robot=" + std::to_string(batch),
                                  "train.batch.human=" + std::to_string(batch),
                                  "train.log_every=1",
                                  "train.checkpoint_every=3",
                                  "train.loader.workers=1",
                                  "train.dist.check_every=1",
                                  "train.dist.timeout_s=20",
                                  "model.world.head=flow3d",
                                  "model.world.flow3d.points=16",
                                  // The paper trunk's draws: per sample, so the ranks' shards drop
                                  // out as one process's batch does (model/draws.h).
                                  "model.trunk.dropout=0.1",
                                  "model.trunk.drop_path=0.2"};
    if (!extra.empty()) o.push_back(extra);
    return o;
  }
  static std::string command(const std::vector<std::string>& args) {
    std::string c = EGOWAM_BINARY;
    for (const auto& a : args) c += " '" + a + "'";
    return c;
  }
  static std::string train_command(const std::string& out, int batch, int nproc, const std::string& extra = "") {
    std::vector<std::string> args = {"--threads", "2", "train", "smoke"};
    for (const auto& o : overrides(batch, extra)) args.push_back(o);
    args.insert(args.end(), {"--out", out, "--nproc", std::to_string(nproc)});
    return command(args);
  }
  static std::map<std::string, torch::Tensor> weights(const std::string& run, int step) {
    char name[32];
    std::snprintf(name, sizeof(name), "step_%07d", step);
    return io::load_safetensors(fs::join(fs::join(fs::join(run, "checkpoints"), name), model::kWeightsFile));
  }

  // One rank started by hand with the launcher's variables; stderr to `log`.
  static pid_t spawn_rank(int rank, int port, const std::vector<std::string>& args, const std::string& log) {
    testing::RankLaunch launch;
    launch.program = EGOWAM_BINARY;
    launch.args = args;
    launch.rank = rank;
    launch.port = port;
    launch.log = log;
    return testing::spawn_rank(launch);
  }
  static int wait_for(pid_t pid, double seconds) { return testing::wait_for(pid, seconds); }
  static int free_port() { return testing::free_loopback_port(); }
  static std::vector<std::string> train_args(const std::string& out, const std::string& extra = "",
                                             int64_t steps = 6) {
    std::vector<std::string> args = {"--threads", "1", "train", "smoke"};
    for (const auto& o : overrides(2, extra)) args.push_back(o);
    args.push_back("train.steps=" + std::to_string(steps));
    args.insert(args.end(), {"--out", out});
    return args;
  }
  static std::string read(const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  static std::string root_;
};
std::string DataParallel::root_;

// The sample stream: rank r of N makes rows [r B, (r + 1) B) of the global batch of N B samples,
// draws included, so the shards together are the batch of one process with N B.
TEST_F(DataParallel, TheRanksShardsAreTheBatchOfOneProcess) {
  Config config = Config::load("smoke");
  config.apply_overrides(overrides(2));
  auto loader_with = [&](int batch, int rank, int world) {
    return testing::loader_of(config, [&](LoaderOptions& o) {
      for (auto& [e, b] : o.batch_size) b = batch;
      o.rank = rank;
      o.world_size = world;
      o.world_target = "flow3d";
      o.world_queries = 16;
    });
  };
  auto whole = loader_with(4, 0, 1), first = loader_with(2, 0, 2), second = loader_with(2, 1, 2);
  for (int64_t step : {0, 5}) {
    auto w = whole->make(step), a = first->make(step), b = second->make(step);
    ASSERT_EQ(w.size(), 2u);
    for (size_t e = 0; e < w.size(); ++e) {
      for (auto field : {&model::EmbodimentBatch::ego, &model::EmbodimentBatch::proprio, &model::EmbodimentBatch::actions,
                         &model::EmbodimentBatch::flow_u, &model::EmbodimentBatch::flow_eps}) {
        ASSERT_TRUE((w[e].*field).defined());
        EXPECT_TRUE(torch::equal(w[e].*field, torch::cat({a[e].*field, b[e].*field}))) << w[e].embodiment << " step " << step;
      }
      EXPECT_TRUE(torch::equal(w[e].world.query_uv, torch::cat({a[e].world.query_uv, b[e].world.query_uv})));
      EXPECT_TRUE(torch::equal(w[e].world.seeds, torch::cat({a[e].world.seeds, b[e].world.seeds})));
      EXPECT_TRUE(torch::equal(w[e].seeds, torch::cat({a[e].seeds, b[e].seeds})));
      EXPECT_FALSE(torch::equal(a[e].flow_eps, b[e].flow_eps));  // the shards are different samples
    }
  }
}

// Issue 16's acceptance: 2 ranks x batch B give the weights of 1 process x batch 2B, and the
// ranks hold identical weights after every step (train.dist.check_every = 1 fails otherwise).
TEST_F(DataParallel, TwoRanksTrainAsOneProcessWithTwiceTheBatch) {
  const std::string two = fs::join(root_, "two"), one = fs::join(root_, "one");
  auto [rc2, out2] = testing::run_command(train_command(two, 2, 2));
  ASSERT_EQ(rc2, 0) << out2;
  auto [rc1, out1] = testing::run_command(train_command(one, 4, 1));
  ASSERT_EQ(rc1, 0) << out1;
  auto a = weights(two, 6), b = weights(one, 6);
  ASSERT_EQ(a.size(), b.size());
  // Over the whole weight vector: Adam turns the rounding differences of a parameter whose
  // gradient is ~0 (sum of 4 samples vs mean of two sums of 2) into updates of +-lr, so single
  // near-zero tensors may differ by their own size while the model is the same.
  double diff = 0, norm = 0;
  bool moved = false;
  auto start = weights(one, 3);
  for (const auto& [name, t] : b) {
    ASSERT_TRUE(a.count(name)) << name;
    diff += (a.at(name) - t).pow(2).sum().item<double>();
    norm += t.pow(2).sum().item<double>();
    moved = moved || !torch::equal(t, start.at(name));
  }
  EXPECT_TRUE(moved) << "the weights did not change between steps 3 and 6";
  EXPECT_LT(std::sqrt(diff / norm), 1e-5) << "relative weight difference";
  // The same losses at every step (the same samples and draws): to float rounding.
  auto one_table = read_metrics_csv(fs::join(one, "metrics.csv")), two_table = read_metrics_csv(fs::join(two, "metrics.csv"));
  for (const std::string column : {"total", "action/robot", "action/human", "world/human"}) {
    ASSERT_EQ(one_table[column].size(), 6u) << column;
    for (size_t i = 0; i < 6; ++i)
      EXPECT_NEAR(two_table[column][i], one_table[column][i], 1e-5 * std::abs(one_table[column][i]) + 1e-7)
          << column << " at step " << i;
  }
  EXPECT_GT(one_table["world/human"][0], 0) << "the world term is part of the comparison";
  // Rank 0 alone wrote the run: each step once in the metrics, one TensorBoard file.
  auto table = read_metrics_csv(fs::join(two, "metrics.csv"));
  EXPECT_EQ(table["step"], (std::vector<double>{0, 1, 2, 3, 4, 5}));
  int events = 0;
  for (const auto& entry : stdfs::directory_iterator(two))
    events += entry.path().filename().string().rfind("events.out.tfevents", 0) == 0;
  EXPECT_EQ(events, 1);
  // The logged samples per second count both ranks' samples.
  EXPECT_GT(table["samples_per_s"].back(), 0);
}

// Gradient buckets whose all-reduces start inside the backward (10 KiB buckets: dozens of them)
// give the weights of averaging after the backward, bit for bit, and they did start inside it.
TEST_F(DataParallel, BucketsStartedInsideTheBackwardGiveTheSameWeights) {
  auto run = [&](const std::string& name, bool overlap) {
    const std::string out = fs::join(root_, name);
    std::vector<std::string> args = {"--threads", "2", "train", "smoke"};
    for (const auto& o : overrides(2, "train.dist.bucket_mb=0.01")) args.push_back(o);
    args.insert(args.end(), {std::string("train.dist.overlap=") + (overlap ? "true" : "false"), "--out", out,
                             "--nproc", "2"});
    auto [rc, log] = testing::run_command(command(args));
    EXPECT_EQ(rc, 0) << log;
    return std::make_pair(out, log);
  };
  const auto [inside, inside_log] = run("overlap", true);
  const auto [after, after_log] = run("no_overlap", false);
  std::smatch m;
  const std::regex started("([0-9]+) of ([0-9]+) gradient bucket\\(s\\) started inside the backward");
  ASSERT_TRUE(std::regex_search(inside_log, m, started)) << inside_log;
  EXPECT_GT(std::stoi(m[2]), 10) << "buckets";
  EXPECT_GT(std::stoi(m[1]), std::stoi(m[2]) / 2) << "most buckets start inside the backward";
  ASSERT_TRUE(std::regex_search(after_log, m, started)) << after_log;
  EXPECT_EQ(m[1], "0");
  auto a = weights(inside, 6), b = weights(after, 6);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : b) EXPECT_TRUE(torch::equal(a.at(name), t)) << name;
}

// Ranks whose steps are sharded (2 ranks x 2 threads, train.shards=2: each rank's batch of 2
// trained as 2 slices side by side) train as unsharded ranks: the losses within 1e-4 and the
// weights within 1e-4 of the weight vector's norm after 6 steps (a sharded step's gradients are
// the whole batch's to 1e-5). This data's world targets are all valid, so it does not tell a
// shard's own world normaliser from the averaged one: model/sharded_test.cpp does.
TEST_F(DataParallel, ShardedRanksTrainAsUnshardedRanks) {
  auto run = [&](const std::string& name, int shards) {
    const std::string out = fs::join(root_, name);
    std::vector<std::string> args = {"--threads", "4", "train", "smoke"};
    for (const auto& o : overrides(2, "train.shards=" + std::to_string(shards))) args.push_back(o);
    args.insert(args.end(), {"--out", out, "--nproc", "2"});
    auto [rc, log] = testing::run_command(command(args));
    EXPECT_EQ(rc, 0) << log;
    EXPECT_NE(log.find(shards == 1 ? "on 1 shard" : "on 2 shards side by side"), std::string::npos) << log;
    return out;
  };
  const std::string sharded = run("sharded", 2), whole = run("unsharded", 1);
  auto a = read_metrics_csv(fs::join(sharded, "metrics.csv")), b = read_metrics_csv(fs::join(whole, "metrics.csv"));
  for (const std::string column : {"total", "world/robot", "world/human"}) {
    ASSERT_EQ(a[column].size(), 6u) << column;
    for (size_t i = 0; i < 6; ++i)
      EXPECT_NEAR(a[column][i], b[column][i], 1e-4 * std::abs(b[column][i]) + 1e-7) << column << " at step " << i;
  }
  auto wa = weights(sharded, 6), wb = weights(whole, 6);
  double diff = 0, norm = 0;
  for (const auto& [name, t] : wb) {
    ASSERT_TRUE(wa.count(name)) << name;
    diff += (wa.at(name) - t).pow(2).sum().item<double>();
    norm += t.pow(2).sum().item<double>();
  }
  EXPECT_LT(std::sqrt(diff / norm), 1e-4) << "relative weight difference";
}

// A 2-rank run stopped after step 4 and resumed from its step-3 checkpoint (as after a crash)
// ends with exactly the weights of an uninterrupted 2-rank run.
TEST_F(DataParallel, AKilledAndResumedRunEndsAsAnUninterruptedOne) {
  const std::string whole = fs::join(root_, "whole"), cut = fs::join(root_, "cut");
  auto [rc, out] = testing::run_command(train_command(whole, 2, 2));
  ASSERT_EQ(rc, 0) << out;
  auto [rc_cut, out_cut] = testing::run_command(train_command(cut, 2, 2, "train.stop_after=4"));
  ASSERT_EQ(rc_cut, 0) << out_cut;
  stdfs::remove_all(fs::join(cut, "checkpoints/step_0000004"));
  fs::write_text_atomic(fs::join(cut, "checkpoints/latest"), "step_0000003\n");
  auto [rc_resume, out_resume] = testing::run_command(
      command({"--threads", "2", "train", "--resume", cut, "train.stop_after=0", "--nproc", "2"}));
  ASSERT_EQ(rc_resume, 0) << out_resume;
  auto a = weights(whole, 6), b = weights(cut, 6);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  // A resume with another world size is allowed, with a warning.
  auto [rc_other, out_other] = testing::run_command(
      command({"--threads", "2", "train", "--resume", cut, "train.steps=7", "--nproc", "1"}));
  ASSERT_EQ(rc_other, 0) << out_other;
  EXPECT_NE(out_other.find("was written by a run of 2 rank(s), this one has 1"), std::string::npos) << out_other;
}

// kill -9 of one rank: the other exits non-zero within the timeout, naming the dead rank.
TEST_F(DataParallel, AKilledRankMakesTheOtherFailNamingItWithinTheTimeout) {
  const std::string out = fs::join(root_, "killed");
  const int port = free_port();
  const auto args = train_args(out, "train.dist.timeout_s=15", 100000);
  const std::string log0 = fs::join(root_, "killed0.log"), log1 = fs::join(root_, "killed1.log");
  const pid_t r0 = spawn_rank(0, port, args, log0), r1 = spawn_rank(1, port, args, log1);
  // Wait until the ranks are training (rank 0 logs steps).
  const auto start = std::chrono::steady_clock::now();
  while (read(fs::join(out, "metrics.csv")).find("\n3,") == std::string::npos) {
    ASSERT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 120)
        << "the ranks did not start training: " << read(log0) << read(log1);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(kill(r1, SIGKILL), 0);
  waitpid(r1, nullptr, 0);
  // Bounded wait (no timing assertion): rank 0 ends, with an error, instead of hanging.
  const int status = wait_for(r0, 30);
  ASSERT_NE(status, -1) << "rank 0 still ran 30 s after rank 1 was killed: " << read(log0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << read(log0);
  const std::string log = read(log0);
  EXPECT_NE(log.find("train: rank 0: "), std::string::npos) << log;
  EXPECT_NE(log.find("rank 1 (pid " + std::to_string(r1) + ") has exited"), std::string::npos) << log;
}

// Bad launches are one-line errors, never hangs: ranks with different configs, a master port
// already taken, a master that does not answer.
TEST_F(DataParallel, MismatchedConfigsAndBadRendezvousesAreOneLineErrors) {
  {
    const int port = free_port();
    const std::string out = fs::join(root_, "mismatch");
    const std::string log0 = fs::join(root_, "mismatch0.log"), log1 = fs::join(root_, "mismatch1.log");
    const pid_t r0 = spawn_rank(0, port, train_args(out), log0);
    const pid_t r1 = spawn_rank(1, port, train_args(out, "train.lr=0.001"), log1);
    const int s0 = wait_for(r0, 60), s1 = wait_for(r1, 60);
    EXPECT_TRUE(WIFEXITED(s0) && WEXITSTATUS(s0) == 1) << read(log0);
    EXPECT_TRUE(WIFEXITED(s1) && WEXITSTATUS(s1) == 1) << read(log1);
    EXPECT_NE(read(log1).find("error: train: rank 1: the resolved config differs from rank 0's"), std::string::npos)
        << read(log1);
    EXPECT_FALSE(fs::exists(fs::join(out, "config.yaml"))) << "a run that never started looks complete";
  }
  {
    // Rank 0 cannot serve on a port another program listens on.
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(addr);
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    ASSERT_EQ(listen(fd, 4), 0);
    getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    const int port = ntohs(addr.sin_port);
    const std::string log = fs::join(root_, "busy.log");
    const int status = wait_for(spawn_rank(0, port, train_args(fs::join(root_, "busy"), "train.dist.timeout_s=5"), log), 30);
    close(fd);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << read(log);
    EXPECT_NE(read(log).find("error: train: rank 0: cannot serve the rendezvous at 127.0.0.1:" + std::to_string(port)),
              std::string::npos)
        << read(log);
  }
  {
    // Rank 1 cannot reach a master that is not there.
    const std::string log = fs::join(root_, "unreachable.log");
    const int port = free_port();
    // Bounded wait (no timing assertion): -1 from wait_for is a hang.
    const int status =
        wait_for(spawn_rank(1, port, train_args(fs::join(root_, "unreachable"), "train.dist.timeout_s=3"), log), 30);
    ASSERT_NE(status, -1) << "rank 1 still waited 30 s for a master that is not there: " << read(log);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << read(log);
    EXPECT_NE(read(log).find("error: train: rank 1: cannot reach the rendezvous at 127.0.0.1:" + std::to_string(port)),
              std::string::npos)
        << read(log);
  }
}

}  // namespace
}  // namespace egowam::train
