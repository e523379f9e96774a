#include "egowam/targets/cache.h"

#include <H5Cpp.h>

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/hdf5_util.h"

namespace egowam::targets {

std::string cache_path(const std::string& dataset_dir, const std::string& kind, const std::string& episode_file) {
  const std::string stem = std::filesystem::path(episode_file).stem().string();
  return fs::join(fs::join(fs::join(dataset_dir, "targets"), kind), stem + ".h5");
}

void write_target_cache(const std::string& path, const EpisodeTargets& targets, const std::string& version) {
  io::h5::guarded(path, "cannot write target cache", [&] {
    // Built in memory and written in one go: a full disk is one error from save().
    size_t raw_bytes = (targets.t.size() + targets.t_future.size()) * 8;
    for (const auto& [name, array] : targets.arrays) raw_bytes += array.values.size() * 4;
    io::h5::MemoryFile memory(path, raw_bytes);
    H5::H5File& file = memory.file();
    io::h5::write_attr(file, "version", version);
    io::h5::write_attr(file, "kind", targets.kind);
    for (const auto& [name, value] : targets.attributes) io::h5::write_attr(file, name, value);
    auto write_i64 = [&](const std::string& name, const std::vector<int64_t>& v) {
      hsize_t dims[1] = {v.size()};
      H5::DataSet ds = file.createDataSet(name, H5::PredType::STD_I64LE, H5::DataSpace(1, dims));
      if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_INT64);
    };
    write_i64("t", targets.t);
    write_i64("t_future", targets.t_future);
    for (const auto& [name, array] : targets.arrays) {
      std::vector<hsize_t> dims(array.shape.begin(), array.shape.end());
      int64_t n = 1;
      for (int64_t d : array.shape) n *= d;
      check(static_cast<int64_t>(array.values.size()) == n, path, ": target '", name, "' has ", array.values.size(),
            " values for its shape");
      H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
      if (name == "mask") {
        std::vector<uint8_t> bytes(array.values.begin(), array.values.end());
        H5::DataSet ds = file.createDataSet(name, H5::PredType::STD_U8LE, space);
        if (n) ds.write(bytes.data(), H5::PredType::NATIVE_UINT8);
      } else {
        H5::DSetCreatPropList props;
        if (n > 0 && !dims.empty()) {
          std::vector<hsize_t> chunk = dims;
          chunk[0] = 1;  // one timestep per chunk
          props.setChunk(static_cast<int>(chunk.size()), chunk.data());
          props.setDeflate(1);
        }
        H5::DataSet ds = file.createDataSet(name, H5::PredType::IEEE_F32LE, space, props);
        if (n) ds.write(array.values.data(), H5::PredType::NATIVE_FLOAT);
      }
    }
    memory.save(path);
  });
}

std::string read_cache_version(const std::string& path) {
  if (!fs::exists(path)) return "";
  try {
    return io::h5::guarded(path, "cannot read target cache", [&] {
      H5::H5File file(path, H5F_ACC_RDONLY);
      return io::h5::read_attr_string(file, path, "version");
    });
  } catch (const Error&) {
    return "";
  }
}

EpisodeTargets read_target_cache(const std::string& path) {
  if (!fs::exists(path)) fail(path, ": no such target cache (run `egowam prepare --targets ...`)");
  io::h5::check_readable(path);
  return io::h5::guarded(path, "cannot read target cache", [&] {
    H5::H5File file(path, H5F_ACC_RDONLY);
    EpisodeTargets out;
    out.kind = io::h5::read_attr_string(file, path, "kind");
    out.attributes["version"] = io::h5::read_attr_string(file, path, "version");
    if (file.attrExists("grid")) out.attributes["grid"] = io::h5::read_attr_string(file, path, "grid");
    auto read_i64 = [&](const std::string& name) {
      if (!file.nameExists(name)) fail(path, ": target cache lacks '", name, "'");
      H5::DataSet ds = file.openDataSet(name);
      std::vector<int64_t> v(static_cast<size_t>(ds.getSpace().getSimpleExtentNpoints()));
      if (!v.empty()) ds.read(v.data(), H5::PredType::NATIVE_INT64);
      return v;
    };
    out.t = read_i64("t");
    out.t_future = read_i64("t_future");
    // Every other dataset is one of the kind's arrays (flow3d: query_uv, xyz_cam, flow, mask;
    // dino: features; pixel: latents).
    for (hsize_t i = 0; i < file.getNumObjs(); ++i) {
      const std::string name = file.getObjnameByIdx(i);
      if (name == "t" || name == "t_future" || file.childObjType(name) != H5O_TYPE_DATASET) continue;
      H5::DataSet ds = file.openDataSet(name);
      H5::DataSpace space = ds.getSpace();
      std::vector<hsize_t> dims(static_cast<size_t>(space.getSimpleExtentNdims()));
      space.getSimpleExtentDims(dims.data());
      TargetArray a;
      a.shape.assign(dims.begin(), dims.end());
      a.values.resize(static_cast<size_t>(space.getSimpleExtentNpoints()));
      if (!a.values.empty()) ds.read(a.values.data(), H5::PredType::NATIVE_FLOAT);
      out.arrays[name] = std::move(a);
    }
    return out;
  });
}

}  // namespace egowam::targets
