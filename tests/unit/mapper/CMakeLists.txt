splatcast_add_test(NAME mapper_test
  SOURCES regressor_test.cpp frame_mapper_test.cpp flame_fit_test.cpp metrics_test.cpp
  DEPS splatcast::mapper splatcast::flame splatcast::formats)
# The CI-sized experiment (scripts/experiments_ci.sh, about 20 s): reruns the whole pipeline on
# 3 small subjects and checks every number it prints against the "CI-sized configuration"
# section of docs/results.md, which scripts/experiments.sh writes.
find_program(SPLATCAST_PYTHON3 python3)
if(SPLATCAST_PYTHON3)
  add_test(NAME MapperExperiments.CiTablesMatchResultsMd
    COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/experiments_ci.sh check
            ${PROJECT_SOURCE_DIR}/docs/results.md ${CMAKE_CURRENT_BINARY_DIR}/experiments_ci)
  set_tests_properties(MapperExperiments.CiTablesMatchResultsMd PROPERTIES
    ENVIRONMENT "SPLATCAST_BIN=$<TARGET_FILE:splatcast>"
    LABELS integration
    TIMEOUT 300)
endif()
