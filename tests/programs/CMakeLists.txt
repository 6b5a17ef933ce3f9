ndcomp_test(programs_test ACCEPTANCE SOURCES cli_test.cpp readme_examples_test.cpp LIBS ndcomp::parser ndcomp::kinematics fmt::fmt nlohmann_json::nlohmann_json)
add_dependencies(programs_test ndcomp)
add_test(NAME ndcomp_version COMMAND ndcomp --version)
set_tests_properties(ndcomp_version PROPERTIES PASS_REGULAR_EXPRESSION "^ndcomp [0-9]+\\.[0-9]+")
