// The renderer's bricked (sub-cube-major) 16-bit copy of a volume. Bricks of B^3 voxels (B a multiple of
// the sub-cube edge n, about 16) carry a one-voxel apron on their upper faces, so the whole 2x2x2
// neighbourhood of any sample whose base voxel lies in a brick is inside that brick: one brick lookup
// and eight loads at fixed offsets per sample. Bricks are read through VolumeSource::read_box on first
// use (thread-safe, lazily), so a 2048^3 procedural volume only ever evaluates the bricks a camera
// touches. Each brick also keeps the value range of every sub-cube it owns (for space leaping).
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "volume.h"

namespace volmem::tracegen {

class BrickedVolume {
 public:
  BrickedVolume(const VolumeSource& source, uint32_t subcube_edge);
  ~BrickedVolume();
  BrickedVolume(const BrickedVolume&) = delete;
  BrickedVolume& operator=(const BrickedVolume&) = delete;

  const VolumeInfo& info() const { return source_.info(); }
  uint32_t brick_edge() const { return B_; }
  uint32_t subcube_edge() const { return n_; }
  uint64_t bricks_built() const { return built_.load(std::memory_order_relaxed); }
  uint64_t brick_count() const { return bricks_.size(); }

  // The 8 voxels of the neighbourhood with base (bx,by,bz) (each < dim-1), in render_core order
  // vox[dx | dy<<1 | dz<<2].
  void neighbourhood(uint32_t bx, uint32_t by, uint32_t bz, uint16_t vox[8]) const {
    const uint16_t* p = brick_data(brick_x_[bx] + brick_y_[by] + brick_z_[bz]) + local_x_[bx] + local_y_[by] + local_z_[bz];
    vox[0] = p[0];
    vox[1] = p[1];
    vox[2] = p[S_];
    vox[3] = p[S_ + 1];
    vox[4] = p[S2_];
    vox[5] = p[S2_ + 1];
    vox[6] = p[S2_ + S_];
    vox[7] = p[S2_ + S_ + 1];
  }
  // The lookup tables as raw pointers, for a hot loop to keep in registers (valid while the volume
  // lives): voxel (x,y,z) is brick_voxels(brick[0][x] + brick[1][y] + brick[2][z])[local[0][x] +
  // local[1][y] + local[2][z]], its +1 neighbours at +1, +stride_y, +stride_z.
  struct Tables {
    const uint32_t* brick[3];
    const uint32_t* local[3];
    uint32_t stride_y, stride_z;
  };
  Tables tables() const {
    return Tables{{brick_x_.data(), brick_y_.data(), brick_z_.data()}, {local_x_.data(), local_y_.data(), local_z_.data()}, S_, S2_};
  }
  // The voxels of brick `index` ((B+1)^3, x fastest), built on first use.
  const uint16_t* brick_voxels(uint32_t index) const {
    const uint16_t* v = voxels_[index].load(std::memory_order_acquire);
    return v ? v : build(index)->voxels.data();
  }
  // Value range [lo, hi] of the voxels of sub-cube (sx,sy,sz) (sub-cube grid coordinates).
  void subcube_range(uint32_t sx, uint32_t sy, uint32_t sz, uint16_t* lo, uint16_t* hi) const;
  uint32_t voxel(uint32_t x, uint32_t y, uint32_t z) const;  // for tests

 private:
  struct Brick {
    std::vector<uint16_t> voxels;             // (B+1)^3, x fastest
    std::vector<uint16_t> range_lo, range_hi; // per sub-cube of the brick, (B/n)^3
  };
  const uint16_t* brick_data(uint32_t index) const {
    const Brick* b = bricks_[index].load(std::memory_order_acquire);
    if (!b) b = build(index);
    return b->voxels.data();
  }
  const Brick* brick(uint32_t index) const {
    const Brick* b = bricks_[index].load(std::memory_order_acquire);
    return b ? b : build(index);
  }
  const Brick* build(uint32_t index) const;

  const VolumeSource& source_;
  uint32_t n_, B_, S_, S2_, m_;            // sub-cube edge, brick edge, apron stride, S^2, sub-cubes per brick edge
  uint32_t nb_[3];                          // bricks per axis
  std::vector<uint32_t> brick_x_, brick_y_, brick_z_;  // brick index contribution per voxel coordinate
  std::vector<uint32_t> local_x_, local_y_, local_z_;  // offset inside the brick per voxel coordinate
  mutable std::vector<std::atomic<const Brick*>> bricks_;
  mutable std::vector<std::atomic<const uint16_t*>> voxels_;  // bricks_[i]->voxels.data() once built
  mutable std::mutex locks_[64];
  mutable std::atomic<uint64_t> built_{0};
};

}  // namespace volmem::tracegen
