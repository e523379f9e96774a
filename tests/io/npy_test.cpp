#include "egowam/io/npy.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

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

}  // namespace
}  // namespace egowam::io
