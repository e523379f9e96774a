// Verbs of the import area: real data into the episode store and back out (docs/aria.md,
// docs/egoverse.md).
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/importers/aria_import.h"
#include "egowam/importers/egoverse.h"
#include "egowam/importers/lerobot.h"
#include "egowam/importers/robot_import.h"
#include "egowam/importers/tracks_import.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

// Settings come from configs/import/default.yaml (or --config), then dotted overrides.
Config import_config(const std::string& config, const std::vector<std::string>& overrides) {
  Config c = Config::load(config);
  c.apply_overrides(overrides);
  return c;
}

VerbRegistrar import_aria_verb(
    "import-aria", "import a Project Aria recording (MPS outputs + RGB frames) as human episodes",
    [](CLI::App& app) {
      auto o = std::make_shared<importers::AriaImportOptions>();
      auto config = std::make_shared<std::string>("import/default");
      auto overrides = std::make_shared<std::vector<std::string>>();
      app.add_option("--mps", o->mps_dir, "MPS output folder (closed_loop_trajectory.csv, online_calibration.jsonl, "
                                          "hand tracking; also found under slam/ and hand_tracking/)")
          ->required();
      app.add_option("--frames", o->frames, "folder of RGB frames named <device time ns>.png|jpg, or a video")
          ->required();
      app.add_option("--timestamps", o->timestamps, "the video's timestamps file (one t_ns per line)");
      app.add_option("--out", o->out, "new dataset folder for the episodes")->required();
      app.add_flag("--overwrite", o->overwrite, "replace an existing dataset folder");
      app.add_option("--task", o->task, "task label");
      app.add_option("--scene", o->scene, "scene label");
      app.add_option("--config", *config, "preset or YAML with an import.aria section")->capture_default_str();
      app.add_option("--set", *overrides, "dotted overrides, e.g. import.aria.max_hand_gap_s=0.3");
      app.callback([=] {
        importers::AriaImportOptions opts = importers::AriaImportOptions::from_config(import_config(*config, *overrides));
        opts.mps_dir = o->mps_dir;
        opts.frames = o->frames;
        opts.timestamps = o->timestamps;
        opts.out = o->out;
        opts.overwrite = o->overwrite;
        opts.task = o->task;
        opts.scene = o->scene;
        std::cout << importers::import_aria(opts).to_string();
      });
    });

VerbRegistrar import_robot_verb(
    "import-robot", "import a robot teleoperation log (CSV + images) as a robot episode, EE poses by FK",
    [](CLI::App& app) {
      auto o = std::make_shared<importers::RobotImportOptions>();
      auto urdf = std::make_shared<std::string>();
      auto mjcf = std::make_shared<std::string>();
      auto config = std::make_shared<std::string>("import/default");
      auto overrides = std::make_shared<std::vector<std::string>>();
      auto success = std::make_shared<int>(-1);
      app.add_option("--log", o->logs, "log CSVs, one episode each (t_ns, joint columns, gripper_left/right, "
                                        "ego_image, ...)")
          ->required();
      auto* u = app.add_option("--urdf", *urdf, "robot model as URDF");
      auto* m = app.add_option("--mjcf", *mjcf, "robot model as MJCF");
      u->excludes(m);
      app.add_option("--camera-extrinsics", o->cameras, "camera JSON: ego T_world_cam (or T_cam_world) and K")
          ->required();
      app.add_option("--out", o->out, "new dataset folder for the episodes")->required();
      app.add_flag("--overwrite", o->overwrite, "replace an existing dataset folder");
      app.add_option("--task", o->task, "task label");
      app.add_option("--scene", o->scene, "scene label");
      app.add_option("--success", *success, "1 success, 0 failure, -1 unknown")->capture_default_str();
      app.add_option("--config", *config, "preset or YAML with an import.robot section")->capture_default_str();
      app.add_option("--set", *overrides, "dotted overrides, e.g. import.robot.frame=model");
      app.callback([=] {
        if (urdf->empty() && mjcf->empty()) fail_usage("import-robot: give --urdf or --mjcf");
        importers::RobotImportOptions opts = importers::RobotImportOptions::from_config(import_config(*config, *overrides));
        opts.logs = o->logs;
        opts.model = urdf->empty() ? *mjcf : *urdf;
        opts.cameras = o->cameras;
        opts.out = o->out;
        opts.overwrite = o->overwrite;
        opts.task = o->task;
        opts.scene = o->scene;
        opts.success = *success;
        std::cout << importers::import_robot(opts).to_string();
      });
    });

VerbRegistrar import_tracks_verb(
    "import-tracks", "attach 3D point tracks (SpaTrackerV2 npz / Track4World npy) to an episode", [](CLI::App& app) {
      auto o = std::make_shared<importers::TracksImportOptions>();
      auto config = std::make_shared<std::string>("import/default");
      auto overrides = std::make_shared<std::vector<std::string>>();
      app.add_option("--tracker", o->tracker, "spatracker2 | track4world")->required();
      app.add_option("files", o->files, "tracker outputs: one .npz (spatracker2); the .npy files or their folder "
                                        "(track4world)")
          ->required();
      app.add_option("--episode", o->episode, "episode file (.h5) to attach the tracks to")->required();
      app.add_option("--timestamps", o->timestamps, "t_ns per tracker frame (sets import.tracks.align=timestamps)");
      app.add_option("--config", *config, "preset or YAML with an import.tracks section")->capture_default_str();
      app.add_option("--set", *overrides, "dotted overrides, e.g. import.tracks.stride=2");
      app.callback([=] {
        importers::TracksImportOptions opts =
            importers::TracksImportOptions::from_config(import_config(*config, *overrides));
        opts.tracker = o->tracker;
        opts.files = o->files;
        opts.episode = o->episode;
        if (!o->timestamps.empty()) {
          opts.timestamps = o->timestamps;
          opts.align = "timestamps";
        }
        std::cout << importers::import_tracks(opts).to_string();
      });
    });

VerbRegistrar import_egoverse_verb(
    "import-egoverse", "import EgoVerse Zarr episodes (Aria human, Eva robot) as a dataset", [](CLI::App& app) {
      auto o = std::make_shared<importers::EgoverseImportOptions>();
      auto config = std::make_shared<std::string>("import/default");
      auto overrides = std::make_shared<std::vector<std::string>>();
      auto intrinsics = std::make_shared<std::string>();
      auto extrinsics = std::make_shared<std::string>();
      app.add_option("--zarr", o->inputs, "episode folders (<hash>.zarr) or folders holding them")->required();
      app.add_option("--out", o->out, "dataset folder (a rerun skips the episodes already imported)")->required();
      app.add_option("--intrinsics", *intrinsics, "aria | FILE (JSON/YAML fx, fy, cx, cy, width, height); "
                                                   "default: the episode's attributes, else the Aria constant");
      app.add_option("--extrinsics", *extrinsics, "identity | FILE (JSON/YAML T_base_cam_left, T_base_cam_right) "
                                                   "for robot EE poses in the arm-base frames");
      app.add_option("--jobs", o->jobs, "episodes imported at once (0: the core count)")->capture_default_str();
      app.add_flag("--overwrite", o->overwrite, "remove what a previous import wrote to --out first");
      app.add_option("--config", *config, "preset or YAML with an import.egoverse section")->capture_default_str();
      app.add_option("--set", *overrides, "dotted overrides, e.g. import.egoverse.gripper_open=1");
      app.callback([=] {
        importers::EgoverseImportOptions opts =
            importers::EgoverseImportOptions::from_config(import_config(*config, *overrides));
        opts.inputs = o->inputs;
        opts.out = o->out;
        opts.jobs = o->jobs;
        opts.overwrite = o->overwrite;
        if (!intrinsics->empty()) opts.intrinsics = *intrinsics;
        if (!extrinsics->empty()) opts.extrinsics = *extrinsics;
        std::cout << importers::import_egoverse(opts).to_string();
      });
    });

VerbRegistrar export_egoverse_verb(
    "export-egoverse", "write a dataset's episodes as EgoVerse Zarr episodes (the inverse of import-egoverse)",
    [](CLI::App& app) {
      auto o = std::make_shared<importers::EgoverseExportOptions>();
      auto config = std::make_shared<std::string>("import/default");
      auto overrides = std::make_shared<std::vector<std::string>>();
      auto extrinsics = std::make_shared<std::string>();
      app.add_option("dataset", o->dataset, "egowam dataset folder")->required();
      app.add_option("--out", o->out, "new folder for the <episode>.zarr folders")->required();
      app.add_option("--extrinsics", *extrinsics, "identity | FILE: robot EE poses are written in the arm-base frames");
      app.add_option("--jpeg-quality", o->jpeg_quality, "JPEG quality of the frames")->capture_default_str();
      app.add_option("--jobs", o->jobs, "episodes written at once (0: the core count)")->capture_default_str();
      app.add_flag("--overwrite", o->overwrite, "replace an existing --out folder");
      app.add_option("--config", *config, "preset or YAML with an import.egoverse section (hand geometry, grippers)")
          ->capture_default_str();
      app.add_option("--set", *overrides, "dotted overrides, e.g. import.egoverse.gripper_open=1");
      app.callback([=] {
        const importers::EgoverseImportOptions shared =
            importers::EgoverseImportOptions::from_config(import_config(*config, *overrides));
        importers::EgoverseExportOptions opts = *o;
        opts.hands = shared.hands;
        opts.gripper_open = shared.gripper_open;
        opts.gripper_closed = shared.gripper_closed;
        opts.extrinsics = extrinsics->empty() ? shared.extrinsics : *extrinsics;
        std::cout << importers::export_egoverse(opts).to_string();
      });
    });

VerbRegistrar import_lerobot_verb(
    "import-lerobot", "import a LeRobot dataset (v2.0, v2.1 or v3.0: Parquet tables and MP4 videos) as egowam episodes",
    [](CLI::App& app) {
      auto o = std::make_shared<importers::LerobotImportOptions>();
      app.add_option("root", o->root, "LeRobot dataset root (the folder holding meta/info.json)")->required();
      app.add_option("--out", o->out, "new dataset folder")->required();
      app.add_option("--embodiment", o->embodiment, "robot | human | relabel")->capture_default_str();
      app.add_option("--map", o->map,
                     "egowam (the layout of egowam export-lerobot) or a YAML map naming which features hold the "
                     "end-effector poses, grippers, camera pose and cameras (docs/lerobot.md)")
          ->capture_default_str();
      app.add_option("--extrinsics", o->extrinsics, "identity | FILE {T_base_cam_left, T_base_cam_right}: for maps with frame: base")
          ->capture_default_str();
      app.add_option("--compression", o->compression, "deflate level of the episode images")->capture_default_str();
      app.add_flag("--overwrite", o->overwrite, "replace an existing dataset in --out");
      app.callback([=] { std::cout << importers::import_lerobot(*o).to_string("import-lerobot"); });
    });

VerbRegistrar export_lerobot_verb(
    "export-lerobot", "write a dataset's episodes as a LeRobot dataset (v3.0 or v2.1: Parquet tables, MP4 videos, meta/)",
    [](CLI::App& app) {
      auto o = std::make_shared<importers::LerobotExportOptions>();
      app.add_option("dataset", o->dataset, "egowam dataset folder")->required();
      app.add_option("--out", o->out, "new LeRobot dataset root")->required();
      app.add_option("--version", o->version, "v3.0 | v2.1")->capture_default_str()->check(CLI::IsMember({"v3.0", "v2.1"}));
      app.add_option("--codec", o->codec, "video encoder: auto (libx264, else AV1) or an FFmpeg encoder name")
          ->capture_default_str();
      app.add_option("--crf", o->crf, "video quality (lower is better)")->capture_default_str();
      app.add_option("--episodes-per-file", o->episodes_per_file, "v3.0: episodes per Parquet data file and per video")
          ->capture_default_str();
      app.add_option("--images", o->images, "cameras as video (MP4 files) or parquet (PNG bytes in the data tables)")
          ->capture_default_str()
          ->check(CLI::IsMember({"video", "parquet"}));
      app.add_flag("--overwrite", o->overwrite, "replace an existing --out folder");
      app.callback([=] { std::cout << importers::export_lerobot(*o).to_string("export-lerobot"); });
    });

}  // namespace
}  // namespace egowam::cli
