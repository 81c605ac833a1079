# Session recording: the SQLite session store, the real-time recorder, the camera frames, resume,
# replay (and the replay window's seeks) and the robomimic HDF5 export/import.
find_package(SQLite3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(cubedagger_record STATIC
  src/json.cpp
  src/session_store.cpp
  src/recorder.cpp
  src/session_config.cpp
  src/session_tools.cpp
  src/robomimic.cpp
  src/frame_codec.cpp
  src/session_replay.cpp
)
add_library(cubedagger::record ALIAS cubedagger_record)
target_include_directories(cubedagger_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(cubedagger_record SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(cubedagger_record PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_link_libraries(cubedagger_record
  PUBLIC cubedagger::core Threads::Threads nlohmann_json::nlohmann_json opencv_core
  PRIVATE SQLite::SQLite3 ${HDF5_C_LIBRARIES} opencv_imgproc opencv_imgcodecs)
cubedagger_target_defaults(cubedagger_record)
