// The body of the batch shader; included by render_kernel_{baseline,avx2,avx512}.cpp with
// VOLMEM_KERNEL_NS set. It must compute exactly what shade_sample (render_core.h) computes, operation for
// operation: phase 1 and 3 are plain loops the compiler vectorises (IEEE add/sub/mul/div/sqrt, compare
// and select, identical in every lane width), phase 2 is scalar (table lookups, expf, powf).
#include <math.h>
#include <stddef.h>

#include "render_kernel.h"

namespace volmem::render::VOLMEM_KERNEL_NS {

void shade(const KernelParams& p, const SampleBatch& in, BatchOut& out) {
  const uint32_t n = in.n;
  const float gs0 = p.grad_scale[0], gs1 = p.grad_scale[1], gs2 = p.grad_scale[2];
  const float l0 = p.light[0], l1 = p.light[1], l2 = p.light[2];
  const float h0 = p.half[0], h1 = p.half[1], h2 = p.half[2];
  const float thr2 = p.threshold2;
  const float* __restrict V0 = in.vox[0];
  const float* __restrict V1 = in.vox[1];
  const float* __restrict V2 = in.vox[2];
  const float* __restrict V3 = in.vox[3];
  const float* __restrict V4 = in.vox[4];
  const float* __restrict V5 = in.vox[5];
  const float* __restrict V6 = in.vox[6];
  const float* __restrict V7 = in.vox[7];
  const float* __restrict FX = in.fx;
  const float* __restrict FY = in.fy;
  const float* __restrict FZ = in.fz;
  int32_t* __restrict IDX = out.index;
  float* __restrict NL = out.nl;
  float* __restrict NH = out.nh;
  float* __restrict GX = out.gx;
  float* __restrict GY = out.gy;
  float* __restrict GZ = out.gz;
  // Phase 1: interpolation, LUT index, gradient and the two cosines (1 and 0 for a flat region).
  _Pragma("GCC ivdep") for (uint32_t i = 0; i < n; ++i) {
    const float fx = FX[i], fy = FY[i], fz = FZ[i];
    const float v0 = V0[i], v1 = V1[i], v2 = V2[i], v3 = V3[i];
    const float v4 = V4[i], v5 = V5[i], v6 = V6[i], v7 = V7[i];
    const float c00 = v0 + fx * (v1 - v0), c10 = v2 + fx * (v3 - v2);
    const float c01 = v4 + fx * (v5 - v4), c11 = v6 + fx * (v7 - v6);
    const float c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
    const float value = c0 + fz * (c1 - c0);
    IDX[i] = int32_t(value + 0.5f);
    const float dx0 = (v1 - v0) + fy * ((v3 - v2) - (v1 - v0));
    const float dx1 = (v5 - v4) + fy * ((v7 - v6) - (v5 - v4));
    const float gx = (dx0 + fz * (dx1 - dx0)) * gs0;
    const float gy = ((c10 - c00) + fz * ((c11 - c01) - (c10 - c00))) * gs1;
    const float gz = (c1 - c0) * gs2;
    GX[i] = gx;
    GY[i] = gy;
    GZ[i] = gz;
  }
  _Pragma("GCC ivdep") for (uint32_t i = 0; i < n; ++i) {
    const float gx = GX[i], gy = GY[i], gz = GZ[i];
    const float g2 = gx * gx + gy * gy + gz * gz;
    const float inv = 1.f / sqrtf(g2 > thr2 ? g2 : 1.f);
    const float dl = (gx * l0 + gy * l1 + gz * l2) * inv;
    const float dh = (gx * h0 + gy * h1 + gz * h2) * inv;
    const float ndotl = fabsf(dl);
    const float ndoth = fabsf(dh);
    NL[i] = g2 > thr2 ? ndotl : 1.f;
    NH[i] = g2 > thr2 ? ndoth : 0.f;
  }
  // Phase 2: transfer function, opacity, specular power (scalar: gathers and libm).
  const float* __restrict sigma_tab = p.sigma;
  const float* __restrict entries = p.entries;
  const float* __restrict alpha_tab = p.alpha_fixed;
  const float* __restrict LEN = in.len;
  for (uint32_t i = 0; i < n; ++i) {
    const int32_t index = IDX[i];
    const float sigma = sigma_tab[index];
    if (sigma == 0.f) {
      out.a[i] = out.er[i] = out.eg[i] = out.eb[i] = out.spec[i] = 0.f;
      continue;
    }
    const float* e = entries + size_t(index) * 4;
    out.er[i] = e[0];
    out.eg[i] = e[1];
    out.eb[i] = e[2];
    out.a[i] = alpha_tab ? alpha_tab[index] : 1.f - expf(-sigma * LEN[i]);
    const float nh = NH[i];
    out.spec[i] = nh > 0.f ? p.specular * powf(nh, p.shininess) : 0.f;
  }
  // Phase 3: lighting and the premultiplied colour.
  const float amb = p.ambient, dif = p.diffuse;
  const float* __restrict INC = in.incident;
  const float* __restrict SP = out.spec;
  const float* __restrict ER = out.er;
  const float* __restrict EG = out.eg;
  const float* __restrict EB = out.eb;
  const float* __restrict A = out.a;
  float* __restrict R = out.r;
  float* __restrict G = out.g;
  float* __restrict B = out.b;
  _Pragma("GCC ivdep") for (uint32_t i = 0; i < n; ++i) {
    const float incident = INC[i];
    const float lit = amb + (dif * NL[i]) * incident;
    const float spec = SP[i] * incident;
    const float alpha = A[i];
    const float r = ER[i] * lit + spec, g = EG[i] * lit + spec, b = EB[i] * lit + spec;
    R[i] = (r < 1.f ? r : 1.f) * alpha;
    G[i] = (g < 1.f ? g : 1.f) * alpha;
    B[i] = (b < 1.f ? b : 1.f) * alpha;
  }
}

}  // namespace volmem::render::VOLMEM_KERNEL_NS
