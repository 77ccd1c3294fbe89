# Uploads a PLY as a tour, prints its change report, and asks where an object of a label is now.
cmake_minimum_required(VERSION 3.22)
project(where_did_it_go LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(smnet 0.1 REQUIRED COMPONENTS client)

add_executable(where_did_it_go main.cc)
target_link_libraries(where_did_it_go PRIVATE smnet::client)
# The DDS configuration the installed smnet CLI uses, as this program's default.
target_compile_definitions(where_did_it_go PRIVATE SMNET_CYCLONEDDS_CONFIG="${smnet_CYCLONEDDS_CONFIG}")
