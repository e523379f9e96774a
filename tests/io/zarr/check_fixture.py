#!/usr/bin/python3
"""Self-check of the EgoVerse fixture generator against the independent reader (issue 17).

    /usr/bin/python3 tests/io/zarr/check_fixture.py [--keep DIR]

Generates episodes (default 130 frames, plus 250 and 60 frames), reads them back with
read_egoverse.py and compares with truth.npz: every numeric array exactly equal (same dtype),
images within a JPEG mean-absolute-error bound, the stored JPEG lengths, the frame index drawn in
every image. Checks the corner cases the generator promises (omitted inner chunk, out-of-order
bodies, zstd frames without a content size, the unsharded edge chunk, irregular timestamps,
untracked frames, plausible hands), and that malformed inputs make the reader exit 1 with one
line on stderr. Exit 0 on success.
"""

import argparse
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np
import crc32c
import zstandard

HERE = os.path.dirname(os.path.abspath(__file__))
PY = "/usr/bin/python3"
GEN = os.path.join(HERE, "egoverse_fixture.py")
READ = os.path.join(HERE, "read_egoverse.py")
MISSING = 2**64 - 1
# per-frame mean absolute error bound (0..255 scale) between the decoded JPEG and the pixels
# before encoding; measured at quality 85: 240x320 mean 1.1-1.2, max 1.45; small test images
# (48x64, 48x96) carry more edges per pixel: mean 2.1-3.0, max 4.1
JPEG_MAE_MAX = {(240, 320): 2.0}
JPEG_MAE_MAX_SMALL = 5.0

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print("FAIL:", msg)


def run(args):
    return subprocess.run([PY] + args, capture_output=True, text=True)


def shard_index(path, n):
    data = open(path, "rb").read()
    idx = data[-(16 * n + 4):-4]
    assert struct.unpack("<I", data[-4:])[0] == crc32c.crc32c(idx)
    return data, [struct.unpack_from("<QQ", idx, 16 * i) for i in range(n)]


def compare(out_dir, frames, hw):
    truth = np.load(os.path.join(out_dir, "truth.npz"))
    for ep in ("aria", "eva"):
        npz = os.path.join(out_dir, f"{ep}.npz")
        r = run([READ, os.path.join(out_dir, f"{ep}_ep.zarr"), npz])
        check(r.returncode == 0, f"{ep}: reader failed: {r.stderr.strip()}")
        if r.returncode != 0:
            continue
        got = np.load(npz)
        attrs = json.loads(got["attributes_json"].tobytes())
        check(attrs["total_frames"] == frames, f"{ep}: total_frames {attrs['total_frames']}")
        check(attrs["fps"] == 30, f"{ep}: fps")
        check(attrs["embodiment"] == {"aria": "aria_bimanual", "eva": "eva_bimanual"}[ep], f"{ep}: embodiment")
        check(attrs["task_name"] and attrs["task_description"], f"{ep}: task strings")
        tkeys = {k.split("/", 1)[1] for k in truth.files if k.startswith(ep + "/")} - {"left_untracked"}
        gkeys = set(got.files) - {"attributes_json"}
        check(tkeys == gkeys, f"{ep}: key sets differ: {sorted(tkeys ^ gkeys)}")
        feat = set(attrs["features"])
        check(feat == {k for k in gkeys if not k.startswith("jpeg_len.")}, f"{ep}: features keys")
        maes = []
        for k in sorted(tkeys & gkeys):
            t, g = truth[f"{ep}/{k}"], got[k]
            if k.startswith("images."):
                check(t.shape == g.shape == (frames, hw[0], hw[1], 3), f"{ep}/{k}: shape {g.shape}")
                if t.shape != g.shape:
                    continue
                mae = np.abs(t.astype(np.int16) - g.astype(np.int16)).mean(axis=(1, 2, 3))
                maes.append(mae)
                bound = JPEG_MAE_MAX.get(tuple(hw), JPEG_MAE_MAX_SMALL)
                check(mae.max() <= bound, f"{ep}/{k}: JPEG MAE {mae.max():.3f} > {bound}")
                sys.path.insert(0, HERE)
                from egoverse_fixture import frame_index_from_image
                idx = [frame_index_from_image(g[i]) for i in range(frames)]
                check(idx == list(range(frames)), f"{ep}/{k}: frame index not recoverable")
            else:
                check(t.dtype == g.dtype and t.shape == g.shape and np.array_equal(t, g),
                      f"{ep}/{k}: differs ({t.dtype}{t.shape} vs {g.dtype}{g.shape})")
        if maes:
            m = np.concatenate(maes)
            print(f"  {ep} ({frames} frames): JPEG MAE mean {m.mean():.3f}, max {m.max():.3f}")
    return truth


def check_layout(out_dir, truth, frames):
    aria = os.path.join(out_dir, "aria_ep.zarr")
    eva = os.path.join(out_dir, "eva_ep.zarr")
    P = -(-frames // 100) * 100
    n = P // 100
    # omitted chunk in pad_test (both episodes) when there is a second chunk
    for ep in (aria, eva):
        _, idx = shard_index(os.path.join(ep, "pad_test", "c", "0", "0"), n)
        if n >= 2:
            check(idx[1] == (MISSING, MISSING), f"{ep}: pad_test chunk 1 not omitted: {idx[1]}")
        check(idx[0] != (MISSING, MISSING), f"{ep}: pad_test chunk 0 omitted")
    # out-of-order bodies: aria numeric arrays reversed, images.front_1 permuted
    if n >= 2:
        _, idx = shard_index(os.path.join(aria, "left.obs_keypoints", "c", "0", "0"), n)
        check(idx[0][0] > idx[1][0], "aria left.obs_keypoints: bodies are not reversed")
    _, idx = shard_index(os.path.join(aria, "images.front_1", "c", "0"), P)
    offs = [o for o, _ in idx]
    check(offs != sorted(offs), "aria images.front_1: bodies are in order")
    # zstd frames without a content size
    for ep, key, path in ((aria, "obs_head_pose", ("c", "0", "0")),
                          (eva, "right.cmd_joints", ("c", "0", "0")),
                          (eva, "images.left_wrist", ("c", "0"))):
        nn = P if key.startswith("images.") else n
        data, idx = shard_index(os.path.join(ep, key, *path), nn)
        o, b = idx[0]
        cs = zstandard.get_frame_parameters(data[o:o + b]).content_size
        check(cs == zstandard.CONTENTSIZE_UNKNOWN, f"{ep} {key}: zstd frame has a content size")
    data, idx = shard_index(os.path.join(aria, "left.obs_ee_pose", "c", "0", "0"), n)
    o, b = idx[0]
    check(zstandard.get_frame_parameters(data[o:o + b]).content_size == 100 * 7 * 8,
          "aria left.obs_ee_pose: zstd frame lacks the content size")
    # unsharded obs_eye_gaze: one file per chunk, edge chunk stored at full size
    meta = json.load(open(os.path.join(aria, "obs_eye_gaze", "zarr.json")))
    check(meta["shape"] == [frames, 3] and [c["name"] for c in meta["codecs"]] == ["bytes", "zstd"],
          "aria obs_eye_gaze: metadata")
    for c in range(-(-frames // 100)):
        f = os.path.join(aria, "obs_eye_gaze", "c", str(c), "0")
        check(os.path.isfile(f), f"aria obs_eye_gaze: {f} missing")
        if os.path.isfile(f):
            raw = zstandard.ZstdDecompressor().decompressobj().decompress(open(f, "rb").read())
            check(len(raw) == 100 * 3 * 4, f"aria obs_eye_gaze: chunk {c} is {len(raw)} bytes")
    # images padded with the last JPEG
    data, idx = shard_index(os.path.join(eva, "images.front_1", "c", "0"), P)
    dec = lambda i: zstandard.ZstdDecompressor().decompressobj().decompress(data[idx[i][0]:idx[i][0] + idx[i][1]])
    check(all(dec(i) == dec(frames - 1) for i in range(frames, P)), "eva images.front_1: padding is not the last JPEG")
    # timestamps: aria irregular, eva regular; padding zeros
    ta = truth["aria/obs_rgb_timestamps_ns"]
    d = np.diff(ta)
    if frames > 10:
        check(len(set(d.tolist())) > 2 and d.min() > 30_000_000 and d.max() >= 66_000_000,
              "aria timestamps are not irregular 33 ms steps with skips")
    te = np.diff(truth["eva/obs_rgb_timestamps_ns"])
    check(te.min() >= 33_333_333 and te.max() <= 33_333_334, "eva timestamps irregular")
    # untracked left hand
    u = truth["aria/left_untracked"]
    kp = truth["aria/left.obs_keypoints"]
    check(len(u) >= 1 and np.all(kp[u] == 1e9), "untracked frames are not all 1e9")
    tracked = np.setdiff1d(np.arange(frames), u)
    check(np.all(np.abs(kp[tracked]) < 10), "tracked keypoints not plausible")
    # hands: unit quaternions, smooth, grip range, non-degenerate palm
    for side in ("left", "right"):
        for key in ("obs_ee_pose", "obs_wrist_pose"):
            p = truth[f"aria/{side}.{key}"]
            check(np.allclose(np.linalg.norm(p[:, 3:], axis=1), 1, atol=1e-12), f"{side}.{key}: not unit")
            check(np.abs(np.diff(p[:, :3], axis=0)).max() < 0.05, f"{side}.{key}: not smooth")
            check(np.abs(np.diff(p[:, 3:], axis=0)).max() < 0.1, f"{side}.{key}: quaternion jumps")
        k = truth[f"aria/{side}.obs_keypoints"].reshape(frames, 21, 3)
        ok = np.arange(frames) if side == "right" else tracked
        grip = np.linalg.norm(k[ok, 4] - k[ok, 8], axis=1)
        if frames >= 100:
            check(grip.min() < 0.02 and grip.max() > 0.085 and grip.min() >= 0.0149 and grip.max() <= 0.0901,
                  f"{side}: thumb-index distance range {grip.min():.4f}..{grip.max():.4f}")
        n_ = np.cross(k[ok, 5] - k[ok, 0], k[ok, 17] - k[ok, 0])
        check(np.linalg.norm(n_, axis=1).min() > 1e-3, f"{side}: degenerate palm")
        # palm position in front of the head camera (camera z forward)
        head = truth["aria/obs_head_pose"]
        for i in ok[:: max(1, len(ok) // 10)]:
            w, x, y, z = head[i, 3:]
            R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                          [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                          [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            pc = R.T @ (truth[f"aria/{side}.obs_ee_pose"][i, :3] - head[i, :3])
            check(0.2 < pc[2] < 0.7 and abs(pc[0]) < 0.35, f"{side}: palm not in front of the camera at {i}: {pc}")
    for side in ("left", "right"):
        g = truth[f"eva/{side}.gripper"]
        check(g.min() >= 0 and g.max() <= 1, f"eva {side}.gripper range")


def expect_failure(out_dir, name, mutate, needle):
    src = os.path.join(out_dir, "aria_ep.zarr")
    dst = os.path.join(out_dir, f"bad_{name}.zarr")
    shutil.rmtree(dst, ignore_errors=True)
    shutil.copytree(src, dst)
    mutate(dst)
    r = run([READ, dst, os.path.join(out_dir, f"bad_{name}.npz")])
    lines = r.stderr.strip().splitlines()
    ok = (r.returncode == 1 and len(lines) == 1 and lines[0].startswith("read_egoverse: ")
          and needle.lower() in lines[0].lower())
    check(ok, f"malformed '{name}': rc {r.returncode}, stderr {r.stderr.strip()!r}, wanted {needle!r}")
    if ok:
        print(f"  {name}: {lines[0]}")


def rewrite(path, fn):
    data = bytearray(open(path, "rb").read())
    data = fn(data)
    open(path, "wb").write(bytes(data))


def check_malformed(out_dir):
    kp = lambda d: os.path.join(d, "left.obs_keypoints", "c", "0", "0")

    def flip_index_byte(d):
        rewrite(kp(d), lambda b: b[:-10] + bytes([b[-10] ^ 0x01]) + b[-9:])

    def truncate(d):
        rewrite(kp(d), lambda b: b[:len(b) // 2])

    def truncate_tiny(d):
        rewrite(kp(d), lambda b: b[:7])

    def offset_past(d):
        def fn(b):
            n = 2
            idx = bytearray(b[-(16 * n + 4):-4])
            struct.pack_into("<Q", idx, 0, len(b) + 1000)
            return b[:-(16 * n + 4)] + idx + struct.pack("<I", crc32c.crc32c(bytes(idx)))
        rewrite(kp(d), fn)

    def short_chunk(d):
        # re-encode chunk 0 of left.obs_keypoints with half of its rows, a valid index
        path = kp(d)
        b = open(path, "rb").read()
        n = 2
        idx = [struct.unpack_from("<QQ", b, len(b) - 16 * n - 4 + 16 * i) for i in range(n)]
        o, nb = idx[0]
        raw = zstandard.ZstdDecompressor().decompressobj().decompress(b[o:o + nb])
        body = zstandard.ZstdCompressor().compress(raw[:len(raw) // 2])
        o1, nb1 = idx[1]
        data = b[o1:o1 + nb1] + body
        new = struct.pack("<QQ", nb1, len(body)) + struct.pack("<QQ", 0, nb1)
        open(path, "wb").write(data + new + struct.pack("<I", crc32c.crc32c(new)))

    def edit_meta(key, fn):
        def m(d):
            p = os.path.join(d, key, "zarr.json")
            j = json.load(open(p))
            fn(j)
            json.dump(j, open(p, "w"))
        return m

    def bad_json(d):
        open(os.path.join(d, "obs_head_pose", "zarr.json"), "a").write("{oops")

    def bad_group_json(d):
        open(os.path.join(d, "zarr.json"), "w").write('{"zarr_format": 3, "node_type": "group", ')

    def garbage_zstd(d):
        def fn(b):
            b[0:4] = b"\x00\x01\x02\x03"  # chunk bodies are reversed: chunk 1 is at 0
            return b
        rewrite(kp(d), fn)

    def bad_vlen(d):
        p = os.path.join(d, "images.front_1", "c", "0")
        rewrite(p, lambda b: b[:-10] + bytes([b[-10] ^ 0xFF]) + b[-9:])

    expect_failure(out_dir, "index_crc", flip_index_byte, "CRC32C")
    expect_failure(out_dir, "truncated", truncate, "obs_keypoints")
    expect_failure(out_dir, "truncated_tiny", truncate_tiny, "truncated")
    expect_failure(out_dir, "offset_past", offset_past, "past the end")
    expect_failure(out_dir, "short_chunk", short_chunk, "expected")
    expect_failure(out_dir, "wrong_dtype", edit_meta("obs_head_pose", lambda j: j.update(data_type="float63")), "data_type")
    expect_failure(out_dir, "dtype_size", edit_meta("obs_head_pose", lambda j: j.update(data_type="float32")), "expected")
    expect_failure(out_dir, "unknown_codec", edit_meta(
        "obs_head_pose", lambda j: j["codecs"][0]["configuration"]["codecs"][1].update(name="lz5")), "unknown codec")
    expect_failure(out_dir, "shape_mismatch", edit_meta(
        "obs_head_pose", lambda j: j["codecs"][0]["configuration"].update(chunk_shape=[100, 6])), "does not divide")
    expect_failure(out_dir, "rank_mismatch", edit_meta(
        "obs_head_pose", lambda j: j.update(shape=[j["shape"][0]])), "rank")
    expect_failure(out_dir, "short_array", edit_meta(
        ".", lambda j: j["attributes"].update(total_frames=201)), "total_frames")
    expect_failure(out_dir, "bad_json", bad_json, "bad JSON")
    expect_failure(out_dir, "bad_group_json", bad_group_json, "bad JSON")
    expect_failure(out_dir, "garbage_zstd", garbage_zstd, "zstd")
    expect_failure(out_dir, "bad_vlen_index", bad_vlen, "CRC32C")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--keep", help="generate into this folder and keep it")
    a = ap.parse_args()
    base = a.keep or tempfile.mkdtemp(prefix="egoverse_check_")
    try:
        for frames, hw in ((130, (240, 320)), (250, (48, 64)), (60, (48, 96))):
            out = os.path.join(base, f"f{frames}")
            args = [GEN, out, "--frames", str(frames), "--seed", str(frames)]
            if hw != (240, 320):
                args += ["--image-hw", str(hw[0]), str(hw[1])]
            r = run(args)
            check(r.returncode == 0, f"generator failed: {r.stderr.strip()}")
            if r.returncode != 0:
                continue
            truth = compare(out, frames, hw)
            check_layout(out, truth, frames)
            if frames == 130:
                check_malformed(out)
        # determinism: same seed, same bytes
        r1 = os.path.join(base, "det1")
        r2 = os.path.join(base, "det2")
        run([GEN, r1, "--frames", "30", "--image-hw", "24", "48"])
        run([GEN, r2, "--frames", "30", "--image-hw", "24", "48"])
        for ep in ("aria_ep.zarr", "eva_ep.zarr"):
            d = subprocess.run(["diff", "-r", os.path.join(r1, ep), os.path.join(r2, ep)], capture_output=True)
            check(d.returncode == 0, f"{ep}: generator is not deterministic")
    finally:
        if not a.keep:
            shutil.rmtree(base, ignore_errors=True)
    if failures:
        print(f"check_fixture: {len(failures)} failure(s)")
        return 1
    print("check_fixture: OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
