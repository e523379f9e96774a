# Episode store, dataset folders, npy/npz, Zarr v3, and the real-data importers and exporters
# (Aria MPS, robot logs, tracker outputs, EgoVerse Zarr episodes), Parquet (LeRobot tables).
egowam_library(egowam_io
  SOURCES src/io/hdf5_util.cpp src/io/episode_store.cpp src/io/dataset.cpp src/io/inspect.cpp src/io/npy.cpp
          src/io/temporaries.cpp
          src/io/npz.cpp src/io/binary_file.cpp src/io/zarr.cpp
          src/io/parquet/thrift.cpp src/io/parquet/encoding.cpp src/io/parquet/reader.cpp src/io/parquet/writer.cpp
          src/io/video.cpp
          src/io/import/csv.cpp src/io/import/pose_track.cpp src/io/import/point_tracks.cpp
          src/io/import/aria_mps.cpp src/io/import/fisheye.cpp src/io/import/frames.cpp
          src/io/import/hand_resample.cpp src/io/import/episode_batch.cpp src/io/import/aria_import.cpp
          src/io/import/robot_import.cpp src/io/import/tracks_import.cpp
          src/io/import/egoverse_import.cpp src/io/import/egoverse_export.cpp
          src/io/import/lerobot_import.cpp src/io/import/lerobot_export.cpp
  DEPS egowam_geometry ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES} ${OpenCV_LIBS} ZLIB::ZLIB ${LIBZIP_TARGET} PkgConfig::ZSTD Snappy::snappy PkgConfig::LIBAV
       mujoco::mujoco  # import-robot and import-lerobot forward kinematics
  INCLUDES ${HDF5_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
# safetensors reads and writes torch tensors.
egowam_library(egowam_io_torch TORCH
  SOURCES src/io/safetensors.cpp src/io/state_dict.cpp
  DEPS egowam_io egowam_core_torch)
