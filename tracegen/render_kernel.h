// The vectorised per-sample shader (render_core's shade_sample over a batch of samples). One source,
// render_kernel.inc, is compiled three times: the portable baseline (x86-64: SSE2), -mavx2 and
// -mavx512f, each TU in its own namespace; render_core.cpp picks one at run time (CPU features, or the
// environment variable VOLMEM_SIMD=baseline|avx2|avx512 to force one). Every path performs the same IEEE
// operations in the same order on every sample (no reassociation, -ffp-contract=off: no FMA), the libm
// calls (expf, powf) are scalar calls in each path, so the images are bit-identical across paths and
// equal to shade_sample's. This header holds only plain data: the kernel TUs compiled with wider ISAs
// must not instantiate inline functions that other TUs could link to.
#pragma once
#include <cstdint>

namespace volmem::render {

inline constexpr uint32_t kBatch = 256;

// Up to kBatch samples in structure-of-arrays form (filled by the renderer or the compositor).
struct SampleBatch {
  alignas(64) float vox[8][kBatch];   // vox[i] = voxel i of the 2x2x2 neighbourhood, as float
  alignas(64) float fx[kBatch];       // fraction bits of the position as float in [0,1)
  alignas(64) float fy[kBatch];
  alignas(64) float fz[kBatch];
  alignas(64) float len[kBatch];      // path length through the slab (unused with a fixed length)
  alignas(64) float incident[kBatch]; // light reaching the sample
  uint32_t col[kBatch];
  uint32_t n = 0;
};

// Shaded samples: premultiplied colour and opacity (plus the kernel's intermediates).
struct BatchOut {
  alignas(64) float r[kBatch], g[kBatch], b[kBatch], a[kBatch];
  alignas(64) float nl[kBatch], nh[kBatch], spec[kBatch];
  alignas(64) float er[kBatch], eg[kBatch], eb[kBatch];
  alignas(64) float gx[kBatch], gy[kBatch], gz[kBatch];
  alignas(64) int32_t index[kBatch];
};

// The shading constants, flattened to raw pointers (no std:: types cross into the kernel TUs).
struct KernelParams {
  const float* sigma;        // kLutSize
  const float* entries;      // kLutSize * 4
  const float* alpha_fixed;  // kLutSize, alpha for the fixed path length; null: per-sample len
  float ambient, diffuse, specular, shininess;
  float light[3], half[3];
  float threshold2;          // gradient_threshold^2
  float grad_scale[3];
};

enum class SimdPath : int { kBaseline = 0, kAvx2 = 1, kAvx512 = 2 };

namespace kernel_baseline { void shade(const KernelParams& p, const SampleBatch& in, BatchOut& out); }
namespace kernel_avx2 { void shade(const KernelParams& p, const SampleBatch& in, BatchOut& out); }
namespace kernel_avx512 { void shade(const KernelParams& p, const SampleBatch& in, BatchOut& out); }

}  // namespace volmem::render
