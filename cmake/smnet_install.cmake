# Installs the client SDK: the static libraries smnet::common, smnet::proto and smnet::client, their public
# headers under include/smnet/, the smnet CLI, the Cyclone DDS configuration it reads by default, and a CMake
# package, so that another project can write
#   find_package(smnet REQUIRED COMPONENTS client)
#   target_link_libraries(app PRIVATE smnet::client)
# Install components: "client" (the CLI and its DDS configuration) and "client_dev" (libraries, headers,
# CMake package).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SMNET_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/smnet)
set_target_properties(smnet_common PROPERTIES EXPORT_NAME common)
set_target_properties(smnet_proto PROPERTIES EXPORT_NAME proto)
set_target_properties(smnet_client PROPERTIES EXPORT_NAME client)

install(TARGETS smnet_common smnet_proto smnet_client EXPORT smnetClientTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client_dev)
install(TARGETS smnet RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT client)
install(FILES ${PROJECT_SOURCE_DIR}/configs/cyclonedds.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/smnet COMPONENT client)

# Public headers: every header of common/, the protocol's messages, partitions and bus (not topics.h, which
# holds the DDS types), and the client's (not the CLI's).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/common/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/smnet/common
  COMPONENT client_dev FILES_MATCHING PATTERN "*.h")
install(FILES
    ${PROJECT_SOURCE_DIR}/proto/bus.h
    ${PROJECT_SOURCE_DIR}/proto/message_json.h
    ${PROJECT_SOURCE_DIR}/proto/messages.h
    ${PROJECT_SOURCE_DIR}/proto/partitions.h
    ${PROJECT_SOURCE_DIR}/proto/tour_chunks.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/smnet/proto COMPONENT client_dev)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/client/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/smnet/client
  COMPONENT client_dev FILES_MATCHING PATTERN "*.h" PATTERN "cli_output.h" EXCLUDE PATTERN "tools" EXCLUDE)

install(EXPORT smnetClientTargets NAMESPACE smnet:: DESTINATION ${SMNET_INSTALL_CMAKEDIR} COMPONENT client_dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/smnetConfig.cmake.in
  ${PROJECT_BINARY_DIR}/smnetConfig.cmake INSTALL_DESTINATION ${SMNET_INSTALL_CMAKEDIR} PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/smnetConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/smnetConfig.cmake ${PROJECT_BINARY_DIR}/smnetConfigVersion.cmake
  DESTINATION ${SMNET_INSTALL_CMAKEDIR} COMPONENT client_dev)
