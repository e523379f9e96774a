# The policy server (egowam serve), its C++ client and its benchmark. Boost.Beast/Asio
# (header-only) only inside server.cpp and client.cpp; only the benchmark needs LibTorch.
# Boost's own BoostConfig.cmake (Boost >= 1.70 ships it; CMake 3.30 drops its FindBoost module).
find_package(Boost 1.74 REQUIRED CONFIG)
egowam_library(egowam_serve TORCH
  SOURCES src/serve/bench.cpp
  PLAIN src/serve/client.cpp src/serve/msgpack.cpp src/serve/protocol.cpp src/serve/server.cpp
  DEPS egowam_policy egowam_run Boost::boost Threads::Threads)
