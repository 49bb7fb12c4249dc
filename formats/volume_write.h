// Writers for the volume file formats open_volume reads (for tests, examples and exporting procedural
// volumes). Each writes to a temporary name and renames on success. `data` holds dims[0]*dims[1]*dims[2]
// samples of `type` in native byte order, x fastest. spacing may be null (1, 1, 1).
#pragma once
#include <cstdint>
#include <string>

#include "volume.h"

namespace volmem {

// Bare samples, optionally after header_bytes zero bytes, in the given byte order.
void write_raw_volume(const std::string& path, const uint32_t dims[3], VoxelType type, const void* data,
                      bool big_endian = false, uint64_t header_bytes = 0);
// NRRD0004 with an attached header, encoding raw or gzip, endian little.
void write_nrrd_volume(const std::string& path, const uint32_t dims[3], VoxelType type, const void* data,
                       bool gzip, const double* spacing = nullptr);
// NIfTI-1 single file ("n+1", vox_offset 352); gzip-compressed when the name ends in .gz.
void write_nifti_volume(const std::string& path, const uint32_t dims[3], VoxelType type, const void* data,
                        const double* spacing = nullptr, bool big_endian = false);
// VolPack .den (uint8 only), header in the given byte order.
void write_den_volume(const std::string& path, const uint32_t dims[3], const uint8_t* data, bool big_endian = false);

// gzip (RFC 1952) compression of bytes, for writers and for tests that build compressed files.
std::string gzip_bytes(const std::string& bytes);

}  // namespace volmem
