# Fidelity levels (label "fidelity"): timing == data on small traces, documented error bounds of the
# subcube and analytic levels against timing for every preset on a set of scenes, the sparse mapper
# and lazily evaluated procedural volumes on a 2048^3 walk-through.
volmem_gtest(fidelity_levels_test LABEL fidelity SOURCES fidelity_levels_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats)
volmem_gtest(fidelity_bounds_test LABEL fidelity SOURCES fidelity_bounds_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats)
volmem_gtest(fidelity_sparse_test LABEL fidelity SOURCES fidelity_sparse_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats)
# The dense-mapper comparison allocates the full 2048^3 mapping table (GiBs): opt-in.
volmem_gtest(fidelity_sparse_large_test LABEL fidelity EXTRA_LABELS large SOURCES fidelity_sparse_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats TIMEOUT 900)
if(TARGET fidelity_sparse_large_test)
  target_compile_definitions(fidelity_sparse_large_test PRIVATE VOLMEM_FIDELITY_LARGE=1)
endif()
volmem_gtest(fidelity_study_test LABEL fidelity SOURCES fidelity_study_test.cpp
             LIBS volmem_analysis volmem_reference_sim volmem_replay volmem_formats)
# The analytic level's FRAME_INFO summary through the CLIs: recorded, absent (format 1.0), other S_z.
volmem_cli_test(fidelity_analytic_summary_cli analytic_summary_cli_test.sh fidelity 300)
volmem_gtest(fidelity_analytic_summary_test LABEL fidelity SOURCES analytic_summary_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats)
# Data fidelity's batched shading: the same image bytes on every SIMD path, exact with the paper's
# memory, equally corrupted with undersized banks; the same report on 1 and 2 threads.
volmem_cli_test(fidelity_data_simd_paths_cli data_simd_paths_cli_test.sh fidelity 600)
# The subcube level on recorded Need lists (format 1.2) against the same level on the sub-cube stream.
volmem_gtest(fidelity_subcube_need_test LABEL fidelity SOURCES subcube_need_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats)
volmem_cli_test(fidelity_subcube_need_cli subcube_need_cli_test.sh fidelity 300)
