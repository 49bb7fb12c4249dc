// The batch shader compiled for the baseline path (flags: tracegen/CMakeLists.txt).
#define VOLMEM_KERNEL_NS kernel_baseline
#include "render_kernel.inc"
