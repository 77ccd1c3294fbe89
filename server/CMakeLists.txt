# The service layer and the processing stages under it.
add_subdirectory(detect)
add_subdirectory(match)
