#pragma once
// The policy server's wire format, openpi's remote-inference protocol (openpi_client's
// websocket_client_policy.py and msgpack_numpy.py): msgpack messages over a websocket;
// NumPy arrays as maps {"__ndarray__": true, "data": <bytes>, "dtype": "<f4", "shape": [..]},
// NumPy scalars as {"__npgeneric__": true, "data": <value>, "dtype": ".."} (marker keys are
// msgpack bin, as numpy's packer writes them; either str or bin keys are read). Errors travel
// as text frames, as openpi's server sends its traceback. The keys are in docs/serve.md.
// Torch-free.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/policy/policy.h"
#include "egowam/serve/msgpack.h"

namespace egowam::serve {

/// Observation keys.
inline constexpr const char* kEgoKey = "observation/ego";
inline constexpr const char* kWristLeftKey = "observation/wrist_left";
inline constexpr const char* kWristRightKey = "observation/wrist_right";
inline constexpr const char* kProprioKey = "observation/proprio";
inline constexpr const char* kEmbodimentKey = "embodiment";
inline constexpr const char* kNoiseSeedKey = "noise_seed";
inline constexpr const char* kResizeKey = "resize";
/// Reply keys.
inline constexpr const char* kActionsKey = "actions";
inline constexpr const char* kTimingKey = "server_timing";

/// A request the server answers with an error (bad key, shape, dtype, value, size, encoding).
class RequestError : public Error {
 public:
  explicit RequestError(const std::string& message) : Error(message) {}
};

/// What a client needs to know about the served model; the metadata message carries it.
struct ModelSpec {
  struct Embodiment {
    std::string name;
    int64_t proprio_dim = 14;
    int64_t wrist_cameras = 0;  // 0 or 2 (left, right)
    double horizon_s = 1.0;     // the chunk spans (0, horizon_s] after the observation
  };
  std::string checkpoint;              // the server's checkpoint folder
  std::string checkpoint_fingerprint;  // run::checkpoint_fingerprint
  std::string normalizer_hash;         // hash of the checkpoint's stats.json
  std::string weights;                 // "ema" | "raw"
  std::string rotation;                // "ypr" | "rot6d": the action and proprio layout
  int64_t image_height = 64, image_width = 64;
  int64_t chunk_k = 16, action_dim = 14;
  int64_t euler_steps = 10;
  int64_t max_message_bytes = 0;
  std::vector<Embodiment> embodiments;

  /// "robot" when the model has a robot stem, else the first embodiment.
  std::string default_embodiment() const;
  /// The embodiment named `name`; throws RequestError listing the served ones.
  const Embodiment& embodiment(const std::string& name) const;
};

/// The spec of a loaded policy and its checkpoint folder (config.yaml for the horizons,
/// stats.json for the normaliser hash). `euler_steps`: the steps the policy integrates with.
ModelSpec model_spec(const policy::Policy& policy, const std::string& checkpoint_dir, int64_t euler_steps);

/// Names of the values of one action step (and of the proprio vector) for a rotation:
/// left_x, left_y, left_z, left_yaw, ..., right_gripper.
std::vector<std::string> step_layout(const std::string& rotation);

/// The metadata message sent on connect.
std::string metadata_message(const ModelSpec& spec);
/// The inverse (for C++ clients: egowam eval --server); throws Error naming the missing key.
ModelSpec parse_metadata(std::string_view message);

/// An observation decoded from a message; `observation`'s images point into the buffers here.
struct Request {
  policy::Observation observation;
  std::string ego, wrist_left, wrist_right;  // [H, W, 3] uint8
  std::optional<uint64_t> noise_seed;

  Request() = default;
  Request(const Request&) = delete;
  Request& operator=(const Request&) = delete;
};

/// Decodes and checks one observation message against `spec`; throws RequestError naming the
/// key, the expected dtype and shape, and what was sent.
void parse_request(std::string_view message, const ModelSpec& spec, const msgpack::DecodeLimits& limits,
                   Request& out);

/// The observation message for `observation` (C++ clients); `resize` lets the server resize.
std::string request_message(const policy::Observation& observation, std::optional<uint64_t> noise_seed = {},
                            bool resize = false);

struct ServerTiming {
  double infer_ms = 0;       // the policy's act() of this request
  double total_ms = 0;       // message received -> reply encoded
  double prev_total_ms = -1; // the previous request on this connection including its send; < 0: none
};

/// The reply to one observation: {"actions": float32 [k, d], "server_timing": {...}}.
std::string action_reply(const policy::ActionChunk& chunk, const ServerTiming& timing);
/// The chunk of a reply (and its server_timing into `timing` when given); throws Error naming
/// the missing or malformed key.
policy::ActionChunk parse_action_reply(std::string_view message, ServerTiming* timing = nullptr);

/// `text` with every byte outside printable ASCII written as \xNN, at most `max` bytes of it:
/// client-sent names echoed in (UTF-8 text frame) error messages.
std::string printable(std::string_view text, size_t max = 64);

}  // namespace egowam::serve
