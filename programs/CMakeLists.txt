add_executable(ndcomp ndcomp.cpp cli_support.cpp check_command.cpp compensate_command.cpp diff_command.cpp
               estimate_command.cpp identify_command.cpp machine_command.cpp report_command.cpp simulate_command.cpp testpiece_command.cpp)
target_compile_definitions(ndcomp PRIVATE NDCOMP_VERSION="${PROJECT_VERSION}")
target_link_libraries(ndcomp PRIVATE ndcomp::parser ndcomp::emitter ndcomp::kinematics ndcomp::testpiece ndcomp::predictor ndcomp::estimator ndcomp::compensator ndcomp::report CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json TBB::tbb ndcomp_warnings)
install(TARGETS ndcomp)
