// Private to the formats library. FORMAT.md §5 (payloads are ordinary protobuf wire format): the
// hand-written protobuf wire primitives that trace_codec.cpp builds the two stream codecs on. Apart
// from the codecs because it knows nothing of traces (varints, tags, packed columns), and header-only
// because its loops run per value on the hot path and must inline into the codecs.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace volmem::trace_detail {

// The two stream messages are the bulk of a trace (tens of millions of values per frame), so they are
// encoded and decoded directly in protobuf wire format, column by column, straight between the
// FrameTrace arrays and the chunk bytes: no intermediate RepeatedField (which would double the memory
// touched and regrow while parsing). The bytes are ordinary protobuf: SubcubeStream / VoxelStream of
// trace.proto, packed fields in field-number order, readable by any protobuf library. The decoder
// also accepts unpacked repeated fields and skips unknown fields, as protobuf requires.
namespace wire {

constexpr int kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kFixed32 = 5;

// Writes v's varint at p (at most 10 bytes); returns the end. The one byte loop of the encoders below.
inline char* write_varint(char* p, uint64_t v) {
  while (v >= 0x80) {
    *p++ = char(uint8_t(v) | 0x80);
    v >>= 7;
  }
  *p++ = char(uint8_t(v));
  return p;
}
inline void put_varint(std::string& out, uint64_t v) {
  if (v < 0x80) {  // most deltas of the streams: one byte
    out.push_back(char(v));
    return;
  }
  char buf[10];
  out.append(buf, size_t(write_varint(buf, v) - buf));
}
inline uint64_t zigzag64(int64_t v) { return (uint64_t(v) << 1) ^ uint64_t(v >> 63); }
inline int64_t unzigzag64(uint64_t z) { return int64_t(z >> 1) ^ -int64_t(z & 1); }

inline int varint_size(uint64_t v) {
  int n = 1;
  while (v >= 0x80) v >>= 7, ++n;
  return n;
}

// Appends varints to a string through a small staging buffer: put_varint on the string itself pays a
// capacity check, a size update and a terminator store per value, with the string's fields reloaded
// after every store (they may alias the bytes written). The owner calls flush() when done.
class VarintWriter {
 public:
  explicit VarintWriter(std::string& out) : out_(out) {}
  VarintWriter(const VarintWriter&) = delete;
  VarintWriter& operator=(const VarintWriter&) = delete;
  void put(uint64_t v) {
    if (p_ > buf_ + kBuf - 10) [[unlikely]] flush();
    p_ = write_varint(p_, v);
  }
  void flush() {
    out_.append(buf_, size_t(p_ - buf_));
    p_ = buf_;
  }

 private:
  static constexpr size_t kBuf = 8192;
  std::string& out_;
  char buf_[kBuf];
  char* p_ = buf_;
};

// Builds one message: scalar fields and packed columns, each column's values written straight into the
// message after room for its tag and length, which are filled in when the column ends.
class Encoder {
 public:
  explicit Encoder(std::string& out) : out_(out) { out_.clear(); }
  void scalar(int field, uint64_t v) {
    put_varint(out_, uint64_t(field) << 3 | kVarint);
    put_varint(out_, v);
  }
  // One packed column: fill(VarintWriter&) appends its values. No separate column buffer: the message
  // buffer is the caller's, reused from frame to frame, while a fresh buffer would grow (and page-fault)
  // anew for each 512^3 frame's column of hundreds of MB. The values go behind a gap sized for the tag
  // and a length of 2 MiB..256 MiB (the columns that matter), so a big column is not moved when its
  // prefix is written; a column whose prefix has another size slides by the difference.
  template <class Fill>
  void column(int field, Fill&& fill) {
    const uint64_t tag = uint64_t(field) << 3 | kLengthDelimited;
    const size_t gap = size_t(varint_size(tag)) + kGuessedLengthBytes;
    const size_t gap_begin = out_.size();
    out_.append(gap, '\0');
    VarintWriter w(out_);
    fill(w);
    w.flush();
    const size_t length = out_.size() - gap_begin - gap;
    if (length == 0) {  // an empty repeated field is absent on the wire
      out_.resize(gap_begin);
      return;
    }
    char prefix[20];
    const size_t n = size_t(write_varint(write_varint(prefix, tag), uint64_t(length)) - prefix);
    if (n != gap) out_.replace(gap_begin, gap, prefix, n);  // slides the column by n - gap
    else out_.replace(gap_begin, n, prefix, n);             // same size: overwrites the gap in place
  }
  // A packed column whose values were encoded elsewhere (compute_encoded_need_lists), as column() would
  // write it: tag, length, the values; absent when empty.
  void encoded_column(int field, const std::string& values) {
    if (values.empty()) return;
    put_varint(out_, uint64_t(field) << 3 | kLengthDelimited);
    put_varint(out_, values.size());
    out_.append(values);
  }

 private:
  static constexpr size_t kGuessedLengthBytes = 4;  // varint_size of 2^21..2^28-1
  std::string& out_;
};

// The exact length of the message Encoder would build, from the same scalar()/column() calls (the
// column fills run with a writer that only counts), and each column's length: StreamEncoder writes the
// same message from them without holding it.
class SizingEncoder {
 public:
  void scalar(int field, uint64_t v) { bytes_ += uint64_t(varint_size(uint64_t(field) << 3 | kVarint) + varint_size(v)); }
  struct Column {
    uint64_t bytes = 0;
    void put(uint64_t v) { bytes += uint64_t(varint_size(v)); }  // the loop: most values take one byte
  };
  template <class Fill>
  void column(int field, Fill&& fill) {
    Column c;
    fill(c);
    columns_.push_back(c.bytes);
    if (c.bytes) bytes_ += uint64_t(varint_size(uint64_t(field) << 3 | kLengthDelimited) + varint_size(c.bytes)) + c.bytes;
  }
  uint64_t bytes() const { return bytes_; }
  const std::vector<uint64_t>& column_bytes() const { return columns_; }

 private:
  uint64_t bytes_ = 0;
  std::vector<uint64_t> columns_;
};

// Writes the message Encoder would build, byte for byte, to sink(bytes, n) as it goes, through a 64 KiB
// buffer instead of the whole message (~170 MB for a 512^3 frame's sub-cube stream): each column's
// length comes from a SizingEncoder run of the same calls (column_bytes, in call order).
class StreamEncoder {
 public:
  static constexpr size_t kBufferBytes = 64 << 10;
  using Sink = std::function<void(const char*, size_t)>;
  StreamEncoder(Sink sink, std::vector<uint64_t> column_bytes)
      : sink_(std::move(sink)), column_bytes_(std::move(column_bytes)), buf_(std::make_unique<char[]>(kBufferBytes)) {}
  void scalar(int field, uint64_t v) {
    put_raw(uint64_t(field) << 3 | kVarint);
    put_raw(v);
  }
  // The values of one column: put() as VarintWriter's.
  class Column {
   public:
    explicit Column(StreamEncoder& e) : e_(e) {}
    void put(uint64_t v) { e_.put_raw(v); }

   private:
    StreamEncoder& e_;
  };
  template <class Fill>
  void column(int field, Fill&& fill) {
    if (next_ >= column_bytes_.size()) throw std::logic_error("StreamEncoder: more columns than sized");
    const uint64_t length = column_bytes_[next_++];
    if (length) {
      put_raw(uint64_t(field) << 3 | kLengthDelimited);
      put_raw(length);
    }
    const uint64_t start = bytes_ + p_;
    Column c(*this);
    fill(c);
    if (bytes_ + p_ - start != length) throw std::logic_error("StreamEncoder: a column's values differ from its sizing run");
  }
  // Hands the rest of the buffer to the sink; returns the message's length.
  uint64_t finish() {
    flush();
    return bytes_;
  }

 private:
  void put_raw(uint64_t v) {
    if (p_ > kBufferBytes - 10) [[unlikely]] flush();
    p_ = size_t(write_varint(buf_.get() + p_, v) - buf_.get());
  }
  void flush() {
    if (!p_) return;
    bytes_ += p_;
    sink_(buf_.get(), p_);
    p_ = 0;
  }
  Sink sink_;
  std::vector<uint64_t> column_bytes_;
  std::unique_ptr<char[]> buf_;
  size_t p_ = 0, next_ = 0;
  uint64_t bytes_ = 0;
};

// Byte ranges holding a column's varints (one per packed occurrence or unpacked value, in order).
struct Column {
  std::vector<std::pair<const uint8_t*, const uint8_t*>> parts;
  uint64_t count = 0;  // number of varints
};

// Iterates the varints of a column; the column was checked well-formed by Message::parse.
class ColumnReader {
 public:
  explicit ColumnReader(const Column& c) : c_(c) { next_part(); }
  uint64_t next() {
    while (p_ == end_) {
      ++part_;
      next_part();
    }
    uint64_t v = 0;
    int shift = 0;
    uint8_t b;
    do {
      b = *p_++;
      if (shift < 64) v |= uint64_t(b & 0x7f) << shift;
      shift += 7;
    } while (b & 0x80);
    return v;
  }

 private:
  void next_part() {
    if (part_ < c_.parts.size()) {
      p_ = c_.parts[part_].first;
      end_ = c_.parts[part_].second;
    } else {
      p_ = end_ = nullptr;
    }
  }
  const Column& c_;
  size_t part_ = 0;
  const uint8_t* p_ = nullptr;
  const uint8_t* end_ = nullptr;
};

// One parsed message: scalar fields 1..2 and repeated varint columns 3..kMaxField.
struct Message {
  static constexpr int kMaxField = 13;
  uint64_t scalar[3] = {0, 0, 0};
  Column column[kMaxField + 1];

  // Problems are reported as StreamProblem(kind, ...) by the caller's wrapper.
  const char* parse(const uint8_t* p, const uint8_t* end) {
    while (p < end) {
      uint64_t tag;
      if (!read_varint(p, end, &tag)) return "malformed field tag";
      const uint64_t field = tag >> 3;
      const int type = int(tag & 7);
      if (field == 0) return "malformed field tag";
      if (type == kVarint) {
        const uint8_t* start = p;
        uint64_t v;
        if (!read_varint(p, end, &v)) return "malformed varint";
        if (field <= 2) scalar[field] = v;
        else if (field <= kMaxField) add(field, start, p, 1);
      } else if (type == kLengthDelimited) {
        uint64_t len;
        if (!read_varint(p, end, &len) || len > uint64_t(end - p)) return "malformed length";
        if (field >= 3 && field <= kMaxField) {
          // a packed run of varints: count them, and make sure the last one ends inside
          uint64_t n = 0;
          for (const uint8_t* q = p; q < p + len; ++q) n += (*q & 0x80) == 0;
          if (len && (p[len - 1] & 0x80)) return "malformed packed field";
          add(field, p, p + len, n);
        }
        p += len;
      } else if (type == kFixed64) {
        if (end - p < 8) return "truncated fixed64 field";
        p += 8;
      } else if (type == kFixed32) {
        if (end - p < 4) return "truncated fixed32 field";
        p += 4;
      } else {
        return "unsupported wire type";
      }
    }
    return nullptr;
  }

 private:
  static bool read_varint(const uint8_t*& p, const uint8_t* end, uint64_t* v) {
    uint64_t r = 0;
    for (int shift = 0; shift < 70 && p < end; shift += 7) {
      const uint8_t b = *p++;
      if (shift < 64) r |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) {
        *v = r;
        return true;
      }
    }
    return false;
  }
  void add(uint64_t field, const uint8_t* b, const uint8_t* e, uint64_t n) {
    if (n == 0) return;
    column[field].parts.emplace_back(b, e);
    column[field].count += n;
  }
};

}  // namespace wire

}  // namespace volmem::trace_detail
