// Channel with a row buffer (MODEL.md §5, C2): sub-cube s of a unit lives at byte s * fill bytes; a
// fill whose first byte lies in the row of the previous fill's last byte pays row_hit_ns, any other
// (and the first fill of a frame) row_miss_ns. (The SRAM store is on the cache side: rdram_channel.h.)
#include "models.h"

namespace volmem::replay {

namespace {
class RowBufferRdram final : public IRdram {
 public:
  explicit RowBufferRdram(const pb::MemoryConfig& c)
      : hit_(ns_to_ticks(c.rdram().row_hit_ns(), c.clock_mhz())),
        miss_(ns_to_ticks(c.rdram().row_miss_ns(), c.clock_mhz())),
        fill_bytes_(fill_bytes_per_unit(c)),
        row_bytes_(c.rdram().row_bytes()) {}
  uint64_t latency_ticks(uint64_t id) override {
    const uint64_t first_row = id * fill_bytes_ / row_bytes_;
    const bool hit = have_last_ && first_row == last_row_;
    last_row_ = (id * fill_bytes_ + fill_bytes_ - 1) / row_bytes_;
    have_last_ = true;
    return hit ? hit_ : miss_;
  }
  void reset() override { have_last_ = false; }

 private:
  uint64_t hit_, miss_, fill_bytes_, row_bytes_;
  uint64_t last_row_ = 0;
  bool have_last_ = false;
};
}  // namespace

std::unique_ptr<IRdram> make_rdram_rowbuffer(const pb::MemoryConfig& c) {
  return std::make_unique<RowBufferRdram>(c);
}

}  // namespace volmem::replay
