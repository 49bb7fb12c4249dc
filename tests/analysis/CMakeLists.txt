# analysis: compare exit statuses and tolerances, sweep resume / emit-jobs / collect, bank-bound
# against a brute force, SRAM formula values and minimum.
volmem_gtest(analysis_test LABEL analysis
  SOURCES compare_test.cpp sweep_test.cpp bank_bound_test.cpp sram_test.cpp json_writer_test.cpp
  LIBS volmem_analysis)
target_compile_definitions(analysis_test PRIVATE ANALYSIS_BIN="$<TARGET_FILE:analysis>")
add_dependencies(analysis_test analysis)

# The worked CI example of docs/ci-example.md, on the committed trace and baseline report.
volmem_cli_test(analysis_ci_example ci_example_test.sh analysis 120)

# analysis report --out over an earlier report: same inputs reused, another trace/fidelity refused
# (exit 2), --force makes the results again, the n sweep's re-recorded traces included.
volmem_cli_test(analysis_report_reuse report_reuse_test.sh analysis 300)

# analysis sweep through the CLI: the table, the plots per varied field, a stale directory refused.
volmem_cli_test(analysis_sweep_cli sweep_cli_test.sh analysis 300)
# docs/analysis/sweep.md's example run as written, its output compared with the page
volmem_docs_example_test(analysis_sweep_docs docs/analysis/sweep.md sweep analysis 300)

# bank-bound against replay: the worst view's trace replays hazard-free at each criterion's bound
# and with hazards at half the two-banks bound.
volmem_gtest(analysis_bank_bound_replay_test LABEL analysis
  SOURCES bank_bound_replay_test.cpp
  LIBS volmem_analysis volmem_reference_sim volmem_replay volmem_formats)

# The per-work-unit profile through the real CLIs: replay run --profile (sums, timing = data, off =
# unchanged) and analysis profile (PNG + .dat + .gp, bad input refused).
volmem_gtest(analysis_profile_test LABEL analysis SOURCES profile_test.cpp LIBS volmem_formats)
target_compile_definitions(analysis_profile_test PRIVATE TRACEGEN_BIN="$<TARGET_FILE:tracegen>"
                           REPLAY_BIN="$<TARGET_FILE:replay>" ANALYSIS_BIN="$<TARGET_FILE:analysis>")
add_dependencies(analysis_profile_test tracegen replay analysis)

# The copyable GitHub Actions workflow's gate step, run exactly as written (docs/ci/github-actions.yml).
volmem_cli_test(analysis_ci_workflow ci_workflow_test.sh analysis 120)

# Report values through the CLIs: counts as JSON numbers (old quoted reports still read), identical
# images and PSNR, reference/difference images, hazards beyond the log, bank-bound --banks 2.
volmem_cli_test(analysis_report_values report_values_cli_test.sh "analysis;replay" 180)

# docs/report-schema.md is generated from formats/report.proto and memory.proto: fails until regenerated.
add_test(NAME analysis_report_schema_fresh
         COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/report_schema.py --check)
set_tests_properties(analysis_report_schema_fresh PROPERTIES LABELS analysis)

# docs/analysis/cluster.md's examples as written: --emit-jobs through GNU parallel and through the
# Slurm array script (a stand-in sbatch runs its tasks), each collected and compared with the direct sweep.
volmem_cli_test(analysis_sweep_jobs sweep_jobs_test.sh analysis 300)
# docs/analysis/analytic-sweep.md's example as written: 1,000 analytic points, 8 of them at timing,
# the printed comparison compared with the page
volmem_docs_example_test(analysis_analytic_sweep_docs docs/analysis/analytic-sweep.md analytic-sweep analysis 600)
