# The change viewer in headless chromium against the real server (label integration).
add_test(NAME smnet_viewer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_viewer PROPERTIES LABELS "integration" TIMEOUT 600)
