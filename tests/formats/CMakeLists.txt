# formats: volumes, procedural volumes, images, text configs and JSON (label "formats").
volmem_gtest(formats_volume_io_test LABEL formats SOURCES volume_io_test.cpp LIBS volmem_formats)
volmem_gtest(formats_procedural_test LABEL formats SOURCES procedural_test.cpp LIBS volmem_formats)
volmem_gtest(formats_image_test LABEL formats SOURCES image_test.cpp LIBS volmem_formats)
volmem_gtest(formats_config_test LABEL formats SOURCES config_test.cpp LIBS volmem_formats)
# randomised mutation of every file kind read here; also runs under the extremes label (issue 7, bad input)
volmem_gtest(formats_mutation_test LABEL formats EXTRA_LABELS extremes SOURCES mutation_test.cpp LIBS volmem_formats)
