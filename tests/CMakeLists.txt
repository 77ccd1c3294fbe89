add_subdirectory(testing)
add_subdirectory(common)
add_subdirectory(sim)
add_subdirectory(detect)
