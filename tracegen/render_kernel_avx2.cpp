// The batch shader compiled for the avx2 path (flags: tracegen/CMakeLists.txt).
#define VOLMEM_KERNEL_NS kernel_avx2
#include "render_kernel.inc"
