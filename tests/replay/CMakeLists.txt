# Replay engine tests (label "replay"): configs and presets, invariants, hazards, data-mode images,
# determinism, trace checks.
volmem_gtest(replay_test LABEL replay SOURCES replay_test.cpp LIBS volmem_replay volmem_tracegen volmem_formats)
volmem_gtest(channel_test LABEL replay SOURCES channel_test.cpp LIBS volmem_replay volmem_formats)
volmem_cli_test(replay_segment_bank_cli segment_bank_cli_test.sh replay 300)
