"""Drives python/egowam_client.py against a running `egowam serve` for tests/serve/server_test.cpp.

usage: /usr/bin/python3 client_check.py PORT DIR
DIR holds the observation the C++ test also runs in process (ego.u8, wrist.u8: uint8 [H, W, 3]
at the model's size; ego_small.u8: uint8 [48, 40, 3]; proprio.f32) and gets results.json plus
the replies' actions (actions.f32, actions_again.f32, actions_resized.f32).
"""

import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "python"))
import egowam_client  # noqa: E402

port, folder = int(sys.argv[1]), sys.argv[2]
client = egowam_client.Client("127.0.0.1", port)
md = client.metadata
h, w = md["image_size"]
robot = md["embodiments"][md["embodiment"]]
ego = np.fromfile(os.path.join(folder, "ego.u8"), dtype=np.uint8).reshape(h, w, 3)
wrist = np.fromfile(os.path.join(folder, "wrist.u8"), dtype=np.uint8).reshape(h, w, 3)
ego_small = np.fromfile(os.path.join(folder, "ego_small.u8"), dtype=np.uint8).reshape(48, 40, 3)
proprio = np.fromfile(os.path.join(folder, "proprio.f32"), dtype=np.float32)
assert proprio.shape == (robot["proprio_dim"],), proprio.shape


def observation(**changes):
    obs = {
        "observation/ego": ego,
        "observation/wrist_left": wrist,
        "observation/wrist_right": wrist,
        "observation/proprio": proprio,
        "noise_seed": np.uint64(1234),
        "prompt": "ignored: keys the server does not know are left alone",
    }
    for key, value in changes.items():
        key = key.replace("__", "/")
        if value is None:
            del obs[key]
        else:
            obs[key] = value
    return obs


results = {"metadata": {k: v for k, v in md.items()}, "errors": {}}
reply = client.infer(observation())
reply["actions"].astype("<f4").tofile(os.path.join(folder, "actions.f32"))
results["actions_shape"] = list(reply["actions"].shape)
results["actions_dtype"] = reply["actions"].dtype.str
results["server_timing"] = sorted(reply["server_timing"].keys())

bad_proprio = proprio.copy()
bad_proprio[3] = np.nan
malformed = {
    "missing_proprio": observation(observation__proprio=None),
    "missing_ego": observation(observation__ego=None),
    "proprio_shape": observation(observation__proprio=proprio[:7]),
    "proprio_dtype": observation(observation__proprio=proprio.astype(np.int32)),
    "proprio_nan": observation(observation__proprio=bad_proprio),
    "ego_size": observation(observation__ego=ego_small),
    "ego_dtype": observation(observation__ego=ego.astype(np.float32)),
    "wrist_missing": observation(observation__wrist_right=None),
    "embodiment": observation(embodiment="octopus"),
    "noise_seed": observation(noise_seed="seven"),
    "proprio_plain_list": observation(observation__proprio=[0.0] * len(proprio)),
}
for name, obs in malformed.items():
    try:
        client.infer(obs)
        results["errors"][name] = None
    except egowam_client.ServerError as e:
        results["errors"][name] = str(e)
raw = {
    "not_msgpack": b"\xc1 this is not msgpack",
    "truncated": egowam_client.packb(observation())[:-5],
    "not_a_map": egowam_client.packb([1, 2, 3]),
    "text_frame": "hello",
    "oversized": b"\x00" * (md["max_message_bytes"] + 1),
}
for name, message in raw.items():
    reply_raw = client.send_raw(message)
    results["errors"][name] = reply_raw if isinstance(reply_raw, str) else None

# The same request after the errors: the same chunk (noise_seed restarts the stream).
client.infer(observation())["actions"].astype("<f4").tofile(os.path.join(folder, "actions_again.f32"))
# An image of another size, resized by the server when asked.
resized = client.infer(observation(observation__ego=ego_small, resize=True))
resized["actions"].astype("<f4").tofile(os.path.join(folder, "actions_resized.f32"))
client.close()

with open(os.path.join(folder, "results.json"), "w") as f:
    json.dump(results, f, indent=1, default=str)
