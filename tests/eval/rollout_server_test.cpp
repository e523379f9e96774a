// egowam eval --server: the rollouts query a live `egowam serve` on loopback and give the
// in-process evaluation's results, episode by episode, and the same rollout videos.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>

#include "../serve/fixture.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/eval/rollout.h"

namespace egowam::eval {
namespace {

// The frames of a rollout video, decoded.
std::vector<cv::Mat> frames(const std::string& path) {
  cv::VideoCapture video(path);
  std::vector<cv::Mat> out;
  cv::Mat frame;
  while (video.read(frame)) out.push_back(frame.clone());
  return out;
}

bool same_frames(const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].size() != b[i].size() || cv::norm(a[i], b[i], cv::NORM_INF) != 0) return false;
  return true;
}

// Short rollouts of the fixture's checkpoint at 32 px.
EvalOptions short_rollouts(int episodes, uint64_t policy_seed) {
  EvalOptions options;
  options.episodes = episodes;
  options.image_size = 32;
  options.max_duration_s = 2.0;
  options.videos = episodes;
  options.policy_seed = policy_seed;
  return options;
}

// The same episodes, result by result.
void expect_same_episodes(const EvalSummary& a, const EvalSummary& b, size_t count) {
  ASSERT_EQ(a.episodes.size(), count);
  ASSERT_EQ(b.episodes.size(), count);
  for (size_t i = 0; i < count; ++i) {
    const auto &x = a.episodes[i], &y = b.episodes[i];
    EXPECT_EQ(x.seed, y.seed) << i;
    EXPECT_EQ(x.success, y.success) << i;
    EXPECT_EQ(x.stage, y.stage) << i;
    EXPECT_EQ(x.score, y.score) << i;
    EXPECT_EQ(x.duration_s, y.duration_s) << i;
    EXPECT_EQ(x.chunks, y.chunks) << i;
    EXPECT_GE(x.chunks, 2) << i;
  }
}

using EvalServerTest = serve::testing::ServeTest;

TEST_F(EvalServerTest, EvalThroughTheServerEqualsInProcess) {
  EvalOptions options = short_rollouts(2, 3);
  const EvalSummary local = evaluate(dir_, options, fs::join(dir_, "eval_local"));

  auto server = serve::testing::start_server(dir_);
  options.server = "ws://127.0.0.1:" + std::to_string(server->port());
  const EvalSummary remote = evaluate("", options, fs::join(dir_, "eval_server"));
  expect_same_episodes(local, remote, 2);
  EXPECT_EQ(remote.checkpoint, dir_);
  EXPECT_EQ(remote.checkpoint_fingerprint, local.checkpoint_fingerprint);
  EXPECT_EQ(remote.weights, local.weights);
  EXPECT_EQ(remote.success_rate, local.success_rate);
  EXPECT_EQ(remote.score.mean, local.score.mean);
  EXPECT_EQ(remote.options, local.options);
  EXPECT_EQ(server->stats().replies, local.episodes[0].chunks + local.episodes[1].chunks);

  // The robot moved the same way: the videos' frames are equal ...
  for (const auto& e : local.episodes) {
    const std::string name = "videos/id_seed" + std::to_string(e.seed) + ".mp4";
    const auto a = frames(fs::join(dir_, "eval_local/" + name)), b = frames(fs::join(dir_, "eval_server/" + name));
    ASSERT_GE(a.size(), 3u) << name;
    EXPECT_TRUE(same_frames(a, b)) << name;
  }
  // ... and another noise seed moves it otherwise (the comparison above can fail).
  options.policy_seed = 4;
  options.episodes = 1;
  options.videos = 1;
  evaluate("", options, fs::join(dir_, "eval_other"));
  const std::string first = "videos/id_seed" + std::to_string(local.episodes[0].seed) + ".mp4";
  EXPECT_FALSE(same_frames(frames(fs::join(dir_, "eval_local/" + first)), frames(fs::join(dir_, "eval_other/" + first))));
}

// Parallel rollouts (--workers): each worker owns a simulator and a policy (or a server
// connection) and every episode reseeds the policy, so two workers give one worker's results,
// episode by episode and frame by frame, in seed order.
TEST_F(EvalServerTest, TwoWorkersGiveOneWorkersResults) {
  EvalOptions options = short_rollouts(3, 5);
  options.workers = 1;
  const EvalSummary one = evaluate(dir_, options, fs::join(dir_, "eval_one"));
  options.workers = 2;
  const EvalSummary two = evaluate(dir_, options, fs::join(dir_, "eval_two"));
  auto server = serve::testing::start_server(dir_);
  options.server = "ws://127.0.0.1:" + std::to_string(server->port());
  const EvalSummary remote = evaluate("", options, fs::join(dir_, "eval_two_server"));

  for (const EvalSummary* other : {&two, &remote}) {
    expect_same_episodes(one, *other, 3);
    EXPECT_EQ(other->options, one.options);  // the worker count is not part of the result's record
  }
  EXPECT_LT(one.episodes[0].seed, one.episodes[1].seed);
  int chunks = 0;
  for (const auto& e : one.episodes) {
    chunks += e.chunks;
    const std::string name = "videos/id_seed" + std::to_string(e.seed) + ".mp4";
    const auto a = frames(fs::join(dir_, "eval_one/" + name));
    ASSERT_GE(a.size(), 3u) << name;
    EXPECT_TRUE(same_frames(a, frames(fs::join(dir_, "eval_two/" + name)))) << name;
    EXPECT_TRUE(same_frames(a, frames(fs::join(dir_, "eval_two_server/" + name)))) << name;
  }
  EXPECT_EQ(server->stats().replies, chunks);
}

// Lockstep batches (--batch-episodes): groups of consecutive episodes share each policy call, so
// the worker count changes nothing, bit for bit. Against one by one the chunks differ by rounding
// only (policy_test: <= 1e-5), but closed-loop rollouts amplify that within a few chunks (see
// bench/RESULTS.md), so batched episodes are not compared with one-by-one ones frame by frame.
TEST_F(EvalServerTest, LockstepBatchesDoNotDependOnTheWorkerCount) {
  EvalOptions options = short_rollouts(5, 5);
  options.batch_episodes = 3;  // a group of 3 and one of 2
  options.workers = 1;
  const EvalSummary one = evaluate(dir_, options, fs::join(dir_, "eval_batch_one"));
  options.workers = 2;
  const EvalSummary two = evaluate(dir_, options, fs::join(dir_, "eval_batch_two"));
  options.batch_episodes = 1;
  const EvalSummary alone = evaluate(dir_, options, fs::join(dir_, "eval_alone"));
  expect_same_episodes(one, two, 5);
  EXPECT_EQ(one.options, two.options);
  EXPECT_EQ(one.options.value("batch_episodes", 0), 3);
  EXPECT_FALSE(alone.options.contains("batch_episodes")) << "one by one is recorded as it always was";
  for (size_t i = 0; i < 5; ++i) {
    const auto& e = one.episodes[i];
    EXPECT_EQ(e.seed, alone.episodes[i].seed);
    EXPECT_EQ(e.chunks, alone.episodes[i].chunks);
    const std::string name = "videos/id_seed" + std::to_string(e.seed) + ".mp4";
    const auto a = frames(fs::join(dir_, "eval_batch_one/" + name));
    ASSERT_GE(a.size(), 3u) << name;
    EXPECT_TRUE(same_frames(a, frames(fs::join(dir_, "eval_batch_two/" + name)))) << name;
  }
  // A server connection has one noise stream: it steps one episode at a time.
  auto server = serve::testing::start_server(dir_);
  options.server = "ws://127.0.0.1:" + std::to_string(server->port());
  options.batch_episodes = 2;
  EXPECT_THROW(evaluate("", options, fs::join(dir_, "eval_batch_server")), Error);
}

TEST_F(EvalServerTest, AServerOfAnotherCheckpointIsRefused) {
  auto server = serve::testing::start_server(dir_);
  const std::string other = dir_ + "_other";
  serve::testing::write_checkpoint(other);
  EvalOptions options;
  options.episodes = 1;
  options.image_size = 32;
  options.server = "ws://127.0.0.1:" + std::to_string(server->port());
  try {
    evaluate(other, options, "");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not " + other), std::string::npos) << e.what();
  }
  options.image_size = 64;
  try {
    evaluate("", options, "");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("32x32"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(other);
}

}  // namespace
}  // namespace egowam::eval
