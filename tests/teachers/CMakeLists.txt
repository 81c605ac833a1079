# Tests of the simulated teachers: the simulated human and operator, and the simulated person.
cubedagger_add_test(test_simulated_human SOURCES test_simulated_human.cpp
  LIBS cubedagger::teachers LABELS devices teachers TIMEOUT 60)

if(TARGET cubedagger::scoop)
  # The simulated person (docs/person.md).
  cubedagger_add_test(scoop_person_tests
    SOURCES test_scoop_person.cpp
    LIBS cubedagger::teachers
    LABELS teachers scoop
    TIMEOUT 300)
endif()
