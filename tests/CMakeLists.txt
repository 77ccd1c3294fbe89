add_subdirectory(testing)
add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(sim)
add_subdirectory(torch_io)
add_subdirectory(detect)
add_subdirectory(match)
add_subdirectory(service)
add_subdirectory(client)
add_subdirectory(deploy)
add_subdirectory(sdk)
add_subdirectory(viewer)

# The libFuzzer targets of fuzz/ for a short fixed count each from their committed seed corpus
# (scripts/fuzz.sh builds them with clang, ASan and UBSan in build-fuzz/); its default is 10^6 runs.
add_test(NAME smnet_fuzz_short COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh 20000
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_fuzz_short PROPERTIES LABELS "fuzz" TIMEOUT 2400)

# The suites under sanitizers in their own gcc builds (scripts/sanitize.sh): the unit suite under ASan and
# UBSan in build-asan/, the service and client suites under TSan in build-tsan/. Any sanitizer report fails
# its test and so this one.
add_test(NAME smnet_sanitize_address COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh address
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_sanitize_address PROPERTIES LABELS "sanitize" TIMEOUT 4800)
add_test(NAME smnet_sanitize_thread COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh thread
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_sanitize_thread PROPERTIES LABELS "sanitize" TIMEOUT 3600)
