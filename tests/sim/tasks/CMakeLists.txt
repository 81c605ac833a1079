cubedagger_add_test(test_sim_tasks
  SOURCES test_sim_tasks.cpp
  LIBS cubedagger::sim
  LABELS sim
  TIMEOUT 120)
cubedagger_add_test(test_sim_errors
  SOURCES test_sim_errors.cpp
  LIBS cubedagger::sim
  LABELS sim
  TIMEOUT 60)
cubedagger_add_test(test_disturbance
  SOURCES test_disturbance.cpp
  LIBS cubedagger::sim
  LABELS sim
  TIMEOUT 60)
cubedagger_add_test(test_ars
  SOURCES test_ars.cpp
  LIBS cubedagger::sim
  LABELS sim
  TIMEOUT 60)
