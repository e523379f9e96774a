#include "egowam/io/hdf5_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <sstream>

#include <zlib.h>

#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/io/npy.h"

namespace egowam::io::h5 {

std::recursive_mutex& mutex() {
  static std::recursive_mutex m;
  quiet();  // every HDF5 call of the io area comes through here, on whatever thread
  return m;
}

void quiet() {
  // Per thread: a thread-safe libhdf5 keeps an error stack, and its printing switch, for each
  // thread (a loader worker's unreadable chunk printed HDF5's 40-line stack beside our line).
  thread_local bool done = [] {
    H5::Exception::dontPrint();
    return true;
  }();
  (void)done;
}

std::string shape_string(const std::vector<hsize_t>& dims) {
  return format_shape(std::vector<int64_t>(dims.begin(), dims.end()));
}

namespace {
std::string expected_string(const std::vector<int64_t>& dims) {
  std::ostringstream out;
  out << '[';
  for (size_t i = 0; i < dims.size(); ++i) {
    out << (i ? "," : "");
    if (dims[i] < 0) out << '*'; else out << dims[i];
  }
  out << ']';
  return out.str();
}

// One line: HDF5 detail messages may carry newlines.
std::string one_line(std::string text) {
  for (char& c : text) if (c == '\n' || c == '\r') c = ' ';
  return text;
}
}  // namespace

std::string dtype_name(const H5::DataType& type) {
  H5T_class_t cls = type.getClass();
  size_t bytes = type.getSize();
  switch (cls) {
    case H5T_INTEGER: {
      H5::IntType it(type.getId());
      bool is_signed = it.getSign() != H5T_SGN_NONE;
      return std::string(is_signed ? "int" : "uint") + std::to_string(bytes * 8);
    }
    case H5T_FLOAT: return "float" + std::to_string(bytes * 8);
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    case H5T_OPAQUE: return "opaque";
    default: return "class " + std::to_string(static_cast<int>(cls)) + " (" + std::to_string(bytes) + " bytes)";
  }
}

const char* dtype_name(DType dtype) {
  switch (dtype) {
    case DType::kU8: return "uint8";
    case DType::kI32: return "int32";
    case DType::kI64: return "int64";
    case DType::kF32: return "float32";
    case DType::kF64: return "float64";
  }
  return "?";
}

const H5::PredType& file_type(DType dtype) {
  switch (dtype) {
    case DType::kU8: return H5::PredType::STD_U8LE;
    case DType::kI32: return H5::PredType::STD_I32LE;
    case DType::kI64: return H5::PredType::STD_I64LE;
    case DType::kF32: return H5::PredType::IEEE_F32LE;
    case DType::kF64: return H5::PredType::IEEE_F64LE;
  }
  return H5::PredType::STD_U8LE;
}

const H5::PredType& mem_type(DType dtype) {
  switch (dtype) {
    case DType::kU8: return H5::PredType::NATIVE_UINT8;
    case DType::kI32: return H5::PredType::NATIVE_INT32;
    case DType::kI64: return H5::PredType::NATIVE_INT64;
    case DType::kF32: return H5::PredType::NATIVE_FLOAT;
    case DType::kF64: return H5::PredType::NATIVE_DOUBLE;
  }
  return H5::PredType::NATIVE_UINT8;
}

bool exists(const H5::Group& root, const std::string& key) {
  // H5Lexists fails (rather than returning false) when an intermediate group is missing,
  // so check every prefix.
  size_t pos = 0;
  while (true) {
    size_t slash = key.find('/', pos);
    std::string prefix = key.substr(0, slash);
    htri_t found = H5Lexists(root.getId(), prefix.c_str(), H5P_DEFAULT);
    // Negative: the lookup itself failed (damaged metadata), which is not "absent".
    if (found < 0) throw H5::GroupIException("H5Lexists", "cannot look up '" + prefix + "' (damaged metadata)");
    if (found == 0) return false;
    if (slash == std::string::npos) break;
    // The prefix must be a group for the walk to continue.
    if (root.childObjType(prefix) != H5O_TYPE_GROUP) return false;
    pos = slash + 1;
  }
  return true;
}

void ensure_parent_groups(H5::Group& root, const std::string& key) {
  size_t slash = key.find('/');
  while (slash != std::string::npos) {
    std::string prefix = key.substr(0, slash);
    if (H5Lexists(root.getId(), prefix.c_str(), H5P_DEFAULT) <= 0) root.createGroup(prefix);
    slash = key.find('/', slash + 1);
  }
}

void rethrow(const std::string& file, const std::string& what, const H5::Exception& e) {
  std::string detail = one_line(e.getFuncName().empty() ? e.getDetailMsg() : e.getFuncName() + ": " + e.getDetailMsg());
  fail(file, ": ", what, " (HDF5: ", detail, ")");
}

namespace {

// A file that never touches the disk; its buffer grows in steps of the expected size (plus room
// for metadata). Returned by value so the member is built from it, not assigned (H5File's
// implicit copy assignment is deprecated).
H5::H5File core_file(const std::string& path, size_t expected_bytes) {
  static std::atomic<int64_t> counter{0};
  const std::string name = path + ".in-memory-" + std::to_string(counter++);
  H5::FileAccPropList access;
  access.setCore(std::max<size_t>(1 << 20, expected_bytes + (1 << 20)), /*backing_store=*/false);
  return H5::H5File(name, H5F_ACC_TRUNC, H5::FileCreatPropList::DEFAULT, access);
}

}  // namespace

MemoryFile::MemoryFile(const std::string& path, size_t expected_bytes) : file_(core_file(path, expected_bytes)) {}

MemoryFile::~MemoryFile() {
  // In memory a close cannot meet a disk error; it may still report one, ignored here.
  H5E_BEGIN_TRY { H5Fclose(file_.getId()); }
  H5E_END_TRY;
}

void MemoryFile::save(const std::string& path) {
  file_.flush(H5F_SCOPE_GLOBAL);
  const ssize_t size = H5Fget_file_image(file_.getId(), nullptr, 0);
  if (size < 0) throw H5::FileIException("H5Fget_file_image", "cannot take the file image");
  std::vector<uint8_t> image(static_cast<size_t>(size));
  if (H5Fget_file_image(file_.getId(), image.data(), image.size()) != size)
    throw H5::FileIException("H5Fget_file_image", "cannot take the file image");
  write_binary_file_atomic(path, image);
}

void check_readable(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 && errno == ENOENT) fail(path, ": no such file");
  if (fd < 0) fail(path, ": cannot open: ", std::strerror(errno));
  struct stat info {};
  const bool dir = fstat(fd, &info) == 0 && S_ISDIR(info.st_mode);
  ::close(fd);
  if (dir) fail(path, ": is a directory, expected an HDF5 file");
}

std::vector<hsize_t> dims_of(const H5::DataSet& dataset) {
  H5::DataSpace space = dataset.getSpace();
  int rank = space.getSimpleExtentNdims();
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  if (rank > 0) space.getSimpleExtentDims(dims.data());
  return dims;
}

H5::DataSet open_checked(const H5::Group& root, const std::string& file, const std::string& key, DType dtype,
                         const std::vector<int64_t>& expected, std::vector<hsize_t>* dims_out,
                         const char* length_key) {
  if (!exists(root, key)) fail(file, ": missing required key '", key, "'");
  H5::DataSet dataset;
  std::vector<hsize_t> dims;
  std::string stored;
  try {
    if (root.childObjType(key) != H5O_TYPE_DATASET) fail(file, ": key '", key, "' is not a dataset");
    dataset = root.openDataSet(key);
    dims = dims_of(dataset);
    stored = dtype_name(dataset.getDataType());
  } catch (const H5::Exception& e) {
    rethrow(file, "cannot open key '" + key + "' (corrupt or truncated file?)", e);
  }
  if (stored != dtype_name(dtype)) fail(file, ": key '", key, "' has dtype ", stored, ", expected ", dtype_name(dtype));
  auto matches = [&](size_t from) {
    if (dims.size() != expected.size()) return false;
    for (size_t i = from; i < dims.size(); ++i)
      if (expected[i] >= 0 && static_cast<int64_t>(dims[i]) != expected[i]) return false;
    return true;
  };
  if (length_key && !expected.empty() && matches(1) && !matches(0))
    fail(file, ": key '", key, "' has ", dims[0], " frames (shape ", shape_string(dims), "), but ", length_key, " has ",
         expected[0]);
  if (!matches(0)) fail(file, ": key '", key, "' has shape ", shape_string(dims), ", expected ", expected_string(expected));
  if (dims_out) *dims_out = dims;
  return dataset;
}

void write(H5::Group& root, const std::string& key, DType dtype, const std::vector<hsize_t>& dims, const void* data,
           const std::vector<hsize_t>& chunk, int compression, bool shuffle) {
  ensure_parent_groups(root, key);
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
  H5::DSetCreatPropList dcpl;
  if (!chunk.empty()) {
    dcpl.setChunk(static_cast<int>(chunk.size()), chunk.data());
    if (shuffle) dcpl.setShuffle();
    if (compression > 0) dcpl.setDeflate(compression);
  }
  H5::DataSet dataset = root.createDataSet(key, file_type(dtype), space, dcpl);
  size_t count = 1;
  for (hsize_t d : dims) count *= d;
  if (count > 0) dataset.write(data, mem_type(dtype));
}

std::vector<std::vector<uint8_t>> deflate_frames(const void* frames, size_t frame_bytes, size_t count, int level,
                                                 int threads) {
  std::vector<std::vector<uint8_t>> out(count);
  const auto* base = static_cast<const uint8_t*>(frames);
  parallel_for(count, threads, [&](size_t t) {
    uLongf size = compressBound(static_cast<uLong>(frame_bytes));
    std::vector<uint8_t>& chunk = out[t];
    chunk.resize(size);
    if (compress2(chunk.data(), &size, base + t * frame_bytes, static_cast<uLong>(frame_bytes), level) != Z_OK)
      fail("zlib: cannot compress a frame of ", frame_bytes, " bytes at level ", level);
    chunk.resize(size);
  });
  return out;
}

void write_deflated_frames(H5::Group& root, const std::string& key, DType dtype, const std::vector<hsize_t>& dims,
                           int compression, const std::vector<std::vector<uint8_t>>& chunks) {
  ensure_parent_groups(root, key);
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
  std::vector<hsize_t> chunk_dims = dims;
  chunk_dims[0] = 1;
  H5::DSetCreatPropList dcpl;
  dcpl.setChunk(static_cast<int>(chunk_dims.size()), chunk_dims.data());
  dcpl.setDeflate(compression);
  H5::DataSet dataset = root.createDataSet(key, file_type(dtype), space, dcpl);
  if (chunks.size() != dims[0]) fail("write_deflated_frames: ", chunks.size(), " chunks for ", dims[0], " frames");
  std::vector<hsize_t> offset(dims.size(), 0);
  for (size_t t = 0; t < chunks.size(); ++t) {
    offset[0] = t;
    // Filter mask 0: every filter of the pipeline (deflate) was applied to these bytes.
    if (H5Dwrite_chunk(dataset.getId(), H5P_DEFAULT, 0, offset.data(), chunks[t].size(), chunks[t].data()) < 0)
      throw H5::DataSetIException("write_deflated_frames", "H5Dwrite_chunk failed");
  }
}

namespace {
H5::StrType utf8_string_type() {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  return type;
}
}  // namespace

void write_attr(H5::H5Object& object, const std::string& name, const std::string& value) {
  H5::StrType type = utf8_string_type();
  H5::Attribute attr = object.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  attr.write(type, value);
}

void write_attr(H5::H5Object& object, const std::string& name, double value) {
  H5::Attribute attr = object.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR));
  attr.write(H5::PredType::NATIVE_DOUBLE, &value);
}

void write_attr(H5::H5Object& object, const std::string& name, int64_t value) {
  H5::Attribute attr = object.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR));
  attr.write(H5::PredType::NATIVE_INT64, &value);
}

bool has_attr(const H5::H5Object& object, const std::string& name) { return object.attrExists(name); }

std::string read_attr_string(const H5::H5Object& object, const std::string& file, const std::string& name) {
  if (!object.attrExists(name)) fail(file, ": missing required attribute '", name, "'");
  try {
    H5::Attribute attr = object.openAttribute(name);
    H5::DataType type = attr.getDataType();
    if (type.getClass() != H5T_STRING)
      fail(file, ": attribute '", name, "' has type ", dtype_name(type), ", expected string");
    if (attr.getSpace().getSimpleExtentNpoints() != 1) fail(file, ": attribute '", name, "' is not a scalar");
    std::string value;
    attr.read(attr.getStrType(), value);
    // Fixed-length strings may carry trailing NULs.
    while (!value.empty() && value.back() == '\0') value.pop_back();
    return value;
  } catch (const H5::Exception& e) {
    rethrow(file, "cannot read attribute '" + name + "'", e);
  }
}

double read_attr_double(const H5::H5Object& object, const std::string& file, const std::string& name) {
  if (!object.attrExists(name)) fail(file, ": missing required attribute '", name, "'");
  try {
    H5::Attribute attr = object.openAttribute(name);
    H5T_class_t cls = attr.getTypeClass();
    if (cls != H5T_INTEGER && cls != H5T_FLOAT)
      fail(file, ": attribute '", name, "' has type ", dtype_name(attr.getDataType()), ", expected a number");
    if (attr.getSpace().getSimpleExtentNpoints() != 1) fail(file, ": attribute '", name, "' is not a scalar");
    double value = 0;
    attr.read(H5::PredType::NATIVE_DOUBLE, &value);
    return value;
  } catch (const H5::Exception& e) {
    rethrow(file, "cannot read attribute '" + name + "'", e);
  }
}

}  // namespace egowam::io::h5
