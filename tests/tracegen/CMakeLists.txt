# tracegen tests (label "tracegen"): renderer against an independent ray caster, Marschner-Lobb quality,
# streams against brute force, determinism across threads, options, camera paths and transfer functions.
volmem_gtest(tracegen_scene_test LABEL tracegen SOURCES scene_test.cpp LIBS volmem_tracegen)
volmem_gtest(tracegen_reference_test LABEL tracegen SOURCES reference_test.cpp LIBS volmem_tracegen)
volmem_gtest(tracegen_marschner_lobb_test LABEL tracegen SOURCES marschner_lobb_test.cpp LIBS volmem_tracegen)
volmem_gtest(tracegen_streams_test LABEL tracegen SOURCES streams_test.cpp LIBS volmem_tracegen)
# Framings (PAPER vs FIT): geometry and counts in process, the header field and the CLI (--framing, info).
volmem_gtest(tracegen_framing_test LABEL tracegen SOURCES framing_test.cpp LIBS volmem_tracegen)
target_compile_definitions(tracegen_framing_test PRIVATE VOLMEM_TRACEGEN_BIN="$<TARGET_FILE:tracegen>")
add_dependencies(tracegen_framing_test tracegen)
# The batch shader's SIMD paths (each forced in turn) against shade_sample and each other; no-shading mode.
volmem_gtest(tracegen_simd_test LABEL tracegen SOURCES simd_test.cpp LIBS volmem_tracegen)
# tracegen info --volume (orientation reported as not applied), a comma in a path, exit statuses 2 and 4.
volmem_gtest(tracegen_info_volume_test LABEL tracegen SOURCES info_volume_test.cpp LIBS volmem_formats)
target_compile_definitions(tracegen_info_volume_test PRIVATE VOLMEM_TRACEGEN_BIN="$<TARGET_FILE:tracegen>"
                           VOLMEM_REPLAY_BIN="$<TARGET_FILE:replay>")
add_dependencies(tracegen_info_volume_test tracegen replay)
