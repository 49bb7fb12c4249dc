#include "bricked_volume.h"

#include <algorithm>

#include "status.h"

namespace volmem::tracegen {

BrickedVolume::BrickedVolume(const VolumeSource& source, uint32_t subcube_edge) : source_(source), n_(subcube_edge) {
  if (n_ < 2 || n_ % 2 != 0) throw Error("", "subcube_edge", "the sub-cube edge must be even and >= 2");
  m_ = std::max<uint32_t>(1, (16 + n_ / 2) / n_);  // about 16 voxels per brick edge, a multiple of n
  B_ = m_ * n_;
  S_ = B_ + 1;
  S2_ = S_ * S_;
  const VolumeInfo& info = source.info();
  uint64_t total = 1;
  for (int a = 0; a < 3; ++a) {
    if (info.dims[a] == 0) throw Error(info.spec, "dimensions", "empty volume");
    nb_[a] = (info.dims[a] + B_ - 1) / B_;
    total *= nb_[a];
  }
  if (total > (uint64_t{1} << 31)) throw Error(info.spec, "dimensions", "volume too large for the brick table");
  std::vector<uint32_t>* bt[3] = {&brick_x_, &brick_y_, &brick_z_};
  std::vector<uint32_t>* lt[3] = {&local_x_, &local_y_, &local_z_};
  const uint32_t bmul[3] = {1, nb_[0], nb_[0] * nb_[1]};
  const uint32_t lmul[3] = {1, S_, S2_};
  for (int a = 0; a < 3; ++a) {
    bt[a]->resize(info.dims[a]);
    lt[a]->resize(info.dims[a]);
    for (uint32_t i = 0; i < info.dims[a]; ++i) {
      (*bt[a])[i] = (i / B_) * bmul[a];
      (*lt[a])[i] = (i % B_) * lmul[a];
    }
  }
  bricks_ = std::vector<std::atomic<const Brick*>>(total);
  for (auto& b : bricks_) b.store(nullptr, std::memory_order_relaxed);
  voxels_ = std::vector<std::atomic<const uint16_t*>>(total);
  for (auto& v : voxels_) v.store(nullptr, std::memory_order_relaxed);
}

BrickedVolume::~BrickedVolume() {
  for (auto& b : bricks_) delete b.load(std::memory_order_relaxed);
}

const BrickedVolume::Brick* BrickedVolume::build(uint32_t index) const {
  std::lock_guard<std::mutex> lock(locks_[index % 64]);
  if (const Brick* b = bricks_[index].load(std::memory_order_acquire)) return b;
  const VolumeInfo& info = source_.info();
  const uint32_t bx = index % nb_[0], by = (index / nb_[0]) % nb_[1], bz = index / (nb_[0] * nb_[1]);
  const uint32_t x0 = bx * B_, y0 = by * B_, z0 = bz * B_;
  // The brick plus its apron, cut at the volume's far faces (samples never need voxels beyond dim-1).
  const uint32_t sx = std::min(S_, info.dims[0] - x0), sy = std::min(S_, info.dims[1] - y0),
                 sz = std::min(S_, info.dims[2] - z0);
  std::vector<uint16_t> box(size_t(sx) * sy * sz);
  source_.read_box(x0, y0, z0, sx, sy, sz, box.data());
  auto* b = new Brick;
  b->voxels.assign(size_t(S_) * S2_, 0);
  for (uint32_t z = 0; z < sz; ++z)
    for (uint32_t y = 0; y < sy; ++y)
      std::copy_n(&box[(size_t(z) * sy + y) * sx], sx, &b->voxels[size_t(z) * S2_ + size_t(y) * S_]);
  // Value range per sub-cube owned by this brick (its own B^3 voxels, not the apron).
  const size_t subs = size_t(m_) * m_ * m_;
  b->range_lo.assign(subs, 0xffff);
  b->range_hi.assign(subs, 0);
  const uint32_t ox = std::min(B_, sx), oy = std::min(B_, sy), oz = std::min(B_, sz);
  for (uint32_t z = 0; z < oz; ++z)
    for (uint32_t y = 0; y < oy; ++y)
      for (uint32_t x = 0; x < ox; ++x) {
        const uint16_t val = b->voxels[size_t(z) * S2_ + size_t(y) * S_ + x];
        const size_t s = (size_t(z / n_) * m_ + y / n_) * m_ + x / n_;
        b->range_lo[s] = std::min(b->range_lo[s], val);
        b->range_hi[s] = std::max(b->range_hi[s], val);
      }
  bricks_[index].store(b, std::memory_order_release);
  voxels_[index].store(b->voxels.data(), std::memory_order_release);
  built_.fetch_add(1, std::memory_order_relaxed);
  return b;
}

void BrickedVolume::subcube_range(uint32_t sx, uint32_t sy, uint32_t sz, uint16_t* lo, uint16_t* hi) const {
  const uint32_t index = sx / m_ + nb_[0] * (sy / m_ + nb_[1] * (sz / m_));
  const Brick* b = brick(index);
  const size_t s = (size_t(sz % m_) * m_ + sy % m_) * m_ + sx % m_;
  *lo = b->range_lo[s];
  *hi = b->range_hi[s];
}

uint32_t BrickedVolume::voxel(uint32_t x, uint32_t y, uint32_t z) const {
  return brick_data(brick_x_[x] + brick_y_[y] + brick_z_[z])[local_x_[x] + local_y_[y] + local_z_[z]];
}

}  // namespace volmem::tracegen
