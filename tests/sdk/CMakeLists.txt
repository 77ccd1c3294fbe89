# The client SDK built alone, installed, and used by examples/ against the real server (label sdk).
add_test(NAME smnet_client_sdk COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/client_sdk_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_client_sdk PROPERTIES LABELS "sdk" TIMEOUT 1200)
