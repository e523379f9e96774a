#pragma once
// A C++ client of `egowam serve` (the robot side of serve/protocol.h): connects, reads the
// metadata message, sends observations and returns action chunks. `egowam eval --server` and
// `egowam bench serve` run their rollouts and measurements through it. Torch- and Boost-free.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "egowam/policy/policy.h"
#include "egowam/serve/protocol.h"

namespace egowam::serve {

class Client {
 public:
  /// Connects to `url` (ws://HOST:PORT[/PATH]) and reads the metadata; throws egowam::Error
  /// naming the url when the server cannot be reached or refuses (e.g. a wrong api key).
  static Client connect(const std::string& url, const std::string& api_key = "");
  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;
  ~Client();

  /// The metadata message as sent, and as parsed.
  const std::string& metadata_message() const;
  const ModelSpec& metadata() const;

  /// Sends one binary message and returns the reply; `text` (when given) says whether it came
  /// as a text frame (the server's error replies).
  std::string request(std::string_view message, bool* text = nullptr);
  /// The chunk for `observation`; `noise_seed` restarts this connection's noise stream first.
  /// Throws egowam::Error with the server's message on an error reply. `timing`: the reply's
  /// server_timing.
  policy::ActionChunk act(const policy::Observation& observation, std::optional<uint64_t> noise_seed = {},
                          ServerTiming* timing = nullptr);
  /// Closes the websocket (also on destruction).
  void close();

 private:
  struct Impl;
  explicit Client(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace egowam::serve
