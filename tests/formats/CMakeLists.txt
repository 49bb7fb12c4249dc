# formats: volumes, procedural volumes, images, text configs and JSON (label "formats").
volmem_gtest(formats_volume_io_test LABEL formats SOURCES volume_io_test.cpp LIBS volmem_formats)
