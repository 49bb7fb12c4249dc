# volmem's replay regression gate as a GitHub Actions workflow. Copy it to .github/workflows/ of a
# project that builds volmem (or vendors its binaries under build/bin). It replays the committed trace
# through the memory design, compares the report with the committed baseline (docs/ci-example.md),
# publishes the comparison table as the job summary and the per-metric JUnit XML as an artifact,
# and fails the job when a metric regressed beyond its tolerance.
# tests/analysis/ci_workflow_test.sh runs the steps marked "run by the test" exactly as written.
name: volmem replay gate
on: [push, pull_request]
jobs:
  gate:
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - uses: actions/checkout@v4
      - name: build
        run: bash scripts/setup.sh
      # run by the test
      - name: replay and compare
        run: |
          build/bin/replay run tests/data/ci/scene.trace --config configs/memory/paper.pbtxt \
              --fidelity data --report new.json --image-dir images --quiet
          status=0
          build/bin/analysis compare tests/data/ci/baseline.json new.json --markdown compare.md \
              --json compare.json --junit compare.junit.xml || status=$?
          cat compare.md >> "$GITHUB_STEP_SUMMARY"
          exit $status
      - name: keep the reports
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: volmem-compare
          path: |
            new.json
            compare.md
            compare.json
            compare.junit.xml
            images/
