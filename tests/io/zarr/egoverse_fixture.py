#!/usr/bin/python3
"""EgoVerse Zarr v3 fixture generator (issue 17).

    /usr/bin/python3 tests/io/zarr/egoverse_fixture.py OUT_DIR [--frames N] [--seed S]
                     [--image-hw H W]

Writes into OUT_DIR:
  aria_ep.zarr/  an Aria human episode (embodiment "aria_bimanual")
  eva_ep.zarr/   an Eva robot episode  (embodiment "eva_bimanual")
  truth.npz      the generator's own arrays, unpadded (first total_frames rows):
                   aria/<key>, eva/<key>         every numeric array, dtype as written
                   aria/images.front_1, ...      uint8 [T,H,W,3] RGB before JPEG encoding
                   aria/jpeg_len.images.front_1  int64 [T] stored JPEG sizes (same for eva)
                   aria/left_untracked           int64 frame indices whose left keypoints are 1e9

The bytes are written by hand from the format section of issue 17 (no zarr-python):
a flat Zarr v3 group, each array one shard spanning it (sharding_indexed, inner chunks
[100, D...] for numeric arrays and [1] for images, inner codecs bytes(little)+zstd or
vlen-bytes+zstd, index bytes(little)+crc32c at the end of the shard), the time axis padded to
a multiple of 100 (numeric padding zeros, images repeat the last JPEG).

Deliberate corner cases (the C++ reader must handle each):
  * omitted inner chunk: the numeric array `pad_test` [T,1] (both episodes) is (frame+1) for
    frames < 100 and 0 from frame 100 on, so with T in (100, 200] its whole inner chunk
    [100, 200) equals the fill value and is omitted, index entry (2^64-1, 2^64-1).
    (Any other all-fill inner chunk is omitted too, by the same rule.)
  * out-of-order bodies: in aria_ep.zarr every sharded numeric array stores its inner chunk
    bodies in reverse C order, and `images.front_1` in a seeded random permutation;
    eva_ep.zarr uses C order (what zarr-python's Morton order is for an [n, 1] grid).
  * zstd frames without a content size (zstandard level 3, write_content_size=False):
    aria `obs_head_pose`, eva `right.cmd_joints` and eva `images.left_wrist`; every other
    chunk comes from numcodecs' Zstd (level 0 = default), which writes the content size.
  * unsharded array: aria `obs_eye_gaze` float32 [T,3] (not padded), codecs [bytes, zstd],
    regular chunks [100,3], one file per chunk c/<i>/0; the edge chunk is stored at the full
    100 rows, the rows past T being fill (0).
  * irregular time axis: aria `obs_rgb_timestamps_ns` steps by 1/30 s with a few frames
    skipped (2 or 3 steps); every aria pose is sampled at the real timestamp.
  * untracked hand: in a few frames every coordinate of `left.obs_keypoints` is 1e9.

Image content: a smooth gradient with a sinusoidal texture, a bright square whose position
depends on the frame index, and the frame index as 10 bits drawn as black/white blocks on
the top row (see `frame_index_from_image`).
"""

import argparse
import json
import os
import shutil
import struct
import sys

import numpy as np
import crc32c
import zstandard
from numcodecs.zstd import Zstd
from PIL import Image
import io

FILL_U64 = 2**64 - 1
INNER_ROWS = 100
FPS = 30
NS_PER_FRAME = 1e9 / FPS
UNTRACKED = 1e9

# ----------------------------------------------------------------------------------------
# geometry helpers


def quat_from_matrix(R):
    """w-first unit quaternion of a rotation matrix (Shepperd's method)."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def poses_from(positions, rotations):
    """[T,7] poses (x y z qw qx qy qz); quaternion signs kept continuous, first has w >= 0."""
    out = np.zeros((len(positions), 7))
    prev = None
    for i, (p, R) in enumerate(zip(positions, rotations)):
        q = quat_from_matrix(R)
        if prev is None:
            if q[0] < 0:
                q = -q
        elif np.dot(q, prev) < 0:
            q = -q
        prev = q
        out[i, :3] = p
        out[i, 3:] = q
    return out


def normalize(v):
    return v / np.linalg.norm(v)


# ----------------------------------------------------------------------------------------
# hand model: keypoints in a hand-local frame (x: wrist -> fingers, y: across the palm from
# little to index for a right hand, z = x cross y: palm normal). MANO21 order.

# MCP positions (x, y, z) in metres and phalanx lengths (proximal, middle, distal).
FINGERS = [  # index, middle, ring, little
    ((0.000, 0.028, 0.0), (0.040, 0.024, 0.020)),
    ((0.004, 0.008, 0.0), (0.045, 0.028, 0.022)),
    ((0.000, -0.011, 0.0), (0.042, 0.026, 0.021)),
    ((-0.008, -0.028, 0.0), (0.032, 0.020, 0.018)),
]
WRIST_LOCAL = np.array([-0.085, 0.0, 0.0])
THUMB_CMC_LOCAL = np.array([-0.060, 0.025, 0.012])
PALM_LOCAL = np.array([-0.040, 0.0, 0.0])  # the palm-pose origin


def hand_keypoints_local(curl, aperture, mirror):
    """21 x 3 keypoints in the hand-local frame.

    curl: finger flexion in [0, 1]; aperture: thumb-tip to index-tip distance in metres.
    mirror: negate local y (left hand) so the layout is a mirror image.
    """
    kp = np.zeros((21, 3))
    kp[0] = WRIST_LOCAL
    # fingers 5-20: each phalanx rotates further towards +z (the palm side) as curl grows
    for f, (mcp, lens) in enumerate(FINGERS):
        base = 5 + 4 * f
        p = np.array(mcp, dtype=float)
        kp[base] = p
        angle = 0.0
        spread = (f - 1.5) * 0.06  # fingers fan out slightly
        for j, length in enumerate(lens):
            angle += curl * (0.55, 0.65, 0.45)[j]
            d = np.array([np.cos(angle) * np.cos(spread), np.sin(spread), np.sin(angle)])
            p = p + length * normalize(d)
            kp[base + 1 + j] = p
    # thumb 1-4: CMC fixed, tip placed at the requested distance from the index tip,
    # towards the CMC; MCP and IP on a bent line between CMC and tip
    cmc = THUMB_CMC_LOCAL
    itip = kp[8]
    u = normalize(cmc - itip)
    tip = itip + aperture * u
    kp[1] = cmc
    bow = normalize(np.cross(tip - cmc, np.array([0.0, 0.0, 1.0])))  # in-plane bend
    if bow[1] < 0:
        bow = -bow
    for j, t in ((2, 0.40), (3, 0.72)):
        kp[j] = cmc + t * (tip - cmc) + 0.012 * np.sin(np.pi * t) * bow + np.array([0, 0, 0.006])
    kp[4] = tip
    if mirror:
        kp[:, 1] = -kp[:, 1]
    return kp


# ----------------------------------------------------------------------------------------
# episode content


def aria_timestamps(n, rng):
    """Timeline steps of 1/30 s with a few frames skipped (steps of 2 or 3)."""
    steps = np.ones(n, dtype=np.int64)
    steps[0] = 0
    if n > 10:
        for i in rng.choice(np.arange(5, n), size=min(5, n - 5), replace=False):
            steps[i] = rng.integers(2, 4)
    k = np.cumsum(steps)
    t0 = 1_700_000_000_000_000_000 + int(rng.integers(0, 10**9))
    return t0 + np.round(k * NS_PER_FRAME).astype(np.int64), k


def make_aria(n, rng, hw):
    ts, k = aria_timestamps(n, rng)
    s = k / FPS  # real time in seconds (irregular in the frame index)
    arrays = {}

    # head: world z up; the camera (x right, y down, z forward) looks along world +y,
    # with a smooth yaw / pitch / roll and a swaying position
    R_look = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # columns: cam axes in world
    head_R, head_p = [], []
    for t in s:
        yaw = 0.35 * np.sin(0.9 * t)
        pitch = 0.15 * np.sin(0.6 * t + 0.4)
        roll = 0.08 * np.sin(1.3 * t)
        R = rot_z(yaw) @ R_look @ rot_x(pitch) @ rot_z(roll)
        p = np.array([0.10 * np.sin(0.5 * t), 0.08 * np.sin(0.7 * t + 1.0), 1.55 + 0.03 * np.sin(1.1 * t)])
        head_R.append(R)
        head_p.append(p)
    arrays["obs_head_pose"] = poses_from(head_p, head_R)

    aperture = 0.015 + 0.075 * (0.5 + 0.5 * np.sin(2 * np.pi * s / 2.2))  # 1.5 .. 9 cm
    for side, sign, phase in (("left", -1.0, 0.0), ("right", 1.0, 1.7)):
        ap = aperture if side == "right" else 0.015 + 0.075 * (0.5 + 0.5 * np.sin(2 * np.pi * s / 2.9 + 1.0))
        curl = 0.8 - 0.6 * (ap - 0.015) / 0.075  # close the fingers as the grip closes
        palm_p, palm_R, wrist_p, kps = [], [], [], []
        for i, t in enumerate(s):
            # palm centre on a smooth curve in the camera frame (in front of the head)
            c_cam = np.array([sign * 0.16 + 0.05 * np.sin(1.2 * t + phase),
                              0.18 + 0.04 * np.sin(0.8 * t + phase),
                              0.42 + 0.06 * np.sin(0.5 * t + phase)])
            # hand orientation in the camera frame: fingers forward-ish and up, palm facing in
            R_cam_hand = (rot_x(-1.2 + 0.15 * np.sin(0.7 * t + phase))
                          @ rot_z(0.4 + 0.2 * np.sin(0.9 * t))
                          @ rot_y(0.25 * np.sin(1.1 * t + phase)))
            if side == "left":
                # a true mirror image of a right hand across the camera's x = 0 plane:
                # R_left = M R M_l (M = diag(-1,1,1) in the camera, M_l = diag(1,-1,1) local,
                # det +1), with the local keypoints mirrored in y below
                R_cam_hand = np.diag([-1.0, 1, 1]) @ R_cam_hand @ np.diag([1.0, -1, 1])
            R_w = head_R[i] @ R_cam_hand
            origin_w = head_p[i] + head_R[i] @ c_cam - R_w @ PALM_LOCAL
            kp_local = hand_keypoints_local(curl[i], ap[i], mirror=(side == "left"))
            kp_w = origin_w + kp_local @ R_w.T
            palm_p.append(origin_w + R_w @ PALM_LOCAL)
            wrist_p.append(kp_w[0])
            palm_R.append(R_w)
            kps.append(kp_w.reshape(63))
        arrays[f"{side}.obs_ee_pose"] = poses_from(palm_p, palm_R)
        arrays[f"{side}.obs_wrist_pose"] = poses_from(wrist_p, palm_R)
        arrays[f"{side}.obs_keypoints"] = np.array(kps)

    untracked = sorted({min(n - 1, x) for x in (int(0.13 * n), int(0.13 * n) + 1, int(0.47 * n))})
    untracked = np.array(untracked, dtype=np.int64)
    arrays["left.obs_keypoints"][untracked] = UNTRACKED

    arrays["obs_rgb_timestamps_ns"] = ts
    arrays["pad_test"] = pad_test(n)
    gaze = np.stack([0.1 * np.sin(s), 0.05 * np.cos(0.7 * s), np.ones(n)], axis=1)
    arrays["obs_eye_gaze"] = (gaze / np.linalg.norm(gaze, axis=1, keepdims=True)).astype(np.float32)

    images = {"images.front_1": np.stack([draw_image(i, 0, hw) for i in range(n)])}
    return arrays, images, untracked


def pad_test(n):
    """(frame + 1) for frames < 100, then 0: the inner chunk [100, 200) is all fill."""
    col = np.where(np.arange(n) < INNER_ROWS, np.arange(n) + 1.0, 0.0)
    return col.reshape(n, 1)


def make_eva(n, rng, hw):
    t = np.arange(n) / FPS
    arrays = {}
    for side, sign, ph in (("left", 1.0, 0.0), ("right", -1.0, 2.0)):
        for kind, lead in (("obs", 0.0), ("cmd", 0.05)):  # cmd leads obs by 50 ms
            tt = t + lead
            p = np.stack([0.35 + 0.06 * np.sin(0.9 * tt + ph),
                          sign * 0.05 + 0.08 * np.sin(0.6 * tt + ph),
                          0.22 + 0.05 * np.sin(1.3 * tt + ph)], axis=1)
            Rs = [rot_z(0.3 * np.sin(0.5 * x + ph)) @ rot_y(np.pi / 2 + 0.2 * np.sin(0.8 * x))
                  @ rot_x(0.25 * np.sin(1.1 * x + ph)) for x in tt]
            arrays[f"{side}.{kind}_ee_pose"] = poses_from(p, Rs)
            q = np.stack([(0.4 + 0.1 * j) * np.sin((0.5 + 0.17 * j) * tt + ph + j) for j in range(6)], axis=1)
            arrays[f"{side}.{kind}_joints"] = q
        g = 0.5 + 0.5 * np.sin(2 * np.pi * t / 3.0 + ph)
        arrays[f"{side}.gripper"] = np.clip(g, 0.0, 1.0).reshape(n, 1)
    t0 = 1_710_000_000_000_000_000 + int(rng.integers(0, 10**9))
    arrays["obs_rgb_timestamps_ns"] = t0 + np.round(np.arange(n) * NS_PER_FRAME).astype(np.int64)
    arrays["pad_test"] = pad_test(n)
    images = {}
    for cam, key in enumerate(("images.front_1", "images.right_wrist", "images.left_wrist")):
        images[key] = np.stack([draw_image(i, cam, hw) for i in range(n)])
    return arrays, images


# ----------------------------------------------------------------------------------------
# images

INDEX_BITS = 10


def block_geometry(hw):
    h, w = hw
    size = max(4, min(w // (INDEX_BITS + 2), h // 6))
    return size, size // 2  # block size, left/top margin


_GRIDS = {}


def _grids(hw):
    if hw not in _GRIDS:
        h, w = hw
        y, x = np.mgrid[0:h, 0:w].astype(np.float32)
        g = 40 + 150 * y / h + 12 * np.sin(y / 9.0 + x / 13.0)
        _GRIDS[hw] = (np.arange(w, dtype=np.float32), y + x, 40 + 150 * np.arange(w, dtype=np.float32) / w, g)
    return _GRIDS[hw]


def draw_image(i, cam, hw):
    """Deterministic RGB frame: every value stays within [0, 255] by construction."""
    h, w = hw
    xs, xy, r_ramp, g = _grids(hw)
    img = np.empty((h, w, 3), dtype=np.float32)
    img[..., 0] = (r_ramp + 12 * np.sin(xs / 7.0 + i * 0.2))[None, :]
    img[..., 1] = g
    img[..., 2] = 60 + 60 * cam + 30 * np.sin(xy / 23.0 + i * 0.1)
    sq = max(4, min(h, w) // 6)
    cx = (i * 7) % max(1, w - sq)
    cy = h // 3 + (i * 3) % max(1, h - h // 3 - sq)
    img[cy:cy + sq, cx:cx + sq] = (250, 240, 60)
    size, margin = block_geometry(hw)
    for b in range(INDEX_BITS):
        v = 255 if (i >> b) & 1 else 0
        x0 = margin + b * size
        img[margin:margin + size, x0:x0 + size] = v
    return np.rint(img).astype(np.uint8)


def frame_index_from_image(img):
    """Recovers the frame index drawn by draw_image (works after JPEG)."""
    h, w = img.shape[:2]
    size, margin = block_geometry((h, w))
    i = 0
    for b in range(INDEX_BITS):
        c = img[margin + size // 2, margin + b * size + size // 2].astype(float).mean()
        if c > 127:
            i |= 1 << b
    return i


def jpeg_bytes(rgb):
    buf = io.BytesIO()
    Image.fromarray(rgb, "RGB").save(buf, format="JPEG", quality=85)
    return buf.getvalue()


# ----------------------------------------------------------------------------------------
# Zarr v3 writing


def padded_len(n):
    return ((n + INNER_ROWS - 1) // INNER_ROWS) * INNER_ROWS


ZSTD_CODEC = {"name": "zstd", "configuration": {"level": 0, "checksum": False}}
BYTES_CODEC = {"name": "bytes", "configuration": {"endian": "little"}}


def compress(raw, no_content_size):
    if no_content_size:
        return zstandard.ZstdCompressor(level=3, write_content_size=False).compress(raw)
    return bytes(Zstd(level=0).encode(raw))


def array_meta(shape, data_type, chunk_shape, fill, codecs):
    return {
        "zarr_format": 3,
        "node_type": "array",
        "shape": list(shape),
        "data_type": data_type,
        "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": list(chunk_shape)}},
        "chunk_key_encoding": {"name": "default", "configuration": {"separator": "/"}},
        "fill_value": fill,
        "codecs": codecs,
        "attributes": {},
        "dimension_names": None,
    }


def sharding_codec(inner_shape, inner_codecs):
    return {"name": "sharding_indexed", "configuration": {
        "chunk_shape": list(inner_shape),
        "codecs": inner_codecs,
        "index_codecs": [BYTES_CODEC, {"name": "crc32c"}],
        "index_location": "end",
    }}


def write_json(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f, indent=2)


def chunk_path(adir, ndim, coords):
    p = os.path.join(adir, "c", *[str(c) for c in coords])
    os.makedirs(os.path.dirname(p), exist_ok=True)
    assert len(coords) == ndim
    return p


def write_shard(path, bodies, order):
    """bodies: list in C order, None = omitted (all fill). order: the storage order."""
    data = bytearray()
    index = [(FILL_U64, FILL_U64)] * len(bodies)
    for c in order:
        if bodies[c] is None:
            continue
        index[c] = (len(data), len(bodies[c]))
        data += bodies[c]
    idx = b"".join(struct.pack("<QQ", o, nb) for o, nb in index)
    data += idx + struct.pack("<I", crc32c.crc32c(idx))
    with open(path, "wb") as f:
        f.write(data)


def write_numeric_sharded(root, key, arr, order_mode, no_content_size, rng):
    """arr: [T, D...] (or [T]); padded with zeros to a multiple of 100 rows."""
    n = arr.shape[0]
    P = padded_len(n)
    padded = np.zeros((P,) + arr.shape[1:], dtype=arr.dtype)
    padded[:n] = arr
    inner = (INNER_ROWS,) + arr.shape[1:]
    dt = {np.dtype("float64"): "float64", np.dtype("int64"): "int64",
          np.dtype("float32"): "float32", np.dtype("int32"): "int32"}[arr.dtype]
    fill = 0.0 if arr.dtype.kind == "f" else 0
    adir = os.path.join(root, key)
    os.makedirs(adir)
    write_json(os.path.join(adir, "zarr.json"), array_meta(
        padded.shape, dt, padded.shape, fill, [sharding_codec(inner, [BYTES_CODEC, ZSTD_CODEC])]))
    bodies = []
    for c in range(P // INNER_ROWS):
        block = padded[c * INNER_ROWS:(c + 1) * INNER_ROWS]
        if np.all(block == 0):
            bodies.append(None)
        else:
            bodies.append(compress(block.astype(block.dtype.newbyteorder("<")).tobytes(order="C"),
                                   no_content_size))
    order = storage_order(len(bodies), order_mode, rng)
    write_shard(chunk_path(adir, padded.ndim, [0] * padded.ndim), bodies, order)
    return count_omitted(bodies)


def count_omitted(bodies):
    return sum(b is None for b in bodies)


def storage_order(n, mode, rng):
    if mode == "c":
        return list(range(n))
    if mode == "reversed":
        return list(range(n))[::-1]
    if mode == "random":
        return [int(x) for x in rng.permutation(n)]
    raise ValueError(mode)


def vlen_encode(items):
    out = bytearray(struct.pack("<I", len(items)))
    for it in items:
        out += struct.pack("<I", len(it)) + it
    return bytes(out)


def write_image_sharded(root, key, jpegs, order_mode, no_content_size, rng):
    n = len(jpegs)
    P = padded_len(n)
    items = list(jpegs) + [jpegs[-1]] * (P - n)  # padded frames repeat the last JPEG
    adir = os.path.join(root, key)
    os.makedirs(adir)
    write_json(os.path.join(adir, "zarr.json"), array_meta(
        [P], "variable_length_bytes", [P], "",
        [sharding_codec([1], [{"name": "vlen-bytes"}, ZSTD_CODEC])]))
    bodies = [compress(vlen_encode([it]), no_content_size) for it in items]
    write_shard(chunk_path(adir, 1, [0]), bodies, storage_order(P, order_mode, rng))


def write_numeric_unsharded(root, key, arr):
    """Regular chunks [100, D], codecs [bytes, zstd], one file per chunk, shape not padded."""
    n, d = arr.shape
    adir = os.path.join(root, key)
    os.makedirs(adir)
    dt = {np.dtype("float32"): "float32", np.dtype("float64"): "float64"}[arr.dtype]
    write_json(os.path.join(adir, "zarr.json"), array_meta(
        arr.shape, dt, [INNER_ROWS, d], 0.0, [BYTES_CODEC, ZSTD_CODEC]))
    for c in range((n + INNER_ROWS - 1) // INNER_ROWS):
        block = np.zeros((INNER_ROWS, d), dtype=arr.dtype)  # edge chunk stored full size
        part = arr[c * INNER_ROWS:(c + 1) * INNER_ROWS]
        block[:len(part)] = part
        if np.all(block == 0):
            continue  # an all-fill chunk is not written
        with open(chunk_path(adir, 2, [c, 0]), "wb") as f:
            f.write(compress(block.astype(block.dtype.newbyteorder("<")).tobytes(), False))


# names for the features dict
POSE_NAMES = ["x", "y", "z", "qw", "qx", "qy", "qz"]


def feature_names(key, shape):
    if key.endswith("_pose"):
        return POSE_NAMES
    if key.endswith("keypoints"):
        return [f"kp{j}_{a}" for j in range(21) for a in "xyz"]
    if key.endswith("joints"):
        return [f"joint_{j}" for j in range(shape[0])]
    if key.endswith("gripper"):
        return ["gripper"]
    if key == "obs_eye_gaze":
        return ["x", "y", "z"]
    if key.startswith("images."):
        return ["height", "width", "channel"]
    if key == "obs_rgb_timestamps_ns":
        return ["timestamp_ns"]
    return [f"{key}_{j}" for j in range(shape[0])] if shape else [key]


def write_episode(path, embodiment, task_name, task_description, n, arrays, images,
                  order_numeric, order_images, no_cs, unsharded, rng):
    os.makedirs(path)
    features = {}
    jpeg_lens = {}
    for key in sorted(arrays):
        arr = arrays[key]
        shape = list(arr.shape[1:])
        features[key] = {"dtype": str(arr.dtype), "shape": shape, "names": feature_names(key, shape)}
        if key in unsharded:
            write_numeric_unsharded(path, key, arr)
        else:
            write_numeric_sharded(path, key, arr, order_numeric, key in no_cs, rng)
    for key in sorted(images):
        frames = images[key]
        jpegs = [jpeg_bytes(f) for f in frames]
        jpeg_lens[key] = np.array([len(j) for j in jpegs], dtype=np.int64)
        shape = list(frames.shape[1:])
        features[key] = {"dtype": "image", "shape": shape, "names": feature_names(key, shape)}
        write_image_sharded(path, key, jpegs, order_images.get(key, "c"), key in no_cs, rng)
    write_json(os.path.join(path, "zarr.json"), {
        "zarr_format": 3,
        "node_type": "group",
        "attributes": {
            "embodiment": embodiment,
            "total_frames": int(n),
            "fps": FPS,
            "task_name": task_name,
            "task_description": task_description,
            "features": features,
        },
    })
    return jpeg_lens


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("--frames", type=int, default=130)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--image-hw", type=int, nargs=2, default=[240, 320], metavar=("H", "W"))
    a = ap.parse_args(argv)
    if a.frames < 1 or a.frames >= (1 << INDEX_BITS):
        ap.error(f"--frames must be in [1, {(1 << INDEX_BITS) - 1}]")
    hw = tuple(a.image_hw)
    if hw[0] < 24 or hw[1] < 48:
        ap.error("--image-hw too small (at least 24 x 48)")
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out_dir, exist_ok=True)
    truth = {}

    aria_arrays, aria_images, untracked = make_aria(a.frames, rng, hw)
    p = os.path.join(a.out_dir, "aria_ep.zarr")
    shutil.rmtree(p, ignore_errors=True)
    lens = write_episode(p, "aria_bimanual", "pick_place_cup",
                         "Pick up the cup with either hand and place it on the plate.",
                         a.frames, aria_arrays, aria_images,
                         order_numeric="reversed", order_images={"images.front_1": "random"},
                         no_cs={"obs_head_pose"}, unsharded={"obs_eye_gaze"}, rng=rng)
    for k, v in aria_arrays.items():
        truth[f"aria/{k}"] = v
    for k, v in aria_images.items():
        truth[f"aria/{k}"] = v
        truth[f"aria/jpeg_len.{k}"] = lens[k]
    truth["aria/left_untracked"] = untracked

    eva_arrays, eva_images = make_eva(a.frames, rng, hw)
    p = os.path.join(a.out_dir, "eva_ep.zarr")
    shutil.rmtree(p, ignore_errors=True)
    lens = write_episode(p, "eva_bimanual", "fold_towel",
                         "Fold the towel in half with both arms.",
                         a.frames, eva_arrays, eva_images,
                         order_numeric="c", order_images={},
                         no_cs={"right.cmd_joints", "images.left_wrist"}, unsharded=set(), rng=rng)
    for k, v in eva_arrays.items():
        truth[f"eva/{k}"] = v
    for k, v in eva_images.items():
        truth[f"eva/{k}"] = v
        truth[f"eva/jpeg_len.{k}"] = lens[k]

    np.savez(os.path.join(a.out_dir, "truth.npz"), **truth)  # uncompressed: fast
    return 0


if __name__ == "__main__":
    sys.exit(main())
