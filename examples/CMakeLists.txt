# Programs that use the installed client SDK the way another project would: each folder is its own CMake
# project, configured against an install prefix (tests/sdk/client_sdk_test.sh builds them in CI).
cmake_minimum_required(VERSION 3.22)
project(smnet_examples LANGUAGES CXX)
add_subdirectory(where_did_it_go)
