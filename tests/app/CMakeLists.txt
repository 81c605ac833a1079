# Tests of the command-line front-end: end-to-end runs on the small pendulum task, error paths,
# sweep resumability and the report's files.
if(NOT TARGET cubedagger_study)
  return()
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)

cubedagger_add_test(test_cli_args
  SOURCES test_cli_args.cpp
  LIBS cubedagger_cli_commands
  LABELS app)

cubedagger_add_test(test_cli_claims
  SOURCES test_cli_claims.cpp
  LIBS cubedagger::study
  LABELS app)

cubedagger_add_test(test_cli_run
  SOURCES test_cli_run.cpp
  LIBS cubedagger_cli_commands
  LABELS app
  ENV CUBEDAGGER_RESOURCE_DIR=${CUBEDAGGER_SOURCE_RESOURCE_DIR}
  TIMEOUT 300)

cubedagger_add_test(test_cli_sweep
  SOURCES test_cli_sweep.cpp
  LIBS cubedagger_cli_commands opencv_core opencv_imgcodecs
  LABELS app
  ENV CUBEDAGGER_RESOURCE_DIR=${CUBEDAGGER_SOURCE_RESOURCE_DIR}
  TIMEOUT 300)
target_compile_definitions(test_cli_sweep PRIVATE CUBEDAGGER_CLI_EXE="$<TARGET_FILE:cubedagger>")
target_include_directories(test_cli_sweep SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
add_dependencies(test_cli_sweep cubedagger)

cubedagger_add_test(test_cli_plot
  SOURCES test_cli_plot.cpp
  LIBS cubedagger::study opencv_core opencv_imgcodecs
  LABELS app)
target_include_directories(test_cli_plot SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

cubedagger_add_test(test_run_record
  SOURCES test_run_record.cpp
  LIBS cubedagger::study cubedagger::record
  LABELS app
  ENV CUBEDAGGER_RESOURCE_DIR=${CUBEDAGGER_SOURCE_RESOURCE_DIR}
  TIMEOUT 300)
target_compile_definitions(test_run_record PRIVATE CUBEDAGGER_CLI_EXE="$<TARGET_FILE:cubedagger>")
add_dependencies(test_run_record cubedagger)

# scripts/confirmatory-scoop.sh at toy sizes: the pre-registered run's cells, resumable.
if(TARGET cubedagger-scoop-person)
  cubedagger_add_test(test_confirmatory_scoop
    SOURCES test_confirmatory_scoop.cpp
    LABELS app scoop
    ENV CUBEDAGGER_RESOURCE_DIR=${CUBEDAGGER_SOURCE_RESOURCE_DIR}
    TIMEOUT 600)
  target_compile_definitions(test_confirmatory_scoop PRIVATE
    CUBEDAGGER_CLI_EXE="$<TARGET_FILE:cubedagger>"
    CUBEDAGGER_PERSON_EXE="$<TARGET_FILE:cubedagger-scoop-person>")
  add_dependencies(test_confirmatory_scoop cubedagger cubedagger-scoop-person)
endif()

# cubedagger-scoop-probe's bad input.
if(TARGET cubedagger-scoop-probe)
  cubedagger_add_test(test_scoop_probe
    SOURCES test_scoop_probe.cpp
    LABELS app scoop)
  target_compile_definitions(test_scoop_probe PRIVATE
    CUBEDAGGER_PROBE_EXE="$<TARGET_FILE:cubedagger-scoop-probe>")
  add_dependencies(test_scoop_probe cubedagger-scoop-probe)
endif()

cubedagger_add_test(test_study_stats
  SOURCES test_study_stats.cpp
  LIBS cubedagger::study
  LABELS app)

cubedagger_add_test(test_job_runner
  SOURCES test_job_runner.cpp
  LIBS cubedagger::study
  LABELS app)

# A short, seeded run of the real-robot protocol (cubedagger scoop-study) and the blind rung.
if(TARGET cubedagger_scoop_study)
  cubedagger_add_test(scoop_study_tests
    SOURCES test_scoop_study.cpp
    LIBS cubedagger::scoop_study
    LABELS app scoop
    TIMEOUT 300)
endif()
