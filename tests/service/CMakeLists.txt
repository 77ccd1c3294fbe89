smnet_add_test(smnet_service_test
  SOURCES object_history_test.cc service_parts_test.cc service_test.cc viewer_points_test.cc
  LINKS smnet_service smnet_testing)

# The metrics and the HTTP endpoint, with cpp-httplib's client, and the DDS outbox; apart from
# smnet_service_test so that the TSan suite does not run the uninstrumented cpp-httplib and Cyclone DDS.
smnet_add_test(smnet_service_http_test
  SOURCES dds_front_end_test.cc metrics_test.cc
  LINKS smnet_service smnet_proto smnet_testing PkgConfig::HTTPLIB)

# smnet-server as its own process with the shipped models, driven over loopback DDS. Its episode (small,
# procedural) agreed with the ground truth on 14 of 40 objects (0.35) with models/detector-homes-2026.pt and
# its matchers (15 after its first stage, 19 with the procedural detector's); the floor is two objects below.
smnet_add_test(smnet_server_process_test
  SOURCES server_process_test.cc
  LINKS smnet_proto smnet_client smnet_match_tools smnet_sim smnet_testing PkgConfig::HTTPLIB
  LABELS integration)
target_compile_definitions(smnet_server_process_test PRIVATE SMNET_SERVER_BINARY="$<TARGET_FILE:smnet-server>"
                           SERVER_MIN_STATE_AGREEMENT=0.30)
add_dependencies(smnet_server_process_test smnet-server)

# smnet-server on a data directory that fills up (ENOSPC) and turns read-only under it (a tmpfs; as root).
add_test(NAME smnet_storage_faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/storage_faults_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_storage_faults PROPERTIES LABELS "integration" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The kill -9 soak, short: 10 kills of smnet-server while two environments upload (scripts/kill_soak.sh,
# 100 kills by default), every report equal to a run without kills.
add_test(NAME smnet_kill_soak_short COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/kill_soak.sh 10 2 ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_kill_soak_short PROPERTIES LABELS "integration" TIMEOUT 900)
