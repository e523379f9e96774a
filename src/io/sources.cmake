# Episode store, dataset folders, npy/npz, Zarr v3, Parquet (LeRobot tables), video, and the
# real-data formats (CSV, pose tracks, point tracks, Aria MPS, fisheye, frames). The importers
# and exporters built on them are src/importers/.
egowam_library(egowam_io
  SOURCES src/io/hdf5_util.cpp src/io/episode_store.cpp src/io/dataset.cpp src/io/inspect.cpp src/io/npy.cpp
          src/io/temporaries.cpp
          src/io/npz.cpp src/io/binary_file.cpp src/io/zarr.cpp
          src/io/parquet/thrift.cpp src/io/parquet/encoding.cpp src/io/parquet/reader.cpp src/io/parquet/writer.cpp
          src/io/video.cpp
          src/io/import/csv.cpp src/io/import/pose_track.cpp src/io/import/point_tracks.cpp
          src/io/import/aria_mps.cpp src/io/import/fisheye.cpp src/io/import/frames.cpp
  DEPS egowam_geometry ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES} ${OpenCV_LIBS} ZLIB::ZLIB ${LIBZIP_TARGET} PkgConfig::ZSTD Snappy::snappy PkgConfig::LIBAV
  INCLUDES ${HDF5_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
# safetensors reads and writes torch tensors.
egowam_library(egowam_io_torch TORCH
  SOURCES src/io/safetensors.cpp src/io/state_dict.cpp
  DEPS egowam_io egowam_core_torch)
