# Recording: the session file, the real-time recorder, crash and fault behaviour, resume, replay
# and the robomimic export.
find_package(SQLite3 REQUIRED)
# The recording tests' helpers (temporary folders, known steps, a session file with frames), for
# the tests of the rooms that read sessions too.
add_library(cubedagger_record_test_support INTERFACE)
target_include_directories(cubedagger_record_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cubedagger_record_test_support INTERFACE cubedagger::record)
cubedagger_add_test(test_session_store
  SOURCES test_session_store.cpp
  LIBS cubedagger::record SQLite::SQLite3
  LABELS record)
cubedagger_add_test(test_json
  SOURCES test_json.cpp
  LIBS cubedagger::record
  LABELS record)
cubedagger_add_test(test_recorder
  SOURCES test_recorder.cpp
  LIBS cubedagger::record
  LABELS record)
cubedagger_add_test(test_record_crash
  SOURCES test_record_crash.cpp
  LIBS cubedagger::record
  LABELS record
  TIMEOUT 180)
cubedagger_add_test(test_record_faults
  SOURCES test_record_faults.cpp
  LIBS cubedagger::record SQLite::SQLite3
  LABELS record
  TIMEOUT 120)
cubedagger_add_test(test_session_checksums
  SOURCES test_session_checksums.cpp
  LIBS cubedagger::record SQLite::SQLite3
  LABELS record)
cubedagger_add_test(test_session_tools
  SOURCES test_session_tools.cpp
  LIBS cubedagger::record SQLite::SQLite3
  LABELS record)

# The robomimic export is read back by scripts/read_robomimic.py with h5py: find a Python that
# has it (Debian's python3-h5py installs into /usr/bin/python3, which may not be first on PATH).
find_package(HDF5 REQUIRED COMPONENTS C)
set(CUBEDAGGER_H5PY_PYTHON "" CACHE FILEPATH "Python interpreter with h5py for the robomimic test")
if(NOT CUBEDAGGER_H5PY_PYTHON)
  find_program(_cd_python_usr NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  find_program(_cd_python_path NAMES python3)
  foreach(candidate ${_cd_python_usr} ${_cd_python_path})
    if(candidate AND NOT CUBEDAGGER_H5PY_PYTHON)
      execute_process(COMMAND ${candidate} -c "import h5py, numpy" RESULT_VARIABLE _cd_rc
                      OUTPUT_QUIET ERROR_QUIET)
      if(_cd_rc EQUAL 0)
        set(CUBEDAGGER_H5PY_PYTHON ${candidate} CACHE FILEPATH
            "Python interpreter with h5py for the robomimic test" FORCE)
      endif()
    endif()
  endforeach()
endif()
if(NOT CUBEDAGGER_H5PY_PYTHON)
  message(WARNING "No python3 with h5py found (install python3-h5py): the robomimic test will "
                  "fail in H5pyReadsTheExportOutsideOurCode")
  set(CUBEDAGGER_H5PY_PYTHON python3)
endif()
get_filename_component(_cd_reader ${CMAKE_CURRENT_SOURCE_DIR}/../../scripts/read_robomimic.py
                       ABSOLUTE)
cubedagger_add_test(test_robomimic
  SOURCES test_robomimic.cpp
  LIBS cubedagger::record ${HDF5_C_LIBRARIES}
  LABELS record
  ENV "CUBEDAGGER_PYTHON=${CUBEDAGGER_H5PY_PYTHON}"
      "CUBEDAGGER_READ_ROBOMIMIC=${_cd_reader}"
      "CUBEDAGGER_HDF5_LOOPING_FILE=${CMAKE_CURRENT_SOURCE_DIR}/../fuzz/corpus/robomimic/hdf5-loops-on-a-damaged-heap.hdf5")
target_include_directories(test_robomimic SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})

# The command-line front-end's session sub-commands (when the CLI is part of this build).
if(TARGET cubedagger)
  cubedagger_add_test(test_session_cli
    SOURCES test_session_cli.cpp
    LIBS cubedagger::record
    LABELS record app
    ENV "CUBEDAGGER_CLI=$<TARGET_FILE:cubedagger>")
  add_dependencies(test_session_cli cubedagger)
endif()

# The programs on a full, read-only and failing disk (EIO through an LD_PRELOAD shim).
add_library(cubedagger_eio_shim MODULE eio_shim.c)
target_link_libraries(cubedagger_eio_shim PRIVATE ${CMAKE_DL_LIBS})
cubedagger_target_defaults(cubedagger_eio_shim)
if(TARGET cubedagger)
  set(_cd_fault_env "CUBEDAGGER_CLI=$<TARGET_FILE:cubedagger>"
      "CUBEDAGGER_EIO_SHIM=$<TARGET_FILE:cubedagger_eio_shim>")
  if(TARGET cubedagger-studio)
    list(APPEND _cd_fault_env "CUBEDAGGER_STUDIO_EXE=$<TARGET_FILE:cubedagger-studio>")
  endif()
  cubedagger_add_test(test_cli_faults
    SOURCES test_cli_faults.cpp
    LIBS cubedagger::record
    LABELS record app
    ENV ${_cd_fault_env}
    TIMEOUT 240)
  add_dependencies(test_cli_faults cubedagger cubedagger_eio_shim)
  if(TARGET cubedagger-studio)
    add_dependencies(test_cli_faults cubedagger-studio)
  endif()
endif()

# Session format 3: camera frames, the replay's seeks, and format-2 files (a fixed copy of the
# previous release's file in data/) that still open and resume.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
cubedagger_add_test(test_session_frames
  SOURCES test_session_frames.cpp
  LIBS cubedagger::record SQLite::SQLite3 opencv_core opencv_imgproc
  LABELS record
  ENV "CUBEDAGGER_FORMAT2_SESSION=${CMAKE_CURRENT_SOURCE_DIR}/data/format2-two-episodes.cdsession")
