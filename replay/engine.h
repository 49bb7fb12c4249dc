// Entry point of the frame engine: picks the concrete mapper / post-cache types once per frame.
#pragma once
#include "engine_frame.h"

namespace volmem::replay {

enum class EngineLevel { kData, kTiming, kSubcube };
enum class PostCacheKind { kNone, kSingle, kLru, kFifo };  // kSingle: one entry (LRU = FIFO)

FrameResult run_frame(const FrameSetup& setup, EngineLevel level, bool sparse_mapper, PostCacheKind post_cache);

}  // namespace volmem::replay
