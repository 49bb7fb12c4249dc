# Replay engine tests (label "replay"): configs and presets, invariants, hazards, data-mode images,
# determinism, trace checks.
volmem_gtest(replay_test LABEL replay SOURCES replay_test.cpp LIBS volmem_replay volmem_tracegen volmem_formats)
