# libFuzzer targets (SMNET_FUZZ=ON, clang): each reads one kind of outside input through the same code the
# product runs; every library of the build is instrumented for coverage, ASan and UBSan. Run them with
# scripts/fuzz.sh, which starts from the committed seed corpus in fuzz/corpus/<target>/ (make_seeds).
function(smnet_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LINKS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_LINKS})
  target_compile_options(${name} PRIVATE ${SMNET_WARNING_FLAGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

smnet_add_fuzzer(draco_frame_fuzzer LINKS smnet_common)
smnet_add_fuzzer(ply_fuzzer LINKS smnet_common)
smnet_add_fuzzer(pcd_fuzzer LINKS smnet_common)
smnet_add_fuzzer(json_fuzzer LINKS smnet_common smnet_proto smnet_detect_metrics)
smnet_add_fuzzer(yaml_options_fuzzer LINKS smnet_common smnet_proto)
smnet_add_fuzzer(service_handlers_fuzzer LINKS smnet_service)

smnet_add_executable(make_seeds SOURCES make_seeds.cc LINKS smnet_common smnet_proto smnet_detect_metrics)
