# The container's entrypoint and health check outside Docker (no Docker engine runs here), with the
# shipped models.
add_test(NAME smnet_deploy_entrypoint COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/entrypoint_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_deploy_entrypoint PROPERTIES LABELS "integration" TIMEOUT 300)

# The Dockerfile's runtime stage as a root file system from the Debian archive (mmdebstrap), with the
# runtime packages derived from the binaries: a library missing from it fails here (label container).
add_test(NAME smnet_deploy_container COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/container_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_deploy_container PROPERTIES LABELS "container" TIMEOUT 900 SKIP_RETURN_CODE 77)

# The README's demo end to end (scripts/demo.sh): it fails when fewer of its report's object states agree
# with the episode's ground truth than the floor below it (measured: 22 of 39, 0.56, for seed 7 of the homes preset; README.md).
add_test(NAME smnet_demo COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/demo.sh ${CMAKE_BINARY_DIR}/demo
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_demo PROPERTIES LABELS "integration" TIMEOUT 900
                     ENVIRONMENT "SMNET_BIN=${CMAKE_BINARY_DIR}/bin;DEMO_MIN_AGREEMENT=0.45")

# A split scored the way a user sees it (scripts/score_end_to_end.sh): two fresh homes episodes through
# smnet-server and the smnet client; measured 27 of 54 objects right (0.50) for seed 4261, floor 0.40.
add_test(NAME smnet_score_end_to_end COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/score_end_to_end_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_score_end_to_end PROPERTIES LABELS "integration" TIMEOUT 600 ENVIRONMENT "MIN_AGREEMENT=0.40")

# The Debian packages of cmake/smnet_package.cmake: made by cpack, installed by dpkg into a root file system
# that holds only their dependencies from the archive, and used there: the server as its systemd unit runs
# it, the example built against the installed SDK (label container, as root).
add_test(NAME smnet_deploy_packages COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/packages_test.sh ${CMAKE_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_deploy_packages PROPERTIES LABELS "container" TIMEOUT 1500 SKIP_RETURN_CODE 77)

# DDS Security with the PKI of deploy/make_pki.sh: the probes of issue 22 (per-environment permissions,
# private replies, strangers, expired and revoked clients, an impostor server, a bit flipped on the wire,
# which the shim below flips).
add_library(smnet_flip_bit_preload MODULE flip_bit_preload.c)
target_link_libraries(smnet_flip_bit_preload PRIVATE ${CMAKE_DL_LIBS})
add_test(NAME smnet_deploy_security
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/security_test.sh ${CMAKE_BINARY_DIR}/bin
                 $<TARGET_FILE:smnet_flip_bit_preload>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_deploy_security PROPERTIES LABELS "integration" TIMEOUT 300)
