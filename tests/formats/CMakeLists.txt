# formats: volumes, procedural volumes, images, text configs and JSON (label "formats").
volmem_gtest(formats_volume_io_test LABEL formats SOURCES volume_io_test.cpp LIBS volmem_formats)
volmem_gtest(formats_procedural_test LABEL formats SOURCES procedural_test.cpp LIBS volmem_formats)
volmem_gtest(formats_image_test LABEL formats SOURCES image_test.cpp LIBS volmem_formats)
volmem_gtest(formats_config_test LABEL formats SOURCES config_test.cpp LIBS volmem_formats)
