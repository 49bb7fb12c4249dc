// Volume specs, quantisation and in-memory volumes (volume.h). File readers live in volume_files.cpp,
// procedural volumes in procedural.cpp.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>
#include <bit>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <xxhash.h>

#include "did_you_mean.h"
#include "status.h"
#include "volume_internal.h"

namespace volmem {

const char* voxel_type_name(VoxelType t) {
  switch (t) {
    case VoxelType::kUint8: return "uint8";
    case VoxelType::kUint16: return "uint16";
    case VoxelType::kFloat32: return "float32";
  }
  return "unknown";
}

uint16_t quantise_value(double v, double lo, double hi) {
  if (std::isnan(v)) return 0;
  // Halving first keeps hi - lo finite for ranges near the double limit (float64 data of +-1e308).
  const double span = hi - lo;
  const double scaled = std::isfinite(span) ? (v - lo) / span * 65535.0 : (v * 0.5 - lo * 0.5) / (hi * 0.5 - lo * 0.5) * 65535.0;
  if (!(scaled > 0)) return 0;  // also catches -Inf
  if (scaled >= 65535.0) return 65535;
  return static_cast<uint16_t>(std::lround(scaled));
}

namespace detail {

namespace {

std::string join(const std::vector<std::string>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : ", ") + i;
  return s;
}

}  // namespace

const std::string* find_key(const SpecKeys& keys, const std::string& name) {
  for (const auto& [k, v] : keys)
    if (k == name) return &v;
  return nullptr;
}

void check_keys(const std::string& spec, const SpecKeys& keys, const std::vector<std::string>& valid,
                const std::string& what) {
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string& k = keys[i].first;
    if (std::find(valid.begin(), valid.end(), k) == valid.end())
      throw Error(spec, "key '" + k + "'",
                  "unknown key for " + what + did_you_mean(k, valid) +
                      "; valid keys: " + (valid.empty() ? "(none)" : join(valid)));
    for (size_t j = 0; j < i; ++j)
      if (keys[j].first == k) throw Error(spec, "key '" + k + "'", "given twice");
  }
}

uint64_t parse_uint(const std::string& spec, const std::string& key, const std::string& text, uint64_t lo,
                    uint64_t hi) {
  uint64_t v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || p != end)
    throw Error(spec, "key '" + key + "'", "'" + text + "' is not a non-negative integer");
  if (v < lo || v > hi)
    throw Error(spec, "key '" + key + "'",
                text + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

double parse_double(const std::string& spec, const std::string& key, const std::string& text) {
  double v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || p != end || !std::isfinite(v))
    throw Error(spec, "key '" + key + "'", "'" + text + "' is not a finite number");
  return v;
}

void parse_dims(const std::string& spec, const std::string& key, const std::string& text, uint32_t dims[3]) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (;;) {
    size_t x = text.find('x', start);
    parts.push_back(text.substr(start, x == std::string::npos ? std::string::npos : x - start));
    if (x == std::string::npos) break;
    start = x + 1;
  }
  if (parts.size() == 1 && key == "size") parts = {parts[0], parts[0], parts[0]};
  if (parts.size() != 3)
    throw Error(spec, "key '" + key + "'", "'" + text + "' is not of the form XxYxZ (for example 64x64x32)");
  for (int a = 0; a < 3; ++a) dims[a] = static_cast<uint32_t>(parse_uint(spec, key, parts[a], 1, 65535));
}

void check_box(const VolumeInfo& info, uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy,
               uint32_t sz) {
  const uint32_t o[3] = {x0, y0, z0}, s[3] = {sx, sy, sz};
  for (int a = 0; a < 3; ++a)
    if (uint64_t{o[a]} + s[a] > info.dims[a])
      throw Error(info.spec, "read_box",
                  "box [" + std::to_string(o[a]) + ", " + std::to_string(uint64_t{o[a]} + s[a]) + ") on axis " +
                      std::to_string(a) + " lies outside the volume (size " + std::to_string(info.dims[a]) + ")");
}

MemoryVolume::MemoryVolume(VolumeInfo info, std::vector<uint16_t> voxels)
    : info_(std::move(info)), voxels_(std::move(voxels)) {}

void MemoryVolume::read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                            uint16_t* out) const {
  check_box(info_, x0, y0, z0, sx, sy, sz);
  const uint64_t nx = info_.dims[0], ny = info_.dims[1];
  for (uint32_t z = 0; z < sz; ++z)
    for (uint32_t y = 0; y < sy; ++y) {
      const uint16_t* row = voxels_.data() + ((uint64_t{z0} + z) * ny + (y0 + y)) * nx + x0;
      std::memcpy(out, row, size_t{sx} * sizeof(uint16_t));
      out += sx;
    }
}

size_t sample_bytes(SampleKind k) {
  switch (k) {
    case SampleKind::kU8: case SampleKind::kI8: return 1;
    case SampleKind::kU16: case SampleKind::kI16: return 2;
    case SampleKind::kU32: case SampleKind::kI32: case SampleKind::kF32: return 4;
    case SampleKind::kF64: return 8;
  }
  return 1;
}

VoxelType voxel_type_of(SampleKind k) {
  switch (k) {
    case SampleKind::kU8: return VoxelType::kUint8;
    case SampleKind::kU16: return VoxelType::kUint16;
    default: return VoxelType::kFloat32;  // every other kind is converted through floating point
  }
}

namespace {

inline uint8_t swap_bytes(uint8_t v) { return v; }
inline uint16_t swap_bytes(uint16_t v) { return __builtin_bswap16(v); }
inline uint32_t swap_bytes(uint32_t v) { return __builtin_bswap32(v); }
inline uint64_t swap_bytes(uint64_t v) { return __builtin_bswap64(v); }

template <class T>
T load_sample(const unsigned char* p, bool swap) {
  using U = std::conditional_t<sizeof(T) == 1, uint8_t,
            std::conditional_t<sizeof(T) == 2, uint16_t, std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>;
  U bits;
  std::memcpy(&bits, p, sizeof(U));
  if (swap) bits = swap_bytes(bits);
  T v;
  std::memcpy(&v, &bits, sizeof(T));
  return v;
}

// Two passes: the finite range, then the quantisation (values are re-decoded, not stored as double, so
// a big float volume needs no extra 8 bytes per voxel).
template <class T>
Quantised quantise_typed(const unsigned char* data, size_t n, bool swap, double slope, double inter,
                         bool fixed_uint8_range) {
  Quantised q;
  auto value = [&](size_t i) { return static_cast<double>(load_sample<T>(data + i * sizeof(T), swap)) * slope + inter; };
  if (fixed_uint8_range) {
    q.lo = 0;
    q.hi = 255;
  } else {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (size_t i = 0; i < n; ++i) {
      const double v = value(i);
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (!(lo <= hi)) lo = 0, hi = 1;  // no finite value at all
    if (hi == lo) hi = lo + 1;        // constant volume: every voxel quantises to 0
    if (hi == lo) hi = lo + std::fabs(lo) * 1e-6;  // |lo| > 2^53: lo + 1 == lo
    q.lo = lo;
    q.hi = hi;
  }
  q.voxels.resize(n);
  for (size_t i = 0; i < n; ++i) q.voxels[i] = quantise_value(value(i), q.lo, q.hi);
  return q;
}

}  // namespace

Quantised quantise_samples(const void* data, size_t n, SampleKind k, bool swap, double slope, double inter) {
  const auto* p = static_cast<const unsigned char*>(data);
  const bool unscaled = slope == 1 && inter == 0;
  switch (k) {
    case SampleKind::kU8: return quantise_typed<uint8_t>(p, n, false, slope, inter, unscaled);
    case SampleKind::kI8: return quantise_typed<int8_t>(p, n, false, slope, inter, false);
    case SampleKind::kU16: return quantise_typed<uint16_t>(p, n, swap, slope, inter, false);
    case SampleKind::kI16: return quantise_typed<int16_t>(p, n, swap, slope, inter, false);
    case SampleKind::kU32: return quantise_typed<uint32_t>(p, n, swap, slope, inter, false);
    case SampleKind::kI32: return quantise_typed<int32_t>(p, n, swap, slope, inter, false);
    case SampleKind::kF32: return quantise_typed<float>(p, n, swap, slope, inter, false);
    case SampleKind::kF64: return quantise_typed<double>(p, n, swap, slope, inter, false);
  }
  return {};
}

}  // namespace detail

namespace {

// Splits "kind:k=v,k=v" (or "file:PATH,k=v") at the commas that are not escaped. A backslash escapes
// the next comma or backslash ("\," is a comma, "\\" a backslash, inside the path or a value), so a
// path with commas is expressible: file:scan\,v2.nii,format=nifti opens "scan,v2.nii". A backslash
// before any other character is kept as it is (paths with backslashes keep working).
void split_spec(const std::string& spec, std::string& kind, std::string& head, detail::SpecKeys& keys) {
  const size_t colon = spec.find(':');
  kind = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? std::string() : spec.substr(colon + 1);
  std::vector<std::string> items(1);
  for (size_t i = 0; i < rest.size(); ++i) {
    const char c = rest[i];
    if (c == '\\' && i + 1 < rest.size() && (rest[i + 1] == ',' || rest[i + 1] == '\\')) {
      items.back() += rest[++i];
    } else if (c == ',') {
      items.emplace_back();
    } else {
      items.back() += c;
    }
  }
  bool first = true;
  for (const std::string& item : items) {
    if (first && kind == "file") {
      head = item;
      first = false;
      continue;
    }
    first = false;
    if (item.empty()) {
      if (rest.empty()) break;
      throw Error(spec, "", "empty item in the key list (stray comma? a comma in a path is written \\,)");
    }
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw Error(spec, "'" + item + "'", "expected key=value (a comma in a path is written \\,)");
    keys.emplace_back(item.substr(0, eq), item.substr(eq + 1));
  }
}

// The problem line for a spec whose kind is not known: the closest kind, and for a bare file name
// ("brainsmall.den", no "file:") the spec that opens it.
std::string unknown_kind_problem(const std::string& spec, const std::string& kind) {
  std::vector<std::string> kinds = detail::procedural_kinds();
  kinds.insert(kinds.begin(), "file");
  std::string hint;
  if (spec.find(':') == std::string::npos && (spec.find('.') != std::string::npos || spec.find('/') != std::string::npos))
    hint = " (a volume file is given as file:" + spec + ")";
  else
    hint = did_you_mean(kind, kinds);
  return "unknown volume kind" + hint +
         "; valid kinds and keys: file:PATH (format, dims, type, endian, header, spacing), " +
         detail::procedural_kinds_and_keys();
}

}  // namespace

SpecKeyList parse_spec_keys(const std::string& spec) {
  std::string kind, head;
  detail::SpecKeys keys;
  split_spec(spec, kind, head, keys);
  return keys;
}

void check_spec_keys(const std::string& spec, const SpecKeyList& keys, const std::vector<std::string>& valid,
                     const std::string& what) {
  detail::check_keys(spec, keys, valid, what);
}

std::string volume_spec_help() {
  return "volume specs (kind:key=value,...):\n" + detail::file_spec_help() + detail::procedural_spec_help();
}

std::unique_ptr<VolumeSource> open_volume(const std::string& spec) {
  std::string kind, head;
  detail::SpecKeys keys;
  if (spec.empty())
    throw Error("", "volume spec", "empty; give file:PATH[,key=value...] or one of " + detail::procedural_kinds_and_keys());
  split_spec(spec, kind, head, keys);
  if (kind == "file") {
    if (head.empty()) throw Error(spec, "", "file: needs a path (file:PATH[,key=value...])");
    return detail::open_file_volume(spec, head, keys);
  }
  if (auto v = detail::open_procedural_volume(spec, kind, keys)) return v;
  throw Error(spec, "kind '" + kind + "'", unknown_kind_problem(spec, kind));
}

std::string volume_spec_file_path(const std::string& spec) {
  if (spec.rfind("file:", 0) != 0) return "";
  std::string path;
  for (size_t i = 5; i < spec.size(); ++i) {
    if (spec[i] == '\\' && i + 1 < spec.size() && (spec[i + 1] == ',' || spec[i + 1] == '\\')) {
      path += spec[++i];
    } else if (spec[i] == ',') {
      break;
    } else {
      path += spec[i];
    }
  }
  return path;
}

std::string resolve_volume_spec(const std::string& spec) {
  const std::string path = volume_spec_file_path(spec);
  if (path.empty() || path.front() == '/') return spec;
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(path, ec);
  if (ec) return spec;
  // Every comma and backslash escaped, so the path reads back exactly (split_spec's rule).
  std::string escaped;
  for (const char c : absolute.lexically_normal().string()) {
    if (c == ',' || c == '\\') escaped += '\\';
    escaped += c;
  }
  size_t keys = 5;  // the key list after the path, as typed (its first unescaped comma on)
  for (; keys < spec.size() && spec[keys] != ','; ++keys)
    if (spec[keys] == '\\' && keys + 1 < spec.size() && (spec[keys + 1] == ',' || spec[keys + 1] == '\\')) ++keys;
  return "file:" + escaped + spec.substr(keys);
}

std::vector<uint16_t> materialise(const VolumeSource& v, uint64_t max_voxels) {
  const VolumeInfo& info = v.info();
  const uint64_t n = uint64_t{info.dims[0]} * info.dims[1] * info.dims[2];
  if (n > max_voxels)
    throw Error(info.spec, "materialise",
                std::to_string(n) + " voxels exceed the limit of " + std::to_string(max_voxels) +
                    " for an in-memory copy");
  std::vector<uint16_t> out(n);
  const uint64_t slice = uint64_t{info.dims[0]} * info.dims[1];
  for (uint32_t z = 0; z < info.dims[2]; ++z)  // slice by slice keeps procedural boxes moderate
    v.read_box(0, 0, z, info.dims[0], info.dims[1], 1, out.data() + z * slice);
  return out;
}

uint64_t volume_content_hash(const VolumeSource& v) {
  const VolumeInfo& info = v.info();
  uint64_t h = 0;
  if (info.procedural) {
    char tail[160];
    std::snprintf(tail, sizeof tail, "\ndims=%ux%ux%u\nlo=%.17g\nhi=%.17g\n", info.dims[0], info.dims[1], info.dims[2],
                  info.value_lo, info.value_hi);
    const std::string text = "procedural\n" + info.spec + tail;
    h = XXH3_64bits(text.data(), text.size());
  } else {
    XXH3_state_t* st = XXH3_createState();
    if (!st) throw std::bad_alloc();
    XXH3_64bits_reset(st);
    const uint64_t slice = uint64_t{info.dims[0]} * info.dims[1];
    // slabs of about 8 MiB
    const uint32_t step = uint32_t(std::max<uint64_t>(1, std::min<uint64_t>(info.dims[2], (uint64_t{4} << 20) / std::max<uint64_t>(slice, 1))));
    std::vector<uint16_t> buf(slice * step);
    for (uint32_t z = 0; z < info.dims[2]; z += step) {
      const uint32_t sz = std::min(step, info.dims[2] - z);
      v.read_box(0, 0, z, info.dims[0], info.dims[1], sz, buf.data());
      if constexpr (std::endian::native == std::endian::big)
        for (uint64_t i = 0; i < slice * sz; ++i) buf[i] = uint16_t((buf[i] >> 8) | (buf[i] << 8));
      XXH3_64bits_update(st, buf.data(), slice * sz * sizeof(uint16_t));
    }
    h = XXH3_64bits_digest(st);
    XXH3_freeState(st);
  }
  return h ? h : 1;
}

}  // namespace volmem
