# formats: volumes, procedural volumes, images, text configs and JSON (label "formats").
volmem_gtest(formats_volume_io_test LABEL formats SOURCES volume_io_test.cpp LIBS volmem_formats)
volmem_gtest(formats_procedural_test LABEL formats SOURCES procedural_test.cpp LIBS volmem_formats)
volmem_gtest(formats_frame_summary_test LABEL formats SOURCES frame_summary_test.cpp LIBS volmem_formats)
volmem_gtest(formats_need_lists_test LABEL formats SOURCES need_lists_test.cpp LIBS volmem_reference_sim volmem_formats)
volmem_gtest(formats_image_test LABEL formats SOURCES image_test.cpp LIBS volmem_formats)
# the allocator of the frames' large arrays (huge pages where the kernel has them)
volmem_gtest(formats_huge_pages_test LABEL formats SOURCES huge_pages_test.cpp LIBS volmem_formats)
volmem_gtest(formats_config_test LABEL formats SOURCES config_test.cpp LIBS volmem_formats)
# randomised mutation of every file kind read here; also runs under the extremes label (issue 7, bad input)
volmem_gtest(formats_mutation_test LABEL formats EXTRA_LABELS extremes SOURCES mutation_test.cpp LIBS volmem_formats)
# output paths by kind (regular, symlink, FIFO, device, socket, -, full disk, locks) and the volume hash
volmem_gtest(formats_output_paths_test LABEL formats SOURCES output_paths_test.cpp LIBS volmem_formats)
volmem_cli_test(formats_output_paths_cli output_paths_cli_test.sh formats 600)
# --frames (formats/frame_range.h): every form and refusal; the tools refuse a range beyond the trace
volmem_gtest(formats_frame_range_test LABEL formats SOURCES frame_range_test.cpp LIBS volmem_formats)
volmem_cli_test(formats_frame_range_cli frame_range_cli_test.sh formats 300)
volmem_cli_test(formats_volume_path_cli volume_path_cli_test.sh formats 300)
# One vocabulary (README "Vocabulary"): canonical names and their aliases, frame file names, the replay
# table's names and units, --config by preset name, --set-file
volmem_cli_test(formats_vocabulary_cli vocabulary_cli_test.sh formats 600)
volmem_cli_test(formats_vocabulary_docs vocabulary_docs_test.sh formats 300)
# `cmake --install` into a temporary prefix; the installed tools and Python package used from elsewhere
add_test(NAME formats_install
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${VOLMEM_PYTHON_INSTALL_DIR})
set_tests_properties(formats_install PROPERTIES LABELS formats TIMEOUT 600)
