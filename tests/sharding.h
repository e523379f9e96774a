#pragma once
// Skips a test of sharded steps where this LibTorch cannot take them (model/parallel.h
// concurrent_conv_gradients_ok: Debian trixie's LibTorch 2.6), naming why: there shard_refusal
// refuses them, which tests/model/sharded_test.cpp's refusal test checks.
#include <gtest/gtest.h>

#include "egowam/model/parallel.h"

#define EGOWAM_SKIP_UNLESS_SHARDED_STEPS_WORK()                                                       \
  do {                                                                                                \
    if (!::egowam::model::concurrent_conv_gradients_ok())                                             \
      GTEST_SKIP() << "this LibTorch gets convolution weight gradients wrong when two threads take "  \
                      "them at once, so steps are not sharded (model/parallel.h)";                    \
  } while (0)
