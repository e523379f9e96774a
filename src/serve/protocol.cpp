#include "egowam/serve/protocol.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/data/action_chunk.h"
#include "egowam/run/provenance.h"

namespace egowam::serve {
namespace {

using msgpack::Value;

template <typename... Args>
[[noreturn]] void reject(Args&&... args) {
  throw RequestError(detail::concat(std::forward<Args>(args)...));
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < shape.size(); ++i) out << (i ? ", " : "") << shape[i];
  out << "]";
  return out.str();
}

// A NumPy array of a message: the dtype as NumPy names it ("uint8", "float32", "float64"; any
// other dtype string as sent), its shape and a view of its bytes.
struct NdArray {
  std::string dtype;
  std::vector<int64_t> shape;
  std::string_view data;
  std::string describe() const { return dtype + " " + shape_string(shape); }
};

// "<f4" (numpy's dtype.str, what openpi sends) and "float32" (str(dtype)) name the same dtype.
std::string dtype_name(std::string_view sent) {
  static const std::pair<const char*, const char*> kNames[] = {
      {"|u1", "uint8"}, {"<u1", "uint8"}, {"=u1", "uint8"}, {"u1", "uint8"}, {"uint8", "uint8"},
      {"<f4", "float32"}, {"=f4", "float32"}, {"f4", "float32"}, {"float32", "float32"},
      {"<f8", "float64"}, {"=f8", "float64"}, {"f8", "float64"}, {"float64", "float64"}};
  for (const auto& [alias, name] : kNames)
    if (sent == alias) return name;
  return printable(sent, 16);
}

int64_t item_size(const std::string& dtype) {
  if (dtype == "uint8") return 1;
  if (dtype == "float32") return 4;
  if (dtype == "float64") return 8;
  return 0;
}

// An integer that fits int64 (a msgpack int); nullopt for other types.
std::optional<int64_t> as_int(const Value& v) {
  if (v.type != Value::Type::kInt || v.is_unsigned) return std::nullopt;
  return v.integer;
}

// The array under `key`; throws naming the key and `expected` when it is no well-formed array.
NdArray ndarray(const Value& v, const std::string& key, const std::string& expected) {
  const Value* marker = v.find("__ndarray__");
  if (!marker) {
    reject(key, ": expected a NumPy array ", expected, " (a msgpack-numpy map with __ndarray__), got msgpack ",
           v.type_name());
  }
  const Value* data = v.find("data");
  const Value* dtype = v.find("dtype");
  const Value* shape = v.find("shape");
  if (!data || !data->is_text() || !dtype || !dtype->is_text() || !shape || shape->type != Value::Type::kArray)
    reject(key, ": malformed NumPy array (needs bin 'data', str 'dtype' and array 'shape'), expected ", expected);
  NdArray a;
  a.dtype = dtype_name(dtype->bytes);
  a.data = data->bytes;
  int64_t count = 1;
  for (const auto& d : shape->array) {
    const auto n = as_int(d);
    if (!n || *n < 0 || *n > (int64_t(1) << 31)) reject(key, ": shape entries must be integers >= 0, expected ", expected);
    a.shape.push_back(*n);
    // Clamped at 2^40 elements: far above any message, without overflow.
    constexpr int64_t kMax = int64_t(1) << 40;
    count = *n == 0 ? 0 : (count > kMax / *n ? kMax : count * *n);
  }
  const int64_t size = item_size(a.dtype);
  if (size > 0 && static_cast<int64_t>(a.data.size()) != count * size)
    reject(key, ": ", a.describe(), " needs ", count * size, " bytes of data, the message has ", a.data.size());
  return a;
}

// An image [H, W, 3] uint8 under `key`, copied into `out`.
void image(const Value& message, const std::string& key, const ModelSpec& spec, bool resize, std::string& out,
           int& height, int& width) {
  const std::string expected = resize ? std::string("uint8 [H, W, 3]")
                                      : "uint8 " + shape_string({spec.image_height, spec.image_width, 3});
  const Value* v = message.find(key);
  if (!v) reject(key, ": missing, expected ", expected);
  NdArray a = ndarray(*v, key, expected);
  const bool shape_ok = a.shape.size() == 3 && a.shape[2] == 3 && a.shape[0] >= 1 && a.shape[1] >= 1 &&
                        a.shape[0] <= 8192 && a.shape[1] <= 8192 &&
                        (resize || (a.shape[0] == spec.image_height && a.shape[1] == spec.image_width));
  if (a.dtype != "uint8" || !shape_ok) {
    reject(key, ": expected ", expected, resize ? "" : " (the model's image size; send resize=True to have the server resize)",
           ", got ", a.describe());
  }
  out.assign(a.data.data(), a.data.size());
  height = static_cast<int>(a.shape[0]);
  width = static_cast<int>(a.shape[1]);
}

void write_ndarray(msgpack::Writer& w, std::string_view bytes, const char* dtype, const std::vector<int64_t>& shape) {
  w.map(4);
  w.bin("__ndarray__");
  w.boolean(true);
  w.bin("data");
  w.bin(bytes);
  w.bin("dtype");
  w.str(dtype);
  w.bin("shape");
  w.array(static_cast<uint32_t>(shape.size()));
  for (int64_t d : shape) w.integer(d);
}

}  // namespace

std::string printable(std::string_view text, size_t max) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      const char* digits = "0123456789abcdef";
      out += "\\x";
      out.push_back(digits[c >> 4]);
      out.push_back(digits[c & 15]);
    }
  }
  if (text.size() > max) out += "...";
  return out;
}

std::string ModelSpec::default_embodiment() const {
  for (const auto& e : embodiments)
    if (e.name == "robot") return e.name;
  return embodiments.empty() ? "" : embodiments.front().name;
}

const ModelSpec::Embodiment& ModelSpec::embodiment(const std::string& name) const {
  std::string names;
  for (const auto& e : embodiments) {
    if (e.name == name) return e;
    names += (names.empty() ? "" : ", ") + e.name;
  }
  reject(kEmbodimentKey, ": '", printable(name), "' is not served; this model has stems for: ", names);
}

ModelSpec model_spec(const policy::Policy& policy, const std::string& checkpoint_dir, int64_t euler_steps) {
  const model::ModelConfig& m = policy.model_config();
  const Config config = Config::load(fs::join(checkpoint_dir, "config.yaml"));
  ModelSpec spec;
  spec.checkpoint = checkpoint_dir;
  spec.checkpoint_fingerprint = run::checkpoint_fingerprint(checkpoint_dir);
  spec.normalizer_hash = run::file_fingerprint(fs::join(checkpoint_dir, "stats.json"));
  spec.weights = policy.uses_ema() ? "ema" : "raw";
  spec.rotation = data::to_string(data::rotation_rep_from_config(config));
  spec.image_height = m.image_height;
  spec.image_width = m.image_width;
  spec.chunk_k = m.chunk_k;
  spec.action_dim = m.action_dim;
  spec.euler_steps = euler_steps > 0 ? euler_steps : m.action_head.steps;
  for (const auto& e : m.embodiments) {
    ModelSpec::Embodiment out;
    out.name = e.name;
    out.proprio_dim = e.proprio_dim;
    out.wrist_cameras = e.wrist_cameras;
    out.horizon_s = data::ChunkSpec::from_config(config, e.name).horizon_s;
    spec.embodiments.push_back(out);
  }
  return spec;
}

std::vector<std::string> step_layout(const std::string& rotation) {
  const bool ypr = data::parse_rotation_rep(rotation) == data::RotationRep::kYpr;
  std::vector<std::string> names;
  for (const char* arm : {"left", "right"}) {
    for (const char* axis : {"x", "y", "z"}) names.push_back(std::string(arm) + "_" + axis);
    if (ypr) {
      for (const char* angle : {"yaw", "pitch", "roll"}) names.push_back(std::string(arm) + "_" + angle);
    } else {
      for (int i = 0; i < 6; ++i) names.push_back(std::string(arm) + "_rot6d_" + std::to_string(i));
    }
    names.push_back(std::string(arm) + "_gripper");
  }
  return names;
}

std::string metadata_message(const ModelSpec& s) {
  nlohmann::json embodiments = nlohmann::json::object();
  for (const auto& e : s.embodiments) {
    nlohmann::json cameras = {kEgoKey};
    if (e.wrist_cameras > 0) {
      cameras.push_back(kWristLeftKey);
      cameras.push_back(kWristRightKey);
    }
    embodiments[e.name] = {{"proprio_dim", e.proprio_dim},
                           {"wrist_cameras", e.wrist_cameras},
                           {"cameras", cameras},
                           {"horizon_s", e.horizon_s},
                           {"step_dt_s", e.horizon_s / static_cast<double>(s.chunk_k)}};
  }
  const nlohmann::json j = {
      {"model", "egowam"},
      {"version", EGOWAM_VERSION},
      {"checkpoint", s.checkpoint},
      {"checkpoint_fingerprint", s.checkpoint_fingerprint},
      {"normalizer_hash", s.normalizer_hash},
      {"weights", s.weights},
      {"embodiment", s.default_embodiment()},
      {"embodiments", embodiments},
      {"image_size", {s.image_height, s.image_width}},
      {"chunk_k", s.chunk_k},
      {"action_dim", s.action_dim},
      {"rotation", s.rotation},
      {"action_layout", step_layout(s.rotation)},
      {"proprio_layout", step_layout(s.rotation)},
      {"frame", "poses in the ego-camera frame at the observation's time t, metres and radians; grippers 0 open, 1 closed"},
      {"chunk_times", "step i = 1..chunk_k at t + i / chunk_k * horizon_s"},
      {"euler_steps", s.euler_steps},
      {"max_message_bytes", s.max_message_bytes},
      {"scheduling", "queued: one model, requests run one at a time in arrival order"}};
  const std::vector<uint8_t> bytes = nlohmann::json::to_msgpack(j);
  return {bytes.begin(), bytes.end()};
}

ModelSpec parse_metadata(std::string_view message) {
  const auto j = nlohmann::json::from_msgpack(message.begin(), message.end(), true, false);
  check(j.is_object(), "server metadata: not a msgpack map");
  auto get = [&](const char* key) -> const nlohmann::json& {
    check(j.contains(key), "server metadata: key '", key, "' missing (not an egowam server?)");
    return j.at(key);
  };
  ModelSpec s;
  try {
    s.checkpoint = get("checkpoint").get<std::string>();
    s.checkpoint_fingerprint = get("checkpoint_fingerprint").get<std::string>();
    s.normalizer_hash = get("normalizer_hash").get<std::string>();
    s.weights = get("weights").get<std::string>();
    s.rotation = get("rotation").get<std::string>();
    s.image_height = get("image_size").at(0).get<int64_t>();
    s.image_width = get("image_size").at(1).get<int64_t>();
    s.chunk_k = get("chunk_k").get<int64_t>();
    s.action_dim = get("action_dim").get<int64_t>();
    s.euler_steps = get("euler_steps").get<int64_t>();
    s.max_message_bytes = get("max_message_bytes").get<int64_t>();
    for (const auto& [name, e] : get("embodiments").items()) {
      ModelSpec::Embodiment out;
      out.name = name;
      out.proprio_dim = e.at("proprio_dim").get<int64_t>();
      out.wrist_cameras = e.at("wrist_cameras").get<int64_t>();
      out.horizon_s = e.at("horizon_s").get<double>();
      s.embodiments.push_back(out);
    }
  } catch (const nlohmann::json::exception& e) {
    fail("server metadata: ", e.what());
  }
  return s;
}

void parse_request(std::string_view bytes, const ModelSpec& spec, const msgpack::DecodeLimits& limits, Request& out) {
  Value message;
  try {
    message = msgpack::decode(bytes, limits);
  } catch (const msgpack::DecodeError& e) {
    reject(e.what());
  }
  if (!message.is_map()) reject("an observation must be a msgpack map (dict), got msgpack ", message.type_name());

  std::string embodiment = spec.default_embodiment();
  if (const Value* v = message.find(kEmbodimentKey)) {
    if (v->type != Value::Type::kStr) reject(kEmbodimentKey, ": expected a str, got msgpack ", v->type_name());
    embodiment = std::string(v->bytes);
  }
  const ModelSpec::Embodiment& e = spec.embodiment(embodiment);

  bool resize = false;
  if (const Value* v = message.find(kResizeKey)) {
    if (v->type != Value::Type::kBool) reject(kResizeKey, ": expected a bool, got msgpack ", v->type_name());
    resize = v->boolean;
  }

  out.noise_seed.reset();
  if (const Value* v = message.find(kNoiseSeedKey)) {
    // A Python int or a NumPy integer scalar.
    const Value* scalar = v->find("__npgeneric__") ? v->find("data") : v;
    const bool ok = scalar && scalar->type == Value::Type::kInt && (scalar->is_unsigned || scalar->integer >= 0);
    if (!ok) reject(kNoiseSeedKey, ": expected an integer >= 0, got msgpack ", scalar ? scalar->type_name() : "map");
    out.noise_seed = scalar->is_unsigned ? scalar->uinteger : static_cast<uint64_t>(scalar->integer);
  }

  policy::Observation& obs = out.observation;
  obs = policy::Observation();
  obs.embodiment = embodiment;
  int h = 0, w = 0;
  image(message, kEgoKey, spec, resize, out.ego, h, w);
  obs.ego = {reinterpret_cast<const uint8_t*>(out.ego.data()), h, w};
  if (e.wrist_cameras > 0) {
    image(message, kWristLeftKey, spec, resize, out.wrist_left, h, w);
    obs.wrist.push_back({reinterpret_cast<const uint8_t*>(out.wrist_left.data()), h, w});
    image(message, kWristRightKey, spec, resize, out.wrist_right, h, w);
    obs.wrist.push_back({reinterpret_cast<const uint8_t*>(out.wrist_right.data()), h, w});
  }

  const std::string expected = "float32 " + shape_string({e.proprio_dim}) + " (or float64)";
  const Value* p = message.find(kProprioKey);
  if (!p) reject(kProprioKey, ": missing, expected ", expected);
  NdArray a = ndarray(*p, kProprioKey, expected);
  if ((a.dtype != "float32" && a.dtype != "float64") || a.shape != std::vector<int64_t>{e.proprio_dim})
    reject(kProprioKey, ": expected ", expected, " for embodiment '", embodiment, "', got ", a.describe());
  obs.proprio.resize(static_cast<size_t>(e.proprio_dim));
  for (int64_t i = 0; i < e.proprio_dim; ++i) {
    double value;
    if (a.dtype == "float32") {
      float f;
      std::memcpy(&f, a.data.data() + 4 * i, 4);
      value = f;
    } else {
      std::memcpy(&value, a.data.data() + 8 * i, 8);
    }
    if (!std::isfinite(value) || std::abs(value) > 3.0e38)
      reject(kProprioKey, "[", i, "]: ", value, " is not a finite float32 value");
    obs.proprio[static_cast<size_t>(i)] = static_cast<float>(value);
  }
}

std::string request_message(const policy::Observation& obs, std::optional<uint64_t> noise_seed, bool resize) {
  msgpack::Writer w;
  const bool wrist = obs.wrist.size() == 2;
  w.map(static_cast<uint32_t>(3 + (wrist ? 2 : 0) + (noise_seed ? 1 : 0) + (resize ? 1 : 0)));
  w.str(kEmbodimentKey);
  w.str(obs.embodiment);
  auto write_image = [&](const char* key, const policy::ImageU8& img) {
    w.str(key);
    const size_t n = static_cast<size_t>(img.height) * static_cast<size_t>(img.width) * 3;
    write_ndarray(w, {reinterpret_cast<const char*>(img.data), n}, "|u1", {img.height, img.width, 3});
  };
  write_image(kEgoKey, obs.ego);
  if (wrist) {
    write_image(kWristLeftKey, obs.wrist[0]);
    write_image(kWristRightKey, obs.wrist[1]);
  }
  w.str(kProprioKey);
  write_ndarray(w, {reinterpret_cast<const char*>(obs.proprio.data()), obs.proprio.size() * sizeof(float)}, "<f4",
                {static_cast<int64_t>(obs.proprio.size())});
  if (noise_seed) {
    w.str(kNoiseSeedKey);
    w.uinteger(*noise_seed);
  }
  if (resize) {
    w.str(kResizeKey);
    w.boolean(true);
  }
  return w.take();
}

std::string action_reply(const policy::ActionChunk& chunk, const ServerTiming& timing) {
  msgpack::Writer w;
  w.map(2);
  w.str(kActionsKey);
  write_ndarray(w, {reinterpret_cast<const char*>(chunk.values.data()), chunk.values.size() * sizeof(float)}, "<f4",
                {chunk.steps, chunk.dims});
  w.str(kTimingKey);
  w.map(timing.prev_total_ms >= 0 ? 3 : 2);
  w.str("infer_ms");
  w.float64(timing.infer_ms);
  w.str("total_ms");
  w.float64(timing.total_ms);
  if (timing.prev_total_ms >= 0) {
    w.str("prev_total_ms");
    w.float64(timing.prev_total_ms);
  }
  return w.take();
}

policy::ActionChunk parse_action_reply(std::string_view bytes, ServerTiming* timing) {
  const Value message = msgpack::decode(bytes);
  const Value* v = message.find(kActionsKey);
  check(v != nullptr, "server reply: key '", kActionsKey, "' missing");
  NdArray a;
  try {
    a = ndarray(*v, kActionsKey, "float32 [k, d]");
  } catch (const RequestError& e) {
    fail("server reply: ", e.what());
  }
  check(a.dtype == "float32" && a.shape.size() == 2, "server reply: ", kActionsKey, ": expected float32 [k, d], got ",
        a.describe());
  policy::ActionChunk chunk;
  chunk.steps = a.shape[0];
  chunk.dims = a.shape[1];
  chunk.values.resize(static_cast<size_t>(chunk.steps * chunk.dims));
  std::memcpy(chunk.values.data(), a.data.data(), a.data.size());
  if (timing) {
    const Value* t = message.find(kTimingKey);
    auto number = [&](const char* key, double fallback) {
      const Value* x = t ? t->find(key) : nullptr;
      return x && x->type == Value::Type::kFloat ? x->number : fallback;
    };
    timing->infer_ms = number("infer_ms", 0);
    timing->total_ms = number("total_ms", 0);
    timing->prev_total_ms = number("prev_total_ms", -1);
  }
  return chunk;
}

}  // namespace egowam::serve
