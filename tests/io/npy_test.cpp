#include "egowam/io/npy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "egowam/core/error.h"

namespace egowam::io {
namespace {

namespace stdfs = std::filesystem;

std::string temp_dir(const std::string& name) {
  auto dir = stdfs::temp_directory_path() / ("egowam_npy_test_" + name);
  stdfs::remove_all(dir);
  stdfs::create_directories(dir);
  return dir.string();
}

// An .npy image with a hand-written header (v1.0), for malformed-input tests.
std::vector<uint8_t> make_npy(const std::string& dict, const std::vector<uint8_t>& data) {
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  std::string header = dict + "\n";
  out.push_back(header.size() & 0xff);
  out.push_back(header.size() >> 8);
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

// The little-endian integer of `n` bytes at `at`.
uint64_t le(const std::vector<uint8_t>& bytes, size_t at, int n) {
  uint64_t v = 0;
  for (int i = n; i-- > 0;) v = (v << 8) | bytes.at(at + i);
  return v;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "<no error>";
}

// A python3 with numpy, or "" (Debian's is /usr/bin/python3; a pyenv shim may lack it).
std::string python_with(const std::string& module) {
  for (const char* candidate : std::vector<const char*>{std::getenv("EGOWAM_PYTHON"), "/usr/bin/python3", "python3"}) {
    if (!candidate || !*candidate) continue;
    std::string cmd = std::string(candidate) + " -c 'import " + module + "' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return candidate;
  }
  return "";
}

// The (name, compression method) of each member, walking the archive's local headers from
// the start, as an independent reader of what serialize_npz wrote.
std::vector<std::pair<std::string, int>> local_members(const std::vector<uint8_t>& zip) {
  std::vector<std::pair<std::string, int>> members;
  size_t at = 0;
  while (at + 30 <= zip.size() && le(zip, at, 4) == 0x04034b50) {
    const size_t name_len = le(zip, at + 26, 2), extra_len = le(zip, at + 28, 2);
    members.emplace_back(std::string(zip.begin() + at + 30, zip.begin() + at + 30 + name_len),
                         static_cast<int>(le(zip, at + 8, 2)));
    at += 30 + name_len + extra_len + le(zip, at + 18, 4);
  }
  return members;
}

// A stored zip of `members` (name, bytes) written by hand, independent of libzip and NumPy.
std::vector<uint8_t> hand_zip(const std::vector<std::pair<std::string, std::vector<uint8_t>>>& members) {
  auto crc32 = [](const std::vector<uint8_t>& data) {
    uint32_t crc = 0xffffffffu;
    for (uint8_t b : data) {
      crc ^= b;
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
  };
  auto put = [](std::vector<uint8_t>& out, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  std::vector<uint8_t> out, central;
  for (const auto& [name, data] : members) {
    const uint32_t crc = crc32(data);
    const size_t offset = out.size();
    // Local header: signature, version 2.0, flags, stored, time, date, crc, sizes, name, extra.
    for (auto [v, n] : std::vector<std::pair<uint64_t, int>>{{0x04034b50, 4}, {20, 2}, {0, 2}, {0, 2}, {0, 2},
                                                             {0x21, 2}, {crc, 4}, {data.size(), 4},
                                                             {data.size(), 4}, {name.size(), 2}, {0, 2}})
      put(out, v, n);
    out.insert(out.end(), name.begin(), name.end());
    out.insert(out.end(), data.begin(), data.end());
    for (auto [v, n] : std::vector<std::pair<uint64_t, int>>{
             {0x02014b50, 4}, {20, 2}, {20, 2}, {0, 2}, {0, 2}, {0, 2}, {0x21, 2}, {crc, 4}, {data.size(), 4},
             {data.size(), 4}, {name.size(), 2}, {0, 2}, {0, 2}, {0, 2}, {0, 2}, {0, 4}, {offset, 4}})
      put(central, v, n);
    central.insert(central.end(), name.begin(), name.end());
  }
  const size_t cd_offset = out.size();
  out.insert(out.end(), central.begin(), central.end());
  for (auto [v, n] : std::vector<std::pair<uint64_t, int>>{{0x06054b50, 4}, {0, 2}, {0, 2}, {members.size(), 2},
                                                           {members.size(), 2}, {central.size(), 4},
                                                           {cd_offset, 4}, {0, 2}})
    put(out, v, n);
  return out;
}

TEST(Npy, RoundTripsEveryDtypeAndShape) {
  const std::vector<double> values = {0, 1, -2, 3.5, 100, -7, 0.25, 1};
  for (NpyDtype dtype : {NpyDtype::kBool, NpyDtype::kU8, NpyDtype::kI8, NpyDtype::kU16, NpyDtype::kI16,
                         NpyDtype::kU32, NpyDtype::kI32, NpyDtype::kU64, NpyDtype::kI64, NpyDtype::kF16,
                         NpyDtype::kF32, NpyDtype::kF64}) {
    std::vector<double> v = values;
    for (double& x : v) {
      if (dtype == NpyDtype::kBool) x = x != 0;
      else if (dtype == NpyDtype::kU8 || dtype == NpyDtype::kU16 || dtype == NpyDtype::kU32 || dtype == NpyDtype::kU64)
        x = std::abs(std::trunc(x));
      else if (dtype != NpyDtype::kF16 && dtype != NpyDtype::kF32 && dtype != NpyDtype::kF64)
        x = std::trunc(x);
    }
    NpyArray a = NpyArray::from_double(dtype, {2, 4}, v);
    std::vector<uint8_t> bytes = serialize_npy(a);
    // Data starts on a 64-byte boundary, as NumPy writes it.
    EXPECT_EQ((bytes.size() - a.data.size()) % 64, 0u) << npy_descr(dtype);
    NpyArray b = parse_npy(bytes.data(), bytes.size(), "mem.npy");
    EXPECT_EQ(b.dtype, dtype);
    EXPECT_EQ(b.shape, (std::vector<int64_t>{2, 4}));
    EXPECT_EQ(b.to_double(), v) << npy_descr(dtype);
  }
  // 0-d and 1-d shapes, and an empty array.
  for (std::vector<int64_t> shape : {std::vector<int64_t>{}, std::vector<int64_t>{3}, std::vector<int64_t>{0, 5}}) {
    NpyArray a = NpyArray::from_double(NpyDtype::kF64, shape, std::vector<double>(NpyArray{NpyDtype::kF64, shape, {}}.numel(), 4.0));
    std::vector<uint8_t> bytes = serialize_npy(a);
    NpyArray b = parse_npy(bytes.data(), bytes.size(), "mem.npy");
    EXPECT_EQ(b.shape, shape);
    EXPECT_EQ(b.to_double(), a.to_double());
  }
}

TEST(Npy, FortranOrderIsTransposedAndBigEndianIsSwapped) {
  // Column-major 2x3 array [[1,2,3],[4,5,6]] stored as 1,4,2,5,3,6.
  std::vector<float> col = {1, 4, 2, 5, 3, 6};
  std::vector<uint8_t> data(col.size() * 4);
  std::memcpy(data.data(), col.data(), data.size());
  auto bytes = make_npy("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }", data);
  NpyArray a = parse_npy(bytes.data(), bytes.size(), "f.npy");
  EXPECT_EQ(a.to_float(), (std::vector<float>{1, 2, 3, 4, 5, 6}));

  std::vector<uint8_t> be = {0x00, 0x00, 0x01, 0x02, 0xff, 0xff, 0xff, 0xfe};
  bytes = make_npy("{'descr': '>i4', 'fortran_order': False, 'shape': (2,), }", be);
  a = parse_npy(bytes.data(), bytes.size(), "be.npy");
  EXPECT_EQ(a.to_double(), (std::vector<double>{258, -2}));
}

TEST(Npy, MalformedFilesFailWithAClearMessage) {
  std::vector<uint8_t> four(16, 0);
  std::vector<uint8_t> good = make_npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }", four);
  ASSERT_NO_THROW(parse_npy(good.data(), good.size(), "good.npy"));

  std::vector<uint8_t> bad_magic = good;
  bad_magic[1] = 'X';
  EXPECT_NE(error_of([&] { parse_npy(bad_magic.data(), bad_magic.size(), "m.npy"); }).find("bad magic"), std::string::npos);

  std::string msg = error_of([&] { parse_npy(good.data(), good.size() - 3, "t.npy"); });
  EXPECT_NE(msg.find("t.npy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;

  msg = error_of([&] { parse_npy(good.data(), 30, "h.npy"); });
  EXPECT_NE(msg.find("truncated .npy header"), std::string::npos) << msg;

  auto shape_mismatch = make_npy("{'descr': '<f4', 'fortran_order': False, 'shape': (5,), }", four);
  msg = error_of([&] { parse_npy(shape_mismatch.data(), shape_mismatch.size(), "s.npy"); });
  EXPECT_NE(msg.find("need 20"), std::string::npos) << msg;

  auto wrong_dtype = make_npy("{'descr': '<c8', 'fortran_order': False, 'shape': (2,), }", four);
  msg = error_of([&] { parse_npy(wrong_dtype.data(), wrong_dtype.size(), "d.npy"); });
  EXPECT_NE(msg.find("unsupported .npy descr '<c8'"), std::string::npos) << msg;

  auto structured = make_npy("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (4,), }", four);
  msg = error_of([&] { parse_npy(structured.data(), structured.size(), "r.npy"); });
  EXPECT_NE(msg.find("structured"), std::string::npos) << msg;

  auto no_shape = make_npy("{'descr': '<f4', 'fortran_order': False}", four);
  msg = error_of([&] { parse_npy(no_shape.data(), no_shape.size(), "n.npy"); });
  EXPECT_NE(msg.find("lacks 'shape'"), std::string::npos) << msg;

  auto garbage = make_npy("{'descr': '<f4', 'fortran_order': Maybe, 'shape': (4,)}", four);
  msg = error_of([&] { parse_npy(garbage.data(), garbage.size(), "g.npy"); });
  EXPECT_NE(msg.find("malformed .npy header"), std::string::npos) << msg;

  auto huge = make_npy("{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000000000, 100000000000), }", four);
  msg = error_of([&] { parse_npy(huge.data(), huge.size(), "o.npy"); });
  EXPECT_NE(msg.find("overflows"), std::string::npos) << msg;

  EXPECT_NE(error_of([] { read_npy("/nonexistent/x.npy"); }).find("no such file"), std::string::npos);
}

TEST(Npz, StoredAndDeflatedRoundTrip) {
  std::map<std::string, NpyArray> arrays;
  std::vector<float> coords(5 * 7 * 3);
  for (size_t i = 0; i < coords.size(); ++i) coords[i] = 0.01f * static_cast<float>(i) - 0.3f;
  arrays["coords"] = NpyArray::from_float({5, 7, 3}, coords);
  arrays["visibs"] = NpyArray::from_double(NpyDtype::kBool, {5, 7}, std::vector<double>(35, 1.0));
  arrays["intrinsics"] = NpyArray::from_double(NpyDtype::kF64, {3, 3}, {100, 0, 32, 0, 100, 24, 0, 0, 1});
  const std::string dir = temp_dir("npz");
  for (bool compress : {false, true}) {
    const std::string path = dir + (compress ? "/c.npz" : "/s.npz");
    write_npz(path, arrays, compress);
    auto back = read_npz(path);
    ASSERT_EQ(back.size(), 3u);
    EXPECT_EQ(back["coords"].shape, (std::vector<int64_t>{5, 7, 3}));
    EXPECT_EQ(back["coords"].to_float(), coords);
    EXPECT_EQ(back["visibs"].dtype, NpyDtype::kBool);
    EXPECT_EQ(back["intrinsics"].to_double()[2], 32.0);
  }
  EXPECT_LT(stdfs::file_size(dir + "/c.npz"), stdfs::file_size(dir + "/s.npz"));
  // An array named "" is the member ".npy" and reads back as "" (fuzzing found it coming
  // back as ".npy": the suffix was only stripped from names longer than 4 characters).
  std::map<std::string, NpyArray> unnamed{{"", NpyArray::from_float({2}, {1.0f, 2.0f})}};
  const auto image = serialize_npz(unnamed, false);
  auto back = parse_npz(image.data(), image.size(), "unnamed.npz");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back.begin()->first, "");
}

TEST(Npz, CorruptArchivesFailWithAClearMessage) {
  std::map<std::string, NpyArray> arrays;
  arrays["x"] = NpyArray::from_float({64}, std::vector<float>(64, 2.0f));
  for (bool compress : {false, true}) {
    std::vector<uint8_t> bytes = serialize_npz(arrays, compress);
    // Truncation removes the end-of-central-directory record.
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + bytes.size() / 2);
    EXPECT_NE(error_of([&] { parse_npz(cut.data(), cut.size(), "cut.npz"); }).find("cut.npz"), std::string::npos);
    // A flipped byte in the middle of the member's data (after its local header) breaks the
    // CRC (stored) or the deflate stream (deflated).
    const size_t data_start = 30 + le(bytes, 26, 2) + le(bytes, 28, 2);
    std::vector<uint8_t> flipped = bytes;
    flipped[data_start + le(bytes, 18, 4) / 2] ^= 0x5a;
    std::string msg = error_of([&] { parse_npz(flipped.data(), flipped.size(), "flip.npz"); });
    EXPECT_TRUE(msg.find("CRC-32") != std::string::npos || msg.find("deflate") != std::string::npos) << msg;
  }
  // A deflated member declaring 3 GB uncompressed is refused before allocating (found by fuzzing).
  std::vector<uint8_t> bomb = serialize_npz(arrays, true);
  const size_t eocd = bomb.size() - 22;
  const uint32_t cd = bomb[eocd + 16] | (bomb[eocd + 17] << 8) | (bomb[eocd + 18] << 16) | (uint32_t(bomb[eocd + 19]) << 24);
  const uint32_t huge = 3000000000u;
  for (int i = 0; i < 4; ++i) bomb[cd + 24 + i] = static_cast<uint8_t>(huge >> (8 * i));
  std::string bomb_msg = error_of([&] { parse_npz(bomb.data(), bomb.size(), "bomb.npz"); });
  EXPECT_NE(bomb_msg.find("implausible uncompressed size 3000000000"), std::string::npos) << bomb_msg;
  std::vector<uint8_t> not_zip(100, 7);
  EXPECT_NE(error_of([&] { parse_npz(not_zip.data(), not_zip.size(), "z.npz"); }).find("not a zip"), std::string::npos);
}

TEST(Npz, InteroperatesWithNumpy) {
  const std::string python = python_with("numpy");
  if (python.empty()) GTEST_SKIP() << "python3 with numpy not found";
  const std::string dir = temp_dir("numpy");
  // NumPy writes (zip64 extras, both compressions, Fortran order); we read.
  const std::string script = dir + "/w.py";
  std::ofstream(script) << "import numpy as np, sys\n"
                           "d = sys.argv[1]\n"
                           "a = np.arange(24, dtype=np.float32).reshape(2, 3, 4)\n"
                           "np.savez(d + '/s.npz', coords=a, visibs=a > 5)\n"
                           "np.savez_compressed(d + '/c.npz', coords=a, c2w=np.eye(4))\n"
                           "np.save(d + '/f.npy', np.asfortranarray(a.astype('>f8')))\n"
                           "b = np.load(d + '/ours.npz')\n"
                           "assert b['y'].dtype == np.int64 and b['y'].tolist() == [[1, -2], [3, 4]], b['y']\n"
                           "assert np.load(d + '/ours.npy').tolist() == [0.5, 1.5]\n";
  write_npz(dir + "/ours.npz", {{"y", NpyArray::from_double(NpyDtype::kI64, {2, 2}, {1, -2, 3, 4})}}, true);
  write_npy(dir + "/ours.npy", NpyArray::from_double(NpyDtype::kF32, {2}, {0.5, 1.5}));
  ASSERT_EQ(std::system((python + " " + script + " " + dir).c_str()), 0);
  std::vector<float> expected(24);
  for (int i = 0; i < 24; ++i) expected[i] = static_cast<float>(i);
  auto s = read_npz(dir + "/s.npz");
  EXPECT_EQ(s["coords"].to_float(), expected);
  EXPECT_EQ(s["visibs"].dtype, NpyDtype::kBool);
  EXPECT_EQ(s["visibs"].to_double()[5], 0.0);
  EXPECT_EQ(s["visibs"].to_double()[6], 1.0);
  auto c = read_npz(dir + "/c.npz");
  EXPECT_EQ(c["coords"].to_float(), expected);
  EXPECT_EQ(c["c2w"].shape, (std::vector<int64_t>{4, 4}));
  NpyArray f = read_npy(dir + "/f.npy");
  EXPECT_EQ(f.shape, (std::vector<int64_t>{2, 3, 4}));
  EXPECT_EQ(f.to_float(), expected);
}

TEST(Npz, MixedDtypeMembersRoundTripStoredAndDeflated) {
  // One member per dtype, each with its own shape (0-d and empty included) and values.
  const std::vector<NpyDtype> dtypes = {NpyDtype::kBool, NpyDtype::kU8,  NpyDtype::kI8,  NpyDtype::kU16,
                                        NpyDtype::kI16,  NpyDtype::kU32, NpyDtype::kI32, NpyDtype::kU64,
                                        NpyDtype::kI64,  NpyDtype::kF16, NpyDtype::kF32, NpyDtype::kF64};
  std::map<std::string, NpyArray> arrays;
  std::map<std::string, std::vector<double>> expected;
  for (size_t k = 0; k < dtypes.size(); ++k) {
    const NpyDtype dtype = dtypes[k];
    std::vector<int64_t> shape = k == 3 ? std::vector<int64_t>{} : k == 5 ? std::vector<int64_t>{0, 4}
                                                                          : std::vector<int64_t>{2, int64_t(k) + 1};
    const int64_t n = NpyArray{dtype, shape, {}}.numel();
    std::vector<double> v(static_cast<size_t>(n));
    const bool is_signed = dtype == NpyDtype::kI8 || dtype == NpyDtype::kI16 || dtype == NpyDtype::kI32 ||
                           dtype == NpyDtype::kI64;
    const bool is_float = dtype == NpyDtype::kF16 || dtype == NpyDtype::kF32 || dtype == NpyDtype::kF64;
    for (int64_t i = 0; i < n; ++i) {
      if (dtype == NpyDtype::kBool) v[i] = i % 3 == 0;
      else if (is_float) v[i] = 0.25 * static_cast<double>(i) - 1.5;
      else if (is_signed) v[i] = static_cast<double>(i * 7 - 20);
      else v[i] = static_cast<double>(i * 11 + k);
    }
    const std::string key = "m" + std::to_string(k) + "_" + npy_descr(dtype).substr(1);
    arrays[key] = NpyArray::from_double(dtype, shape, v);
    expected[key] = v;
  }
  const std::string dir = temp_dir("mixed");
  for (bool compress : {false, true}) {
    SCOPED_TRACE(compress ? "deflated" : "stored");
    std::vector<uint8_t> bytes = serialize_npz(arrays, compress);
    // NumPy's member names, and the compression asked for on every member.
    std::vector<std::pair<std::string, int>> members = local_members(bytes);
    ASSERT_EQ(members.size(), arrays.size());
    auto key = arrays.begin();
    for (const auto& [name, method] : members) {
      EXPECT_EQ(name, (key++)->first + ".npy");
      EXPECT_EQ(method, compress ? 8 : 0) << name;
    }
    // The same contents give the same bytes (no clock in the archive).
    EXPECT_EQ(serialize_npz(arrays, compress), bytes);
    const std::string path = dir + (compress ? "/c.npz" : "/s.npz");
    write_npz(path, arrays, compress);
    for (const auto& back : {parse_npz(bytes.data(), bytes.size(), "mem.npz"), read_npz(path)}) {
      ASSERT_EQ(back.size(), arrays.size());
      for (const auto& [name, a] : arrays) {
        ASSERT_EQ(back.count(name), 1u) << name;
        const NpyArray& b = back.at(name);
        EXPECT_EQ(b.dtype, a.dtype) << name;
        EXPECT_EQ(b.shape, a.shape) << name;
        EXPECT_EQ(b.data, a.data) << name;
        EXPECT_EQ(b.to_double(), expected[name]) << name;
      }
    }
  }
  // An archive without members reads back empty, as NumPy's np.savez() of nothing.
  std::vector<uint8_t> empty = serialize_npz({}, true);
  EXPECT_TRUE(parse_npz(empty.data(), empty.size(), "empty.npz").empty());
}

TEST(Npz, ReadsWhatDebianNumpyWrites) {
  const std::string python = python_with("numpy");
  if (python.empty()) GTEST_SKIP() << "python3 with numpy not found";
  const std::string dir = temp_dir("numpy_dtypes");
  // NumPy writes both kinds of archive over many dtypes and layouts, and a text file of the
  // exact values (repr of each element as float64, C order) to compare against.
  const std::string script = dir + "/w.py";
  std::ofstream(script) << "import numpy as np, sys\n"
                           "d = sys.argv[1]\n"
                           "a = {\n"
                           "  'i1': np.array([-128, -1, 0, 127], dtype=np.int8),\n"
                           "  'u1': np.arange(6, dtype=np.uint8).reshape(2, 3) * 40,\n"
                           "  'i2': np.array([[-30000, 5], [7, 30000]], dtype=np.int16),\n"
                           "  'u2': np.array([0, 1, 65535], dtype=np.uint16),\n"
                           "  'i4': np.arange(-6, 6, dtype=np.int32).reshape(3, 2, 2),\n"
                           "  'u4': np.array([4000000000, 3], dtype=np.uint32),\n"
                           "  'i8': np.array([-(2 ** 40), 2 ** 50], dtype=np.int64),\n"
                           "  'u8': np.array([2 ** 52, 9], dtype=np.uint64),\n"
                           "  'f2': np.array([0.5, -2.0, 65504.0, 6e-8, np.inf], dtype=np.float16),\n"
                           "  'f4': (np.arange(12, dtype=np.float32) / 3).reshape(4, 3),\n"
                           "  'f8': np.array([1 / 3, -1e-300, 1e300, -0.0]),\n"
                           "  'b1': np.array([[True, False, True]]),\n"
                           "  'big': np.arange(5, dtype='>f8') * 1.25,\n"
                           "  'bigint': np.array([258, -2], dtype='>i4'),\n"
                           "  'fortran': np.asfortranarray(np.arange(6, dtype=np.float32).reshape(2, 3)),\n"
                           "  'scalar': np.float64(2.5),\n"
                           "  'empty': np.zeros((0, 3), dtype=np.float32),\n"
                           "}\n"
                           "np.savez(d + '/s.npz', **a)\n"
                           "np.savez_compressed(d + '/c.npz', **a)\n"
                           "with open(d + '/expected.txt', 'w') as f:\n"
                           "  for k, v in a.items():\n"
                           "    v = np.asarray(v)\n"
                           "    vals = [repr(float(x)) for x in v.astype(np.float64).ravel(order='C')]\n"
                           "    f.write(' '.join([k, v.dtype.newbyteorder('<').str, str(v.ndim)] +\n"
                           "            [str(n) for n in v.shape] + [str(len(vals))] + vals) + '\\n')\n";
  ASSERT_EQ(std::system((python + " " + script + " " + dir).c_str()), 0);
  struct Expected {
    std::string descr;
    std::vector<int64_t> shape;
    std::vector<double> values;
  };
  std::map<std::string, Expected> expected;
  std::ifstream text(dir + "/expected.txt");
  std::string line;
  while (std::getline(text, line)) {
    std::istringstream in(line);
    std::string key, token;
    Expected e;
    size_t ndim = 0, count = 0;
    in >> key >> e.descr >> ndim;
    e.shape.resize(ndim);
    for (int64_t& d : e.shape) in >> d;
    in >> count;
    for (size_t i = 0; i < count && in >> token; ++i) e.values.push_back(std::strtod(token.c_str(), nullptr));
    ASSERT_EQ(e.values.size(), count) << line;
    expected[key] = e;
  }
  ASSERT_EQ(expected.size(), 17u);
  for (const std::string name : {"s.npz", "c.npz"}) {
    SCOPED_TRACE(name);
    auto arrays = read_npz(dir + "/" + name);
    ASSERT_EQ(arrays.size(), expected.size());
    for (const auto& [key, e] : expected) {
      ASSERT_EQ(arrays.count(key), 1u) << key;
      const NpyArray& a = arrays.at(key);
      EXPECT_EQ(npy_descr(a.dtype), e.descr) << key;
      EXPECT_EQ(a.shape, e.shape) << key;
      std::vector<double> got = a.to_double();
      ASSERT_EQ(got.size(), e.values.size()) << key;
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i], e.values[i]) << key << "[" << i << "]";
        EXPECT_EQ(std::signbit(got[i]), std::signbit(e.values[i])) << key << "[" << i << "]";
      }
    }
  }
}

TEST(Npz, TruncatedArchivesFailNamingTheFile) {
  std::map<std::string, NpyArray> arrays;
  arrays["a"] = NpyArray::from_double(NpyDtype::kI32, {4, 4}, std::vector<double>(16, -3.0));
  arrays["b"] = NpyArray::from_float({10}, std::vector<float>(10, 0.5f));
  for (bool compress : {false, true}) {
    const std::vector<uint8_t> bytes = serialize_npz(arrays, compress);
    ASSERT_EQ(parse_npz(bytes.data(), bytes.size(), "whole.npz").size(), 2u);
    // Every proper prefix of the archive.
    for (size_t n = 0; n < bytes.size(); ++n) {
      std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + n);
      const std::string msg = error_of([&] { parse_npz(cut.data(), cut.size(), "cut.npz"); });
      ASSERT_EQ(msg.rfind("cut.npz", 0), 0u) << compress << " " << n << " of " << bytes.size() << ": " << msg;
    }
    // Bytes lost from the first member's data, the directory and end record intact.
    std::vector<uint8_t> holed = bytes;
    holed.erase(holed.begin() + 40, holed.begin() + 60);
    std::string msg = error_of([&] { parse_npz(holed.data(), holed.size(), "holed.npz"); });
    EXPECT_EQ(msg.rfind("holed.npz", 0), 0u) << msg;
    // And from a file.
    const std::string path = temp_dir("truncated") + "/t.npz";
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size() / 2);
    msg = error_of([&] { read_npz(path); });
    EXPECT_EQ(msg.rfind(path, 0), 0u) << msg;
  }
}

TEST(Npz, MemberThatIsNotNpyFailsNamingFileAndMember) {
  const std::vector<uint8_t> good = serialize_npy(NpyArray::from_float({3}, {1, 2, 3}));
  const std::string text = "this is not an .npy image";
  // The hand-written archive itself is readable.
  std::vector<uint8_t> ok = hand_zip({{"good.npy", good}, {"also.npy", good}});
  auto arrays = parse_npz(ok.data(), ok.size(), "ok.npz");
  ASSERT_EQ(arrays.size(), 2u);
  EXPECT_EQ(arrays["also"].to_float(), (std::vector<float>{1, 2, 3}));

  std::vector<uint8_t> bad = hand_zip({{"good.npy", good}, {"bad.npy", std::vector<uint8_t>(text.begin(), text.end())}});
  std::string msg = error_of([&] { parse_npz(bad.data(), bad.size(), "bad.npz"); });
  EXPECT_NE(msg.find("bad.npz:bad.npy: not an .npy file"), std::string::npos) << msg;

  std::vector<uint8_t> short_npy(good.begin(), good.end() - 4);
  std::vector<uint8_t> cut = hand_zip({{"short.npy", short_npy}});
  msg = error_of([&] { parse_npz(cut.data(), cut.size(), "cut.npz"); });
  EXPECT_NE(msg.find("cut.npz:short.npy: .npy data is 8 bytes"), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;

  // Through a file, the message names the path.
  const std::string path = temp_dir("not_npy") + "/x.npz";
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bad.data()), bad.size());
  msg = error_of([&] { read_npz(path); });
  EXPECT_NE(msg.find(path + ":bad.npy: not an .npy file"), std::string::npos) << msg;
}

}  // namespace
}  // namespace egowam::io
