// Entry point of the frame engine: picks the concrete mapper / post-cache types once per frame from
// the tags of the registry rows a replay chose (models.h).
#pragma once
#include "engine_frame.h"

namespace volmem::replay {

enum class EngineLevel { kData, kTiming, kSubcube };

FrameResult run_frame(const FrameSetup& setup, EngineLevel level, MapperKind mapper, PostCacheKind post_cache);

}  // namespace volmem::replay
