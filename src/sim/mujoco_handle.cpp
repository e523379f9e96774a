#include "egowam/sim/mujoco_handle.h"

#include <cstring>
#include <mutex>

#include "egowam/core/error.h"
#include "egowam/core/log.h"

namespace egowam::sim {

namespace {
// MuJoCo's warnings as our log's lines. Its default printed them to stdout and appended them
// to MUJOCO_LOG.TXT in whatever folder the process ran in.
void log_mujoco_warning(const char* message) { log_warn("mujoco: ", message); }
}  // namespace

ModelPtr load_model_from_xml(const std::string& xml, const std::string& label) {
  // One compile at a time: MuJoCo 2.2 does not document mj_loadXML as thread-safe.
  static std::mutex compile_mutex;
  std::lock_guard<std::mutex> lock(compile_mutex);
  static std::once_flag route_warnings;  // every model comes through here, before its first step
  std::call_once(route_warnings, [] { mju_user_warning = log_mujoco_warning; });
  // mjVFS holds fixed-size name tables (megabytes): keep it on the heap.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string name = "scene.xml";
  check(mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(xml.size())) == 0,
        "sim: cannot allocate in-memory MJCF for ", label);
  int index = mj_findFileVFS(vfs.get(), name.c_str());
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* model = mj_loadXML(name.c_str(), vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!model) fail("sim: MJCF ", label, " does not compile: ", error);
  return ModelPtr(model);
}

DataPtr make_data(const mjModel* model) {
  mjData* data = mj_makeData(model);
  check(data != nullptr, "sim: mj_makeData failed");
  return DataPtr(data);
}

int require_id(const mjModel* model, mjtObj type, const std::string& name) {
  int id = mj_name2id(model, type, name.c_str());
  check(id >= 0, "sim: model has no ", mju_type2Str(type), " named '", name, "'");
  return id;
}

}  // namespace egowam::sim
