// File volumes: raw, NRRD (teem), NIfTI-1 (niftiio), VolPack .den. Each is read into memory once as
// quantised 16-bit voxels. Every failure is a volmem::Error naming the file, the place (header field
// or byte offset) and the problem; sizes are checked against the file before anything is allocated,
// so a garbled header can neither crash the reader nor make it allocate absurd amounts.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include <nifti1_io.h>
#include <teem/nrrd.h>

#include "status.h"
#include "volume_internal.h"

namespace volmem::detail {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Size of a regular, non-empty file; throws for a missing file, a directory or an empty file.
uint64_t checked_file_size(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw sys_error(path, "", "cannot open", errno);
  if (S_ISDIR(st.st_mode)) throw Error(path, "", "is a directory, not a volume file");
  if (!S_ISREG(st.st_mode)) throw Error(path, "", "is not a regular file");
  if (st.st_size == 0) throw Error(path, "byte 0", "file is empty");
  return static_cast<uint64_t>(st.st_size);
}

// Reads bytes [offset, offset + n) of a file; throws if the file holds fewer.
std::string read_range(const std::string& path, uint64_t offset, uint64_t n) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw sys_error(path, "", "cannot open", errno);
  std::string buf(n, '\0');
  uint64_t got = 0;
  while (got < n) {
    const ssize_t r = ::pread(fd, buf.data() + got, std::min<uint64_t>(n - got, 1 << 26), static_cast<off_t>(offset + got));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      const int err = errno;
      ::close(fd);
      if (r < 0) throw sys_error(path, "byte " + std::to_string(offset + got), "read failed", err);
      throw Error(path, "byte " + std::to_string(offset + got), "unexpected end of file");
    }
    got += static_cast<uint64_t>(r);
  }
  ::close(fd);
  return buf;
}

uint64_t voxel_count(const uint32_t dims[3]) { return uint64_t{dims[0]} * dims[1] * dims[2]; }

std::unique_ptr<VolumeSource> make_volume(const std::string& spec, const uint32_t dims[3], SampleKind kind,
                                          Quantised q, const double spacing[3], std::string orientation = "") {
  VolumeInfo info;
  info.orientation = std::move(orientation);
  for (int a = 0; a < 3; ++a) {
    info.dims[a] = dims[a];
    info.spacing[a] = spacing[a];
  }
  info.source_type = voxel_type_of(kind);
  info.value_lo = q.lo;
  info.value_hi = q.hi;
  info.spec = spec;
  return std::make_unique<MemoryVolume>(std::move(info), std::move(q.voxels));
}

void check_dims_limit(const std::string& path, const std::string& place, const uint64_t dims[3]) {
  for (int a = 0; a < 3; ++a)
    if (dims[a] == 0 || dims[a] > 65535)
      throw Error(path, place, "axis " + std::to_string(a) + " has size " + std::to_string(dims[a]) +
                                   " (each axis must be 1..65535)");
  if (dims[0] * dims[1] * dims[2] > kMaxFileVoxels)
    throw Error(path, place, "volume of " + std::to_string(dims[0] * dims[1] * dims[2]) +
                                 " voxels exceeds the in-memory limit of " + std::to_string(kMaxFileVoxels));
}

// ---------------------------------------------------------------------------------------------- raw

SampleKind parse_type(const std::string& spec, const std::string& text) {
  static const std::pair<const char*, SampleKind> kTypes[] = {
      {"uint8", SampleKind::kU8},   {"int8", SampleKind::kI8},     {"uint16", SampleKind::kU16},
      {"int16", SampleKind::kI16},  {"uint32", SampleKind::kU32},  {"int32", SampleKind::kI32},
      {"float32", SampleKind::kF32}, {"float64", SampleKind::kF64}};
  for (const auto& [name, kind] : kTypes)
    if (text == name) return kind;
  throw Error(spec, "key 'type'",
              "unknown voxel type '" + text + "'; valid: uint8, uint16, float32 (also int8, int16, uint32, int32, float64)");
}

std::unique_ptr<VolumeSource> open_raw(const std::string& spec, const std::string& path, const SpecKeys& keys) {
  const std::string* dims_text = find_key(keys, "dims");
  const std::string* type_text = find_key(keys, "type");
  if (!dims_text || !type_text)
    throw Error(spec, "", "a raw volume needs dims=XxYxZ and type=uint8|uint16|float32 (optional endian=little|big, header=BYTES, spacing=XxYxZ)");
  uint32_t dims[3];
  parse_dims(spec, "dims", *dims_text, dims);
  const SampleKind kind = parse_type(spec, *type_text);
  bool big = false;
  if (const std::string* e = find_key(keys, "endian")) {
    if (*e != "little" && *e != "big") throw Error(spec, "key 'endian'", "must be little or big, not '" + *e + "'");
    big = *e == "big";
  }
  const std::string* h = find_key(keys, "header");
  const uint64_t header = h ? parse_uint(spec, "header", *h, 0, uint64_t{1} << 40) : 0;
  double spacing[3] = {1, 1, 1};
  if (const std::string* s = find_key(keys, "spacing")) {
    std::string t = *s;
    for (int a = 0; a < 3; ++a) {
      const size_t x = t.find('x');
      if ((a < 2) != (x != std::string::npos)) throw Error(spec, "key 'spacing'", "'" + *s + "' is not of the form XxYxZ");
      spacing[a] = parse_double(spec, "spacing", t.substr(0, x));
      if (!(spacing[a] > 0)) throw Error(spec, "key 'spacing'", "spacing must be > 0");
      t = x == std::string::npos ? "" : t.substr(x + 1);
    }
  }
  const uint64_t size = checked_file_size(path);
  const uint64_t n = voxel_count(dims);
  const uint64_t dims64[3] = {dims[0], dims[1], dims[2]};
  check_dims_limit(path, "dims", dims64);
  const uint64_t need = header + n * sample_bytes(kind);
  if (size != need)
    throw Error(path, size < need ? "byte " + std::to_string(size) : "byte " + std::to_string(need),
                std::string(size < need ? "truncated" : "longer than expected") + ": header " + std::to_string(header) +
                    " + " + std::to_string(n) + " voxels x " + std::to_string(sample_bytes(kind)) + " bytes = " +
                    std::to_string(need) + " bytes, but the file has " + std::to_string(size));
  const std::string data = read_range(path, header, need - header);
  const bool swap = big != (std::endian::native == std::endian::big);
  return make_volume(spec, dims, kind, quantise_samples(data.data(), n, kind, swap), spacing);
}

// ---------------------------------------------------------------------------------------------- .den
// VolPack density file (denfile.c): 62-byte header of 16-bit fields and one 32-bit field, then
// map_length bytes of uint8 density, x fastest. map_version 1 gives the byte order.

constexpr uint64_t kDenHeaderBytes = 62;

std::unique_ptr<VolumeSource> open_den(const std::string& spec, const std::string& path) {
  const uint64_t size = checked_file_size(path);
  if (size < kDenHeaderBytes)
    throw Error(path, "header", "truncated: a .den header needs 62 bytes, the file has " + std::to_string(size));
  const std::string h = read_range(path, 0, kDenHeaderBytes);
  const auto* b = reinterpret_cast<const unsigned char*>(h.data());
  bool big;
  if (b[0] == 1 && b[1] == 0) big = false;
  else if (b[0] == 0 && b[1] == 1) big = true;
  else
    throw Error(path, "byte 0 (map_version)",
                "not a VolPack density file (map_version bytes " + std::to_string(b[0]) + " " + std::to_string(b[1]) + ", want 1)");
  auto u16 = [&](size_t off) { return big ? (b[off] << 8 | b[off + 1]) : (b[off + 1] << 8 | b[off]); };
  auto s16 = [&](size_t off) { return static_cast<int16_t>(static_cast<uint16_t>(u16(off))); };
  const uint32_t length = big ? (uint32_t{b[58]} << 24 | uint32_t{b[59]} << 16 | uint32_t{b[60]} << 8 | b[61])
                              : (uint32_t{b[61]} << 24 | uint32_t{b[60]} << 16 | uint32_t{b[59]} << 8 | b[58]);
  uint32_t dims[3];
  for (int a = 0; a < 3; ++a) {
    const int len = s16(50 + 2 * a);
    if (len <= 0)
      throw Error(path, "byte " + std::to_string(50 + 2 * a) + " (map_len[" + std::to_string(a) + "])",
                  "dimension " + std::to_string(len) + " is not positive");
    dims[a] = static_cast<uint32_t>(len);
  }
  const uint64_t n = voxel_count(dims);
  if (length != n)
    throw Error(path, "byte 58 (map_length)",
                "inconsistent header: map_length " + std::to_string(length) + " != " + std::to_string(dims[0]) + "x" +
                    std::to_string(dims[1]) + "x" + std::to_string(dims[2]));
  if (size != kDenHeaderBytes + n)
    throw Error(path, "byte " + std::to_string(std::min(size, kDenHeaderBytes + n)),
                std::string(size < kDenHeaderBytes + n ? "truncated" : "longer than expected") + ": header says " +
                    std::to_string(n) + " bytes of density after the 62-byte header, the file has " +
                    std::to_string(size - kDenHeaderBytes));
  const std::string data = read_range(path, kDenHeaderBytes, n);
  const double spacing[3] = {1, 1, 1};
  return make_volume(spec, dims, SampleKind::kU8, quantise_samples(data.data(), n, SampleKind::kU8, false), spacing);
}

// ---------------------------------------------------------------------------------------------- NRRD

// teem and niftilib keep global state (biff messages, debug options): one open at a time.
std::mutex& library_mutex() {
  static std::mutex m;
  return m;
}

// Turns teem's biff message stack ("[nrrd] func: text" lines, outermost first) into place + problem:
// the innermost line is the actual problem; a line naming a header field gives the place.
Error teem_error(const std::string& path, const std::string& fallback_place) {
  char* raw = biffGetDone(NRRD);
  std::string text = raw ? raw : "";
  std::free(raw);
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t nl = text.find('\n', start);
    std::string line = text.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    start = nl == std::string::npos ? text.size() : nl + 1;
    if (line.rfind("[nrrd] ", 0) == 0) line = line.substr(7);
    const size_t colon = line.find(": ");
    if (colon != std::string::npos && line.find(' ') > colon) line = line.substr(colon + 2);  // drop "func: "
    if (!line.empty()) lines.push_back(line);
  }
  // "trouble parsing sizes info |4 4|" names the header field being parsed.
  std::string place = fallback_place;
  for (const auto& l : lines) {
    const std::string marker = "trouble parsing ";
    const size_t f = l.find(marker);
    const size_t e = f == std::string::npos ? f : l.find(" info", f + marker.size());
    if (e != std::string::npos) place = "header field '" + l.substr(f + marker.size(), e - f - marker.size()) + "'";
  }
  std::string problem = lines.empty() ? "teem could not read the file" : lines.back();
  return Error(path, place, problem);
}

// Inflates the gzip (or zlib) stream starting at byte `start` of fd and returns its first `need` bytes;
// throws if the stream ends, breaks or runs out of input first. Used instead of teem's gzip reader,
// which leaks its zlib state on every damaged stream.
std::string inflate_stream(const std::string& path, int fd, uint64_t start, uint64_t need) {
  z_stream zs;
  std::memset(&zs, 0, sizeof zs);
  if (inflateInit2(&zs, 15 + 32) != Z_OK) throw Error(path, "data", "zlib initialisation failed");
  std::string out(need, '\0');
  std::vector<unsigned char> in(1 << 16);
  uint64_t offset = start;
  std::string problem;
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  while (zs.total_out < need && problem.empty()) {
    const ssize_t r = ::pread(fd, in.data(), in.size(), static_cast<off_t>(offset));
    if (r <= 0) {
      problem = "truncated";
      break;
    }
    offset += static_cast<uint64_t>(r);
    zs.next_in = in.data();
    zs.avail_in = static_cast<uInt>(r);
    while (zs.avail_in > 0 && zs.total_out < need) {
      zs.avail_out = static_cast<uInt>(std::min<uint64_t>(need - zs.total_out, 1u << 30));
      const int rc = inflate(&zs, Z_NO_FLUSH);
      if (rc == Z_STREAM_END) {
        if (zs.total_out < need) problem = "truncated";
        break;
      }
      if (rc != Z_OK && rc != Z_BUF_ERROR) {
        problem = std::string("corrupt gzip stream: ") + (zs.msg ? zs.msg : "inflate failed");
        break;
      }
    }
  }
  const uint64_t produced = zs.total_out;
  inflateEnd(&zs);
  if (produced < need)
    throw Error(path, "data at byte " + std::to_string(start),
                (problem.empty() ? std::string("truncated") : problem) + ": header says " + std::to_string(need) +
                    " bytes of data, the gzip stream gives " + std::to_string(produced));
  return out;
}

// The orientation note for NRRD: the space and the space directions, which volmem does not apply
// beyond their lengths (the spacing).
std::string nrrd_orientation(const Nrrd* nrrd) {
  if (nrrd->spaceDim == 0) return "";
  std::string s = "NRRD space " + std::string(nrrd->space ? airEnumStr(nrrdSpace, nrrd->space) : "(unnamed)") + " (" +
                  std::to_string(nrrd->spaceDim) + "-D), space directions";
  for (unsigned a = 0; a < nrrd->dim; ++a) {
    s += " (";
    for (unsigned j = 0; j < nrrd->spaceDim; ++j) {
      char v[32];
      std::snprintf(v, sizeof v, "%s%g", j ? "," : "", nrrd->axis[a].spaceDirection[j]);
      s += v;
    }
    s += ")";
  }
  return s + ": ignored beyond their lengths (the spacing); volmem renders the voxel axes as x, y, z";
}

void nrrd_spacing(const Nrrd* nrrd, double spacing[3]) {
  for (unsigned a = 0; a < nrrd->dim; ++a) {
    const NrrdAxisInfo& ax = nrrd->axis[a];
    if (std::isfinite(ax.spacing) && ax.spacing > 0) {
      spacing[a] = ax.spacing;
    } else if (nrrd->spaceDim > 0) {
      double s2 = 0;
      for (unsigned j = 0; j < nrrd->spaceDim; ++j) s2 += ax.spaceDirection[j] * ax.spaceDirection[j];
      if (std::isfinite(s2) && s2 > 0) spacing[a] = std::sqrt(s2);
    }
  }
}

struct NrrdHolder {
  Nrrd* nrrd = nrrdNew();
  NrrdIoState* nio = nrrdIoStateNew();
  ~NrrdHolder() {
    if (nio && nio->dataFile) {
      std::fclose(nio->dataFile);
      nio->dataFile = nullptr;
    }
    nrrdIoStateNix(nio);
    nrrdNuke(nrrd);
  }
};

bool nrrd_kind(int type, SampleKind& k) {
  switch (type) {
    case nrrdTypeChar: k = SampleKind::kI8; return true;
    case nrrdTypeUChar: k = SampleKind::kU8; return true;
    case nrrdTypeShort: k = SampleKind::kI16; return true;
    case nrrdTypeUShort: k = SampleKind::kU16; return true;
    case nrrdTypeInt: k = SampleKind::kI32; return true;
    case nrrdTypeUInt: k = SampleKind::kU32; return true;
    case nrrdTypeFloat: k = SampleKind::kF32; return true;
    case nrrdTypeDouble: k = SampleKind::kF64; return true;
    default: return false;
  }
}

std::unique_ptr<VolumeSource> open_nrrd(const std::string& spec, const std::string& path) {
  const uint64_t file_size = checked_file_size(path);
  std::lock_guard<std::mutex> lock(library_mutex());
  nrrdStateVerboseIO = 0;
  uint32_t dims[3] = {1, 1, 1};
  SampleKind kind;
  {
    // Pass 1: the header only, so sizes can be checked against the file before teem allocates.
    NrrdHolder h;
    nrrdIoStateSet(h.nio, nrrdIoStateSkipData, AIR_TRUE);
    nrrdIoStateSet(h.nio, nrrdIoStateKeepNrrdDataFileOpen, AIR_TRUE);
    if (nrrdLoad(h.nrrd, path.c_str(), h.nio)) throw teem_error(path, "header");
    if (h.nrrd->dim < 1 || h.nrrd->dim > 3)
      throw Error(path, "header field 'dimension'",
                  "dimension " + std::to_string(h.nrrd->dim) + " not supported (need a scalar volume of dimension 1 to 3)");
    if (!nrrd_kind(h.nrrd->type, kind))
      throw Error(path, "header field 'type'",
                  std::string("voxel type '") + airEnumStr(nrrdType, h.nrrd->type) +
                      "' not supported (uint8, uint16, float32; also int8, int16, int32, uint32, double)");
    uint64_t d64[3] = {1, 1, 1};
    for (unsigned a = 0; a < h.nrrd->dim; ++a) d64[a] = h.nrrd->axis[a].size;
    check_dims_limit(path, "header field 'sizes'", d64);
    for (int a = 0; a < 3; ++a) dims[a] = static_cast<uint32_t>(d64[a]);
    const uint64_t bytes = voxel_count(dims) * sample_bytes(kind);
    // The data's source size: the data file teem kept open (attached or detached), else the header file.
    uint64_t source_size = file_size;
    long pos = -1;
    struct stat st;
    if (h.nio->dataFile && ::fstat(::fileno(h.nio->dataFile), &st) == 0) {
      source_size = static_cast<uint64_t>(st.st_size);
      pos = std::ftell(h.nio->dataFile);
    }
    if (h.nio->encoding == nrrdEncodingRaw && pos >= 0 && h.nio->byteSkip >= 0) {
      const uint64_t start = static_cast<uint64_t>(pos) + static_cast<uint64_t>(h.nio->byteSkip);
      const uint64_t have = source_size > start ? source_size - start : 0;
      if (have < bytes)
        throw Error(path, "data at byte " + std::to_string(start),
                    "truncated: header says " + std::to_string(bytes) + " bytes of data (" + std::to_string(dims[0]) +
                        "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + " " +
                        airEnumStr(nrrdType, h.nrrd->type) + "), the file holds " + std::to_string(have));
    } else if (h.nio->encoding == nrrdEncodingGzip && pos >= 0 && bytes / 1100 <= source_size &&
               h.nio->byteSkip >= 0) {
      // gzip data are inflated here (teem's reader leaks on damaged streams); the byte skip applies to
      // the decompressed data, as in teem.
      const uint64_t skip = static_cast<uint64_t>(h.nio->byteSkip);
      const std::string data = inflate_stream(path, ::fileno(h.nio->dataFile), static_cast<uint64_t>(pos), skip + bytes);
      const bool swap = sample_bytes(kind) > 1 && h.nio->endian != airMyEndian();
      double spacing[3] = {1, 1, 1};
      nrrd_spacing(h.nrrd, spacing);
      return make_volume(spec, dims, kind, quantise_samples(data.data() + skip, voxel_count(dims), kind, swap), spacing,
                         nrrd_orientation(h.nrrd));
    } else if (bytes / 1100 > source_size) {
      // No encoding teem reads packs data denser than ~1:1032 (deflate's limit); refuse before teem
      // allocates what a garbled "sizes" line asks for.
      throw Error(path, "header field 'sizes'",
                  "header says " + std::to_string(bytes) + " bytes of data, impossible to hold in a " +
                      std::to_string(source_size) + "-byte " + std::string(h.nio->encoding ? h.nio->encoding->name : "unknown") +
                      " data file");
    }
  }
  NrrdHolder h;
  if (nrrdLoad(h.nrrd, path.c_str(), h.nio)) throw teem_error(path, "data");
  double spacing[3] = {1, 1, 1};
  nrrd_spacing(h.nrrd, spacing);
  return make_volume(spec, dims, kind, quantise_samples(h.nrrd->data, voxel_count(dims), kind, false), spacing,
                     nrrd_orientation(h.nrrd));
}

// ---------------------------------------------------------------------------------------------- NIfTI
// The 348-byte header is checked here first (niftilib's own failures are silent at debug level 0 and
// say nothing about where the problem is); niftilib then reads the image.

constexpr size_t kNiftiHeaderBytes = 348;

bool nifti_kind(int datatype, SampleKind& k) {
  switch (datatype) {
    case DT_UINT8: k = SampleKind::kU8; return true;
    case DT_INT8: k = SampleKind::kI8; return true;
    case DT_UINT16: k = SampleKind::kU16; return true;
    case DT_INT16: k = SampleKind::kI16; return true;
    case DT_UINT32: k = SampleKind::kU32; return true;
    case DT_INT32: k = SampleKind::kI32; return true;
    case DT_FLOAT32: k = SampleKind::kF32; return true;
    case DT_FLOAT64: k = SampleKind::kF64; return true;
    default: return false;
  }
}

struct NiftiHeaderFacts {
  bool swap = false;
  uint64_t dims[3] = {1, 1, 1};
  SampleKind kind = SampleKind::kU8;
  double vox_offset = 0;
};

NiftiHeaderFacts check_nifti_header(const std::string& path, bool gz) {
  unsigned char h[kNiftiHeaderBytes];
  if (gz) {
    const std::string magic = read_range(path, 0, std::min<uint64_t>(2, checked_file_size(path)));
    if (magic.size() < 2 || static_cast<unsigned char>(magic[0]) != 0x1f || static_cast<unsigned char>(magic[1]) != 0x8b)
      throw Error(path, "byte 0", "not gzip-compressed data (no gzip magic 1f 8b), although the name ends in .gz");
  }
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) throw sys_error(path, "", "cannot open", errno ? errno : EIO);
  const int got = gzread(f, h, kNiftiHeaderBytes);
  int zerr = Z_OK;
  const char* zmsg = got < 0 ? gzerror(f, &zerr) : nullptr;
  const std::string zmessage = zmsg ? zmsg : "";
  gzclose(f);
  if (got < 0) throw Error(path, "header", "corrupt gzip stream: " + zmessage);
  if (static_cast<size_t>(got) < kNiftiHeaderBytes)
    throw Error(path, "header", "truncated: a NIfTI-1 header needs 348 bytes, the file " +
                                    std::string(gz ? "decompresses to " : "has ") + std::to_string(got));
  NiftiHeaderFacts facts;
  auto i32 = [&](size_t off) {
    uint32_t v;
    std::memcpy(&v, h + off, 4);
    if (facts.swap) v = __builtin_bswap32(v);
    return static_cast<int32_t>(v);
  };
  auto i16 = [&](size_t off) {
    uint16_t v;
    std::memcpy(&v, h + off, 2);
    if (facts.swap) v = __builtin_bswap16(v);
    return static_cast<int16_t>(v);
  };
  auto f32 = [&](size_t off) {
    const int32_t bits = i32(off);
    float v;
    std::memcpy(&v, &bits, 4);
    return static_cast<double>(v);
  };
  if (i32(0) != 348) {
    facts.swap = true;
    if (i32(0) != 348)
      throw Error(path, "byte 0 (sizeof_hdr)", "not a NIfTI-1 file (sizeof_hdr is not 348 in either byte order)");
  }
  if (std::memcmp(h + 344, "ni1\0", 4) == 0)
    throw Error(path, "byte 344 (magic)", "a NIfTI-1 header/image pair (magic \"ni1\") is not supported; convert to a single .nii");
  if (std::memcmp(h + 344, "n+1\0", 4) != 0)
    throw Error(path, "byte 344 (magic)", "not a NIfTI-1 file (magic is not \"n+1\")");
  const int ndim = i16(40);
  if (ndim < 1 || ndim > 7)
    throw Error(path, "byte 40 (dim[0])", "number of dimensions " + std::to_string(ndim) + " is not in 1..7");
  for (int a = 1; a <= ndim; ++a) {
    const int d = i16(40 + 2 * a);
    if (d < 1)
      throw Error(path, "byte " + std::to_string(40 + 2 * a) + " (dim[" + std::to_string(a) + "])",
                  "size " + std::to_string(d) + " is not positive");
    if (a <= 3) facts.dims[a - 1] = static_cast<uint64_t>(d);
    else if (d != 1)
      throw Error(path, "byte " + std::to_string(40 + 2 * a) + " (dim[" + std::to_string(a) + "])",
                  "a " + std::to_string(ndim) + "-D image with dim[" + std::to_string(a) + "] = " + std::to_string(d) +
                      " is not supported (need a scalar 3D volume)");
  }
  check_dims_limit(path, "byte 42 (dim[1..3])", facts.dims);
  const int datatype = i16(70);
  if (!nifti_kind(datatype, facts.kind))
    throw Error(path, "byte 70 (datatype)",
                "datatype " + std::to_string(datatype) + " not supported (uint8, uint16, float32; also int8, int16, int32, uint32, float64)");
  const int bitpix = i16(72);
  if (bitpix != static_cast<int>(8 * sample_bytes(facts.kind)))
    throw Error(path, "byte 72 (bitpix)", "bitpix " + std::to_string(bitpix) + " does not match datatype " + std::to_string(datatype));
  facts.vox_offset = f32(108);
  if (!(facts.vox_offset >= 348 && facts.vox_offset < 1e15))
    throw Error(path, "byte 108 (vox_offset)", "data offset " + std::to_string(facts.vox_offset) + " is not a byte offset >= 348");
  return facts;
}

// Decompresses until `need` bytes have come out; throws if the stream ends or breaks first.
void check_gzip_length(const std::string& path, uint64_t need) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) throw sys_error(path, "", "cannot open", errno ? errno : EIO);
  std::vector<char> buf(1 << 16);
  uint64_t got = 0;
  std::string problem;
  while (got < need) {
    const int r = gzread(f, buf.data(), static_cast<unsigned>(std::min<uint64_t>(buf.size(), need - got)));
    if (r < 0) {
      int zerr = Z_OK;
      problem = std::string("corrupt gzip stream: ") + gzerror(f, &zerr);
      break;
    }
    if (r == 0) break;
    got += static_cast<uint64_t>(r);
  }
  gzclose(f);
  if (got < need)
    throw Error(path, "data at uncompressed byte " + std::to_string(got),
                (problem.empty() ? std::string("truncated") : problem) + ": header says the data ends at uncompressed byte " +
                    std::to_string(need) + ", the stream holds " + std::to_string(got));
}

// The orientation note (VolumeInfo.orientation): the qform/sform codes and, for the transform NIfTI
// says to use (sform when its code is set, else qform), the direction of each voxel axis. volmem does not
// apply it: voxel axes i, j, k are rendered as x, y, z with the pixdim spacing.
std::string nifti_orientation(const nifti_image* nim) {
  std::string s = "NIfTI qform_code " + std::to_string(nim->qform_code) + " (" + nifti_xform_string(nim->qform_code) +
                  "), sform_code " + std::to_string(nim->sform_code) + " (" + nifti_xform_string(nim->sform_code) + ")";
  if (nim->qform_code > 0 || nim->sform_code > 0) {
    int ijk[3] = {0, 0, 0};
    nifti_mat44_to_orientation(nim->sform_code > 0 ? nim->sto_xyz : nim->qto_xyz, &ijk[0], &ijk[1], &ijk[2]);
    s += std::string("; voxel axes by the ") + (nim->sform_code > 0 ? "sform" : "qform") + ": i " +
         nifti_orientation_string(ijk[0]) + ", j " + nifti_orientation_string(ijk[1]) + ", k " +
         nifti_orientation_string(ijk[2]);
    return s + "; ignored: volmem renders voxel axes i, j, k as x, y, z (spacing from pixdim, no rotation or flip)";
  }
  return s + ": no orientation given; voxel axes i, j, k are rendered as x, y, z";
}

std::unique_ptr<VolumeSource> open_nifti(const std::string& spec, const std::string& path, bool gz) {
  const uint64_t size = checked_file_size(path);
  const NiftiHeaderFacts facts = check_nifti_header(path, gz);
  const uint64_t n = facts.dims[0] * facts.dims[1] * facts.dims[2];
  const uint64_t bytes = n * sample_bytes(facts.kind);
  if (!gz) {
    const uint64_t end = static_cast<uint64_t>(facts.vox_offset) + bytes;
    if (size < end)
      throw Error(path, "data at byte " + std::to_string(static_cast<uint64_t>(facts.vox_offset)),
                  "truncated: header says the data ends at byte " + std::to_string(end) + ", the file has " +
                      std::to_string(size) + " bytes");
  } else if (gz) {
    if (bytes / 1100 > size)
      throw Error(path, "byte 42 (dim[1..3])", "header says " + std::to_string(bytes) +
                                                   " bytes of data, impossible for a gzip stream of " + std::to_string(size) + " bytes");
    // niftilib pads a short compressed stream with zeros and only warns; check the length here.
    check_gzip_length(path, static_cast<uint64_t>(facts.vox_offset) + bytes);
  }
  std::lock_guard<std::mutex> lock(library_mutex());
  nifti_set_debug_level(0);
  nifti_image* nim = nifti_image_read(path.c_str(), 1);
  if (!nim || !nim->data) {
    if (nim) nifti_image_free(nim);
    throw Error(path, "data", std::string("niftilib could not read the image data (") +
                                  (gz ? "truncated or corrupt gzip stream" : "truncated or unreadable file") + ")");
  }
  struct Free {
    nifti_image* p;
    ~Free() { nifti_image_free(p); }
  } guard{nim};
  uint32_t dims[3] = {static_cast<uint32_t>(facts.dims[0]), static_cast<uint32_t>(facts.dims[1]),
                      static_cast<uint32_t>(facts.dims[2])};
  SampleKind kind;
  if (!nifti_kind(nim->datatype, kind) || kind != facts.kind || nim->nvox != n)
    throw Error(path, "header", "niftilib read a different image than the header describes");
  double slope = 1, inter = 0;
  if (std::isfinite(nim->scl_slope) && nim->scl_slope != 0 && std::isfinite(nim->scl_inter)) {
    slope = nim->scl_slope;
    inter = nim->scl_inter;
  }
  const double pix[3] = {nim->dx, nim->dy, nim->dz};
  double spacing[3];
  for (int a = 0; a < 3; ++a) spacing[a] = std::isfinite(pix[a]) && std::fabs(pix[a]) > 0 ? std::fabs(pix[a]) : 1;
  const bool scaled = slope != 1 || inter != 0;
  return make_volume(spec, dims, scaled ? SampleKind::kF32 : kind, quantise_samples(nim->data, n, kind, false, slope, inter),
                     spacing, nifti_orientation(nim));
}

enum class FileFormat { kRaw, kNrrd, kNifti, kNiftiGz, kDen, kUnknown };

FileFormat format_from_name(const std::string& path) {
  const std::string p = lower(path);
  if (ends_with(p, ".nii.gz")) return FileFormat::kNiftiGz;
  if (ends_with(p, ".nii")) return FileFormat::kNifti;
  if (ends_with(p, ".nrrd") || ends_with(p, ".nhdr")) return FileFormat::kNrrd;
  if (ends_with(p, ".den")) return FileFormat::kDen;
  if (ends_with(p, ".raw")) return FileFormat::kRaw;
  return FileFormat::kUnknown;
}

}  // namespace

std::string file_spec_help() {
  return "  file:PATH                 by extension: .nii .nii.gz (NIfTI-1), .nrrd .nhdr (NRRD), .den (VolPack)\n"
         "  file:PATH,dims=XxYxZ,type=uint8|uint16|float32[,endian=little|big][,header=BYTES][,spacing=XxYxZ]\n"
         "                            raw voxels, x fastest (any extension)\n"
         "  file:PATH,format=raw|nrrd|nifti|den   overrides the extension\n"
         "  (a comma in PATH is written \\, as in file:scan\\,v2.nii; \\\\ is a backslash before a comma)\n";
}

std::unique_ptr<VolumeSource> open_file_volume(const std::string& spec, const std::string& path,
                                               const SpecKeys& keys) {
  FileFormat format = format_from_name(path);
  if (const std::string* f = find_key(keys, "format")) {
    if (*f == "raw") format = FileFormat::kRaw;
    else if (*f == "nrrd") format = FileFormat::kNrrd;
    else if (*f == "nifti") format = ends_with(lower(path), ".gz") ? FileFormat::kNiftiGz : FileFormat::kNifti;
    else if (*f == "den") format = FileFormat::kDen;
    else throw Error(spec, "key 'format'", "unknown format '" + *f + "'; valid: raw, nrrd, nifti, den");
  }
  if (format == FileFormat::kUnknown && find_key(keys, "dims")) format = FileFormat::kRaw;
  switch (format) {
    case FileFormat::kRaw:
      check_keys(spec, keys, {"format", "dims", "type", "endian", "header", "spacing"}, "raw files");
      return open_raw(spec, path, keys);
    case FileFormat::kNrrd:
      check_keys(spec, keys, {"format"}, "NRRD files (dims and type come from the header)");
      return open_nrrd(spec, path);
    case FileFormat::kNifti:
    case FileFormat::kNiftiGz:
      check_keys(spec, keys, {"format"}, "NIfTI files (dims and type come from the header)");
      return open_nifti(spec, path, format == FileFormat::kNiftiGz);
    case FileFormat::kDen:
      check_keys(spec, keys, {"format"}, "VolPack .den files (dims come from the header)");
      return open_den(spec, path);
    case FileFormat::kUnknown: break;
  }
  throw Error(path, "", "unknown volume file type; use .nii, .nii.gz, .nrrd, .nhdr, .den, give format=raw|nrrd|nifti|den, "
                        "or give dims=XxYxZ,type=uint8|uint16|float32 for raw data");
}

}  // namespace volmem::detail
