# Writer helpers for foreign renderers (trace_builder.h), part of the formats library.
target_sources(volmem_formats PRIVATE ${CMAKE_CURRENT_LIST_DIR}/trace_builder.cpp)
