# Helpers that give every layer the same shape: one library per folder, explicit link lists.
include(GNUInstallDirs)

# smnet_add_library(NAME SOURCES a.cc b.cc LINKS dep1 dep2 [PRIVATE_LINKS dep3])
# Creates static library NAME whose public link list names the layers below it.
function(smnet_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS;PRIVATE_LINKS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/smnet>)
  target_link_libraries(${name} PUBLIC ${ARG_LINKS} PRIVATE ${ARG_PRIVATE_LINKS})
  target_compile_options(${name} PRIVATE ${SMNET_WARNING_FLAGS})
endfunction()

# smnet_add_executable(NAME SOURCES main.cc LINKS lib1 lib2): a program in build/bin/.
function(smnet_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS})
  target_compile_options(${name} PRIVATE ${SMNET_WARNING_FLAGS})
endfunction()

# smnet_add_test(NAME SOURCES a_test.cc LINKS lib1 [LABELS l1] [ENVIRONMENT K=V] [PREFIX p.])
# One GoogleTest binary; every TEST in it becomes its own CTest test (named PREFIX + Suite.Test).
function(smnet_add_test name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;LINKS;LABELS;ENVIRONMENT" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS} GTest::gtest_main GTest::gmock)
  target_compile_options(${name} PRIVATE ${SMNET_WARNING_FLAGS})
  set(labels ${ARG_LABELS})
  if(NOT labels)
    set(labels unit)
  endif()
  gtest_discover_tests(${name}
    TEST_PREFIX "${ARG_PREFIX}"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES LABELS "${labels}" ENVIRONMENT "${ARG_ENVIRONMENT}"
    DISCOVERY_TIMEOUT 60)
endfunction()
