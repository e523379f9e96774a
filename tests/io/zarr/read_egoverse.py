#!/usr/bin/python3
"""Independent EgoVerse Zarr v3 episode reader (issue 17).

    /usr/bin/python3 tests/io/zarr/read_egoverse.py EPISODE.zarr OUT.npz

Decodes every array of the flat group EPISODE.zarr (sharded with sharding_indexed, index at
the end or the start with its CRC32C checked; or unsharded with one file per chunk, a missing
chunk file being fill) through the codecs bytes / zstd / vlen-bytes / crc32c, trims every
array to attributes.total_frames rows (except `annotations`), and writes OUT.npz with:
  <key>           every numeric array, dtype as stored (float64, int64, float32, ...)
  <key>           for each image array (variable-length bytes named images.*):
                  uint8 [T, H, W, 3] decoded RGB (PIL)
  jpeg_len.<key>  int64 [T] stored byte length of each image
  annotations     (if present, not trimmed) 1-D unicode array, one JSON string per element
  attributes_json the group attributes as JSON, UTF-8 bytes in a 1-D uint8 array (so that
                  readers of numeric .npy only, such as egowam's, read it too):
                  json.loads(np.load(...)["attributes_json"].tobytes())
On malformed input prints one line `read_egoverse: <file>: <problem>` to stderr, exits 1.

Shares no code with egoverse_fixture.py: the decoding here is written from the Zarr v3
spec (core, sharding_indexed, crc32c, bytes, zstd, vlen-bytes).
"""

import io
import json
import math
import os
import struct
import sys

import numpy as np
import crc32c
import zstandard
from PIL import Image

MISSING = 0xFFFFFFFFFFFFFFFF

NUMERIC_TYPES = {
    "bool": "?", "int8": "i1", "int16": "i2", "int32": "i4", "int64": "i8",
    "uint8": "u1", "uint16": "u2", "uint32": "u4", "uint64": "u8",
    "float16": "f2", "float32": "f4", "float64": "f8",
}
VLEN_TYPES = {"variable_length_bytes", "bytes", "vlen-bytes", "vlen_bytes", "binary"}


class Malformed(Exception):
    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem


# ----------------------------------------------------------------------------------------
# metadata


def load_json(path):
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise Malformed(path, f"cannot read: {e.strerror}")
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise Malformed(path, f"bad JSON: {e}")


def need(cond, path, problem):
    if not cond:
        raise Malformed(path, problem)


def int_list(v, path, what):
    need(isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0
                                     for x in v), path, f"{what} is not a list of non-negative integers")
    return list(v)


def codec_name(c, path):
    need(isinstance(c, dict) and isinstance(c.get("name"), str), path, f"codec is not an object with a name: {c!r}")
    return c["name"]


def codec_conf(c):
    conf = c.get("configuration", {})
    return conf if isinstance(conf, dict) else {}


class ArrayMeta:
    def __init__(self, path, key, m):
        self.path = path
        self.key = key
        need(isinstance(m, dict), path, "not a JSON object")
        need(m.get("zarr_format") == 3, path, f"zarr_format is {m.get('zarr_format')!r}, not 3")
        need(m.get("node_type") == "array", path, f"node_type is {m.get('node_type')!r}, not array")
        self.shape = int_list(m.get("shape"), path, "shape")
        dt = m.get("data_type")
        need(isinstance(dt, str), path, f"data_type {dt!r} is not a string")
        if dt in NUMERIC_TYPES:
            self.vlen = False
            self.dtype = np.dtype(NUMERIC_TYPES[dt])
        elif dt in VLEN_TYPES:
            self.vlen = True
            self.dtype = np.dtype(object)
        else:
            raise Malformed(path, f"unsupported data_type {dt!r}")
        grid = m.get("chunk_grid")
        need(isinstance(grid, dict) and grid.get("name") == "regular", path, "chunk_grid is not regular")
        self.chunk_shape = int_list(codec_conf(grid).get("chunk_shape"), path, "chunk_shape")
        need(len(self.chunk_shape) == len(self.shape), path,
             f"chunk_shape {self.chunk_shape} and shape {self.shape} differ in rank")
        need(all(c > 0 for c in self.chunk_shape), path, "chunk_shape has a zero")
        cke = m.get("chunk_key_encoding", {"name": "default"})
        need(isinstance(cke, dict), path, "chunk_key_encoding is not an object")
        self.cke_name = cke.get("name")
        need(self.cke_name in ("default", "v2"), path, f"unsupported chunk_key_encoding {self.cke_name!r}")
        self.separator = codec_conf(cke).get("separator", "/" if self.cke_name == "default" else ".")
        need(self.separator in ("/", "."), path, f"bad separator {self.separator!r}")
        self.fill = parse_fill(m.get("fill_value"), self, path)
        codecs = m.get("codecs")
        need(isinstance(codecs, list) and codecs, path, "codecs is not a non-empty list")
        self.codecs = codecs
        for c in codecs:
            codec_name(c, path)

    def chunk_file(self, coords):
        if self.cke_name == "default":
            parts = ["c"] + [str(c) for c in coords]
        else:
            parts = [str(c) for c in coords] or ["0"]
        if self.separator == "/":
            return os.path.join(self.path_dir, *parts)
        return os.path.join(self.path_dir, self.separator.join(parts))


def parse_fill(v, meta, path):
    if meta.vlen:
        need(isinstance(v, (str, list)), path, f"fill_value {v!r} is not valid for variable-length bytes")
        return v.encode("utf-8") if isinstance(v, str) else bytes(v)
    k = meta.dtype.kind
    if k == "b":
        need(isinstance(v, bool), path, f"fill_value {v!r} is not a bool")
        return v
    if k in "iu":
        need(isinstance(v, int) and not isinstance(v, bool), path, f"fill_value {v!r} is not an integer")
        info = np.iinfo(meta.dtype)
        need(info.min <= v <= info.max, path, f"fill_value {v} out of range for {meta.dtype}")
        return v
    if isinstance(v, str):
        special = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
        if v in special:
            return special[v]
        if v.startswith("0x"):
            raw = bytes.fromhex(v[2:])
            need(len(raw) == meta.dtype.itemsize, path, f"hex fill_value {v!r} has the wrong size")
            return np.frombuffer(raw, dtype=meta.dtype.newbyteorder(">"))[0].item()
        raise Malformed(path, f"fill_value {v!r} is not a number")
    need(isinstance(v, (int, float)) and not isinstance(v, bool), path, f"fill_value {v!r} is not a number")
    return float(v)


# ----------------------------------------------------------------------------------------
# codecs


def zstd_decode(data, path, what):
    d = zstandard.ZstdDecompressor().decompressobj()
    try:
        out = d.decompress(data)
    except zstandard.ZstdError as e:
        raise Malformed(path, f"{what}: zstd: {e}")
    need(d.eof, path, f"{what}: truncated zstd frame")
    need(not d.unused_data, path, f"{what}: {len(d.unused_data)} bytes after the zstd frame")
    return out


def split_codecs(codecs, path):
    """-> (array->bytes codec, [bytes->bytes codecs])."""
    a2b = None
    b2b = []
    for c in codecs:
        n = codec_name(c, path)
        if n in ("bytes", "vlen-bytes", "vlen-utf8", "sharding_indexed"):
            need(a2b is None, path, "more than one array-to-bytes codec")
            a2b = c
        elif n in ("zstd", "crc32c", "gzip"):
            need(a2b is not None, path, f"codec {n} before the array-to-bytes codec")
            b2b.append(c)
        elif n == "transpose":
            raise Malformed(path, "unsupported codec transpose")
        else:
            raise Malformed(path, f"unknown codec {n!r}")
    need(a2b is not None, path, "no array-to-bytes codec")
    return a2b, b2b


def bytes_to_bytes_decode(data, b2b, path, what):
    for c in reversed(b2b):
        n = c["name"]
        if n == "zstd":
            data = zstd_decode(data, path, what)
        elif n == "crc32c":
            need(len(data) >= 4, path, f"{what}: shorter than its crc32c")
            body, stored = data[:-4], struct.unpack("<I", data[-4:])[0]
            got = crc32c.crc32c(body)
            need(got == stored, path, f"{what}: CRC32C mismatch (stored {stored:#010x}, computed {got:#010x})")
            data = body
        elif n == "gzip":
            import zlib
            try:
                data = zlib.decompress(data, 31)
            except zlib.error as e:
                raise Malformed(path, f"{what}: gzip: {e}")
    return data


def decode_chunk(data, codecs, shape, meta, path, what):
    """Decodes one (inner or whole) chunk to an ndarray of `shape`."""
    a2b, b2b = split_codecs(codecs, path)
    n = a2b["name"]
    if n == "sharding_indexed":
        return decode_shard(data, codec_conf(a2b), shape, meta, path, b2b)
    data = bytes_to_bytes_decode(data, b2b, path, what)
    count = int(np.prod(shape))
    if n == "bytes":
        need(not meta.vlen, path, "bytes codec on a variable-length array")
        endian = codec_conf(a2b).get("endian", "little")
        need(endian in ("little", "big"), path, f"bad endian {endian!r}")
        dt = meta.dtype.newbyteorder("<" if endian == "little" else ">")
        need(len(data) == count * dt.itemsize, path,
             f"{what}: {len(data)} bytes, expected {count * dt.itemsize} (shape {list(shape)})")
        return np.frombuffer(data, dtype=dt).reshape(shape).astype(meta.dtype.newbyteorder("="))
    # vlen-bytes / vlen-utf8
    need(meta.vlen, path, f"{n} codec on a numeric array")
    need(len(data) >= 4, path, f"{what}: vlen chunk shorter than its count")
    (items,) = struct.unpack_from("<I", data, 0)
    need(items == count, path, f"{what}: vlen count {items}, expected {count}")
    pos = 4
    out = np.empty(count, dtype=object)
    for i in range(count):
        need(pos + 4 <= len(data), path, f"{what}: vlen item {i} length past the end")
        (ln,) = struct.unpack_from("<I", data, pos)
        pos += 4
        need(pos + ln <= len(data), path, f"{what}: vlen item {i} ({ln} bytes) past the end")
        out[i] = bytes(data[pos:pos + ln])
        pos += ln
    need(pos == len(data), path, f"{what}: {len(data) - pos} trailing bytes after the vlen items")
    return out.reshape(shape)


def full_of_fill(shape, meta):
    if meta.vlen:
        a = np.empty(shape, dtype=object)
        a.fill(meta.fill)
        return a
    return np.full(shape, meta.fill, dtype=meta.dtype)


def grid_coords(grid):
    """C-order coordinates of an n-d grid."""
    return [tuple(int(x) for x in c) for c in np.ndindex(*grid)] if grid else [()]


def decode_shard(data, conf, shard_shape, meta, path, outer_b2b):
    need(not outer_b2b, path, "codecs after sharding_indexed are not supported")
    inner = int_list(conf.get("chunk_shape"), path, "sharding chunk_shape")
    need(len(inner) == len(shard_shape), path, "sharding chunk_shape rank differs from the shard's")
    need(all(c > 0 and s % c == 0 for s, c in zip(shard_shape, inner)), path,
         f"inner chunk_shape {inner} does not divide the shard shape {list(shard_shape)}")
    inner_codecs = conf.get("codecs")
    need(isinstance(inner_codecs, list) and inner_codecs, path, "sharding codecs missing")
    index_codecs = conf.get("index_codecs")
    need(isinstance(index_codecs, list) and index_codecs, path, "sharding index_codecs missing")
    location = conf.get("index_location", "end")
    need(location in ("end", "start"), path, f"bad index_location {location!r}")
    grid = [s // c for s, c in zip(shard_shape, inner)]
    n_inner = int(np.prod(grid)) if grid else 1

    # the index: n_inner x (u64 offset, u64 nbytes) through index_codecs (bytes [+ crc32c])
    idx_a2b, idx_b2b = split_codecs(index_codecs, path)
    need(idx_a2b["name"] == "bytes", path, "index_codecs must start with bytes")
    for c in idx_b2b:
        need(c["name"] == "crc32c", path, f"unsupported index codec {c['name']!r}")
    endian = codec_conf(idx_a2b).get("endian", "little")
    need(endian in ("little", "big"), path, f"bad index endian {endian!r}")
    index_size = n_inner * 16 + 4 * len(idx_b2b)
    need(len(data) >= index_size, path,
         f"shard is {len(data)} bytes, shorter than its {index_size}-byte index (truncated?)")
    if location == "end":
        raw_index = data[len(data) - index_size:]
    else:
        raw_index = data[:index_size]
    raw_index = bytes_to_bytes_decode(raw_index, idx_b2b, path, "shard index")
    index = np.frombuffer(raw_index, dtype=("<u8" if endian == "little" else ">u8")).reshape(n_inner, 2)

    out = full_of_fill(shard_shape, meta)
    for ci, coords in enumerate(grid_coords(grid)):
        off, nb = int(index[ci, 0]), int(index[ci, 1])
        what = f"inner chunk {list(coords)}"
        if off == MISSING and nb == MISSING:
            continue  # all fill
        need(off != MISSING and nb != MISSING, path, f"{what}: half-missing index entry ({off}, {nb})")
        need(off + nb <= len(data), path,
             f"{what}: offset {off} + {nb} bytes past the end of the {len(data)}-byte shard")
        if location == "end":
            need(off + nb <= len(data) - index_size, path, f"{what}: overlaps the shard index")
        else:
            need(off >= index_size, path, f"{what}: overlaps the shard index")
        chunk = decode_chunk(data[off:off + nb], inner_codecs, inner, meta, path, what)
        sl = tuple(slice(c * s, (c + 1) * s) for c, s in zip(coords, inner))
        out[sl] = chunk
    return out


def read_array(adir, key):
    mpath = os.path.join(adir, "zarr.json")
    meta = ArrayMeta(mpath, key, load_json(mpath))
    meta.path_dir = adir
    grid = [-(-s // c) for s, c in zip(meta.shape, meta.chunk_shape)]
    padded = [g * c for g, c in zip(grid, meta.chunk_shape)]
    out = full_of_fill(padded, meta)
    for coords in grid_coords(grid):
        cpath = meta.chunk_file(coords)
        if not os.path.exists(cpath):
            continue  # a missing chunk (or shard) is all fill
        try:
            with open(cpath, "rb") as f:
                data = f.read()
        except OSError as e:
            raise Malformed(cpath, f"cannot read: {e.strerror}")
        # edge chunks are stored at full chunk size
        chunk = decode_chunk(data, meta.codecs, meta.chunk_shape, meta, cpath, "chunk")
        sl = tuple(slice(c * s, (c + 1) * s) for c, s in zip(coords, meta.chunk_shape))
        out[sl] = chunk
    return meta, out[tuple(slice(0, s) for s in meta.shape)]


# ----------------------------------------------------------------------------------------
# episode


def decode_jpegs(items, path):
    frames, lens = [], []
    for i, b in enumerate(items):
        try:
            im = Image.open(io.BytesIO(b))
            im.load()
        except Exception as e:  # PIL raises many types
            raise Malformed(path, f"frame {i}: not a decodable image ({type(e).__name__}: {e})")
        frames.append(np.asarray(im.convert("RGB"), dtype=np.uint8))
        lens.append(len(b))
    if frames:
        need(all(f.shape == frames[0].shape for f in frames), path, "images differ in size")
        arr = np.stack(frames)
    else:
        arr = np.zeros((0, 0, 0, 3), dtype=np.uint8)
    return arr, np.array(lens, dtype=np.int64)


def read_episode(root):
    gpath = os.path.join(root, "zarr.json")
    need(os.path.isdir(root), root, "not a directory")
    g = load_json(gpath)
    need(isinstance(g, dict), gpath, "not a JSON object")
    need(g.get("zarr_format") == 3, gpath, f"zarr_format is {g.get('zarr_format')!r}, not 3")
    need(g.get("node_type") == "group", gpath, f"node_type is {g.get('node_type')!r}, not group")
    attrs = g.get("attributes", {})
    need(isinstance(attrs, dict), gpath, "attributes is not an object")
    T = attrs.get("total_frames")
    need(isinstance(T, int) and not isinstance(T, bool) and T >= 0, gpath,
         f"attributes.total_frames {T!r} is not a non-negative integer")

    out = {}
    keys = sorted(k for k in os.listdir(root)
                  if os.path.isfile(os.path.join(root, k, "zarr.json")))
    for key in keys:
        adir = os.path.join(root, key)
        mpath = os.path.join(adir, "zarr.json")
        m = load_json(mpath)
        if isinstance(m, dict) and m.get("node_type") == "group":
            continue  # a nested group: not part of the flat EgoVerse layout
        meta, arr = read_array(adir, key)
        if key != "annotations":
            need(arr.ndim >= 1 and arr.shape[0] >= T, mpath,
                 f"shape {list(arr.shape)} has fewer than total_frames={T} rows")
            arr = arr[:T]
        if meta.vlen:
            if key == "annotations":
                try:
                    out[key] = np.array([b.decode("utf-8") for b in arr.reshape(-1)], dtype=str)
                except UnicodeDecodeError:
                    raise Malformed(mpath, "annotations are not UTF-8")
            else:
                need(arr.ndim == 1, mpath, "image array is not 1-D")
                frames, lens = decode_jpegs(arr, mpath)
                out[key] = frames
                out[f"jpeg_len.{key}"] = lens
        else:
            out[key] = np.ascontiguousarray(arr)
    out["attributes_json"] = np.frombuffer(json.dumps(attrs, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    return out


def main(argv):
    if len(argv) != 3:
        print("usage: read_egoverse.py EPISODE.zarr OUT.npz", file=sys.stderr)
        return 2
    root, out_path = argv[1], argv[2]
    current = root
    try:
        arrays = read_episode(root)
        current = out_path
        np.savez(out_path, **arrays)
    except Malformed as e:
        print(f"read_egoverse: {e.path}: {e.problem}", file=sys.stderr)
        return 1
    except Exception as e:  # anything unforeseen is still one line and exit 1
        msg = str(e).replace("\n", " ")
        print(f"read_egoverse: {current}: {type(e).__name__}: {msg}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
