#pragma once
// The message of the egowam::Error a piece of code throws, for tests of error reporting.
#include <gtest/gtest.h>

#include <string>

#include "egowam/core/error.h"

namespace egowam::testing {

/// Runs `f`; returns the message of the egowam::Error it throws (a test failure, and "", when it
/// throws none).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an egowam::Error";
  return "";
}

}  // namespace egowam::testing
