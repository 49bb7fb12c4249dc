// The batch shader compiled for the avx512 path (flags: tracegen/CMakeLists.txt).
#define VOLMEM_KERNEL_NS kernel_avx512
#include "render_kernel.inc"
