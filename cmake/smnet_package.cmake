# Debian packages with CPack (`cpack -G DEB` in a build folder; tests/deploy/packages_test.sh):
#   smnet-client         the smnet CLI and its Cyclone DDS configuration (install component "client")
#   libsmnet-client-dev  the client SDK: static libraries, headers, CMake package ("client_dev")
#   smnet-server         smnet-server, configs/, models/ and viewer/ under /usr/share/smnet and a systemd unit ("server";
#                        full builds only)
# Shared-library dependencies come from dpkg-shlibdeps; the -dev package depends on the -dev packages of
# what the static libraries link.
if(NOT SMNET_CLIENT_ONLY)
  install(TARGETS smnet-server RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT server)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/smnet/configs COMPONENT server)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/smnet/models COMPONENT server
    FILES_MATCHING PATTERN "*.pt" PATTERN "*.json" PATTERN "*.md")
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/systemd/smnet-server.service DESTINATION lib/systemd/system COMPONENT server)
  # The viewer (server/service/viewer_routes.h): its page and the three.js modules npm installed.
  set(SMNET_VIEWER_DIR ${CMAKE_INSTALL_DATADIR}/smnet/viewer)
  set(SMNET_THREE ${PROJECT_SOURCE_DIR}/viewer/node_modules/three)
  install(FILES ${PROJECT_SOURCE_DIR}/viewer/index.html ${PROJECT_SOURCE_DIR}/viewer/viewer.js
    DESTINATION ${SMNET_VIEWER_DIR} COMPONENT server)
  install(FILES ${SMNET_THREE}/build/three.module.js ${SMNET_THREE}/build/three.core.js
    DESTINATION ${SMNET_VIEWER_DIR}/node_modules/three/build COMPONENT server OPTIONAL)
  install(FILES ${SMNET_THREE}/examples/jsm/controls/OrbitControls.js
    DESTINATION ${SMNET_VIEWER_DIR}/node_modules/three/examples/jsm/controls COMPONENT server OPTIONAL)
  set(CPACK_COMPONENTS_ALL client client_dev server)
else()
  set(CPACK_COMPONENTS_ALL client client_dev)
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME smnet)
set(CPACK_PACKAGE_VENDOR "smnet")
set(CPACK_PACKAGE_CONTACT "smnet maintainers <smnet@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "what changed in a place between two visits (3D Semantic MapNet)")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)

set(CPACK_DEBIAN_CLIENT_PACKAGE_NAME smnet-client)
set(CPACK_COMPONENT_CLIENT_DESCRIPTION "smnet command line: upload tours, watch change reports, ask where objects went")

set(CPACK_DEBIAN_CLIENT_DEV_PACKAGE_NAME libsmnet-client-dev)
set(CPACK_DEBIAN_CLIENT_DEV_PACKAGE_SECTION libdevel)
set(CPACK_COMPONENT_CLIENT_DEV_DESCRIPTION "smnet client SDK: find_package(smnet COMPONENTS client), smnet::client")
set(CPACK_DEBIAN_CLIENT_DEV_PACKAGE_DEPENDS
  "smnet-client (= ${PROJECT_VERSION}), cyclonedds-dev, libdraco-dev, libeigen3-dev, libpng-dev, libspdlog-dev, libturbojpeg0-dev, libyaml-cpp-dev, nlohmann-json3-dev, zlib1g-dev")

set(CPACK_DEBIAN_SERVER_PACKAGE_NAME smnet-server)
set(CPACK_COMPONENT_SERVER_DESCRIPTION "smnet server: VoteNet detection and learned re-identification of tours over DDS, with its models")
# The BLAS that libtorch's libblas.so.3 resolves to; apt would otherwise pick the reference BLAS, several
# times slower (deploy/runtime_packages.sh does the same for the container).
set(CPACK_DEBIAN_SERVER_PACKAGE_DEPENDS "libopenblas0-pthread")

include(CPack)
