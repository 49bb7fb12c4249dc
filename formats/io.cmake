# Volumes, images, text configs and JSON (included by formats/CMakeLists.txt).
target_sources(volmem_formats PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/volume.cpp
  ${CMAKE_CURRENT_LIST_DIR}/volume_files.cpp
  ${CMAKE_CURRENT_LIST_DIR}/volume_write.cpp
  ${CMAKE_CURRENT_LIST_DIR}/procedural.cpp
  ${CMAKE_CURRENT_LIST_DIR}/image.cpp
  ${CMAKE_CURRENT_LIST_DIR}/json_io.cpp
  ${CMAKE_CURRENT_LIST_DIR}/output_file.cpp
  ${CMAKE_CURRENT_LIST_DIR}/text_config.cpp)
