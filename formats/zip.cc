#include "formats/zip.h"

#include "formats/input_limits.h"

#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "core/error.h"

namespace dsag::formats {
namespace {

using core::InputError;

constexpr uint32_t kLocalSig = 0x04034b50;
constexpr uint32_t kCentralSig = 0x02014b50;
constexpr uint32_t kEocdSig = 0x06054b50;
constexpr uint32_t kEocd64Sig = 0x06064b50;
constexpr uint32_t kEocd64LocatorSig = 0x07064b50;
constexpr size_t kLocalSize = 30;
constexpr size_t kCentralSize = 46;
constexpr size_t kEocdSize = 22;
constexpr size_t kEocd64Size = 56;
constexpr size_t kEocd64LocatorSize = 20;
constexpr uint16_t kZip64ExtraId = 0x0001;
constexpr uint32_t kMax32 = 0xffffffffu;
constexpr uint16_t kMax16 = 0xffff;
// zlib counts in uInt (32 bits): feed it at most this much per call.
constexpr size_t kZlibChunk = size_t{1} << 30;

uint16_t Le16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t Le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
uint64_t Le64(const uint8_t* p) {
  return static_cast<uint64_t>(Le32(p)) | (static_cast<uint64_t>(Le32(p + 4)) << 32);
}

std::string Hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", v);
  return buf;
}

// Printable rendering of a member name for error messages.
std::string Printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s.substr(0, 80)) {
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  if (s.size() > 80) out += "...";
  return out;
}

// ZIP64 extended information: the 64-bit values of exactly those fields whose
// 32-bit slot holds the 0xFFFFFFFF sentinel, in a fixed order.
void ApplyZip64Extra(const uint8_t* extra, size_t extra_len, bool need_usize, bool need_csize,
                     bool need_offset, uint64_t* usize, uint64_t* csize, uint64_t* offset,
                     const std::string& source, const std::string& field) {
  size_t pos = 0;
  bool found = false;
  while (pos + 4 <= extra_len) {
    const uint16_t id = Le16(extra + pos);
    const uint16_t len = Le16(extra + pos + 2);
    if (len > extra_len - pos - 4) {
      throw InputError(source, field,
                       "extra field " + Hex32(id) + " declares " + std::to_string(len) +
                           " bytes, only " + std::to_string(extra_len - pos - 4) + " left");
    }
    if (id == kZip64ExtraId) {
      found = true;
      const uint8_t* p = extra + pos + 4;
      size_t left = len;
      auto take = [&](uint64_t* value, const char* what) {
        if (left < 8) {
          throw InputError(source, field,
                           std::string("ZIP64 extra field too short for the ") + what);
        }
        *value = Le64(p);
        p += 8;
        left -= 8;
      };
      if (need_usize) take(usize, "uncompressed size");
      if (need_csize) take(csize, "compressed size");
      if (need_offset) take(offset, "local header offset");
      return;
    }
    pos += 4 + size_t{len};
  }
  if (!found && (need_usize || need_csize || need_offset)) {
    throw InputError(source, field,
                     "a size or offset is 0xFFFFFFFF but there is no ZIP64 extra field");
  }
}

}  // namespace

std::string ZipReadOptions::Check() const {
  if (max_member_bytes == 0 || max_member_bytes > kZipMaxMemberBytes) {
    return "max_member_bytes must be in [1, " + std::to_string(kZipMaxMemberBytes) + "], got " +
           std::to_string(max_member_bytes);
  }
  return "";
}

std::string ZipWriteOptions::Check() const {
  if (level < 1 || level > 9) return "level must be in [1, 9], got " + std::to_string(level);
  return "";
}

uint32_t Crc32(const uint8_t* bytes, size_t size) {
  if (size == 0) return 0;
  return static_cast<uint32_t>(crc32_z(0, bytes, size));
}

ZipReader::ZipReader(const uint8_t* bytes, size_t size, std::string source,
                     const ZipReadOptions& options)
    : bytes_(bytes), size_(size), source_(std::move(source)), options_(options) {
  const std::string reason = options_.Check();
  if (!reason.empty()) throw std::invalid_argument("ZipReadOptions: " + reason);
  ReadCentralDirectory();
}

void ZipReader::ReadCentralDirectory() {
  if (size_ < kEocdSize) {
    throw InputError(source_, "end of central directory",
                     "file has " + std::to_string(size_) + " bytes, a zip needs at least " +
                         std::to_string(kEocdSize));
  }
  const uint32_t magic = Le32(bytes_);
  if (magic != kLocalSig && magic != kEocdSig) {
    throw InputError(source_, "magic",
                     "expected a zip archive (PK\\x03\\x04), found " + Hex32(magic));
  }
  // The record sits at the end, followed only by its comment (at most 65535 bytes).
  size_t eocd = std::numeric_limits<size_t>::max();
  const size_t lowest = size_ - kEocdSize > kMax16 ? size_ - kEocdSize - kMax16 : 0;
  for (size_t pos = size_ - kEocdSize + 1; pos-- > lowest;) {
    if (Le32(bytes_ + pos) == kEocdSig && pos + kEocdSize + Le16(bytes_ + pos + 20) <= size_) {
      eocd = pos;
      break;
    }
  }
  if (eocd == std::numeric_limits<size_t>::max()) {
    throw InputError(source_, "end of central directory",
                     "record not found (truncated or not a zip archive)");
  }
  const uint8_t* e = bytes_ + eocd;
  const uint16_t disk = Le16(e + 4), cd_disk = Le16(e + 6);
  uint64_t disk_entries = Le16(e + 8), num_entries = Le16(e + 10);
  uint64_t cd_size = Le32(e + 12), cd_offset = Le32(e + 16);
  // Where the central directory must end: the first record after it.
  uint64_t cd_limit = eocd;

  const bool has_locator =
      eocd >= kEocd64LocatorSize && Le32(bytes_ + eocd - kEocd64LocatorSize) == kEocd64LocatorSig;
  if (has_locator) {
    const size_t locator = eocd - kEocd64LocatorSize;
    const uint8_t* l = bytes_ + locator;
    const uint64_t eocd64 = Le64(l + 8);
    if (Le32(l + 4) != 0 || Le32(l + 16) > 1) {
      throw InputError(source_, "ZIP64 end of central directory locator",
                       "multi-disk archives are not supported");
    }
    if (locator < kEocd64Size || eocd64 > locator - kEocd64Size) {
      throw InputError(source_, "ZIP64 end of central directory locator",
                       "record offset " + std::to_string(eocd64) +
                           " is not before the locator at " + std::to_string(locator));
    }
    const uint8_t* r = bytes_ + eocd64;
    if (Le32(r) != kEocd64Sig) {
      throw InputError(source_, "ZIP64 end of central directory",
                       "expected signature " + Hex32(kEocd64Sig) + ", found " + Hex32(Le32(r)));
    }
    if (Le32(r + 16) != 0 || Le32(r + 20) != 0) {
      throw InputError(source_, "ZIP64 end of central directory",
                       "multi-disk archives are not supported");
    }
    disk_entries = Le64(r + 24);
    num_entries = Le64(r + 32);
    cd_size = Le64(r + 40);
    cd_offset = Le64(r + 48);
    cd_limit = eocd64;
  } else {
    if (disk != 0 || cd_disk != 0) {
      throw InputError(source_, "end of central directory",
                       "multi-disk archives are not supported (disk " + std::to_string(disk) + ")");
    }
    if (num_entries == kMax16 || cd_size == kMax32 || cd_offset == kMax32) {
      throw InputError(source_, "end of central directory",
                       "ZIP64 sentinel values but no ZIP64 end of central directory locator");
    }
  }
  if (disk_entries != num_entries) {
    throw InputError(source_, "end of central directory",
                     "entries on this disk (" + std::to_string(disk_entries) +
                         ") differ from the total (" + std::to_string(num_entries) +
                         "): multi-disk archives are not supported");
  }
  if (cd_offset > cd_limit || cd_size > cd_limit - cd_offset) {
    throw InputError(source_, "central directory",
                     "offset " + std::to_string(cd_offset) + " + size " + std::to_string(cd_size) +
                         " runs past its end record at " + std::to_string(cd_limit));
  }
  if (num_entries > cd_size / kCentralSize) {
    throw InputError(source_, "central directory",
                     std::to_string(num_entries) + " entries cannot fit in " +
                         std::to_string(cd_size) + " bytes (46 bytes each at least)");
  }

  entries_.reserve(static_cast<size_t>(num_entries));
  const uint8_t* cd = bytes_ + cd_offset;
  size_t pos = 0;
  for (uint64_t i = 0; i < num_entries; ++i) {
    const std::string field = "central directory entry " + std::to_string(i);
    if (cd_size - pos < kCentralSize) {
      throw InputError(source_, field, "truncated: runs past the central directory");
    }
    const uint8_t* c = cd + pos;
    if (Le32(c) != kCentralSig) {
      throw InputError(source_, field,
                       "expected signature " + Hex32(kCentralSig) + ", found " + Hex32(Le32(c)));
    }
    const uint16_t flags = Le16(c + 8);
    ZipEntry entry;
    entry.method = Le16(c + 10);
    entry.crc32 = Le32(c + 16);
    const uint32_t csize32 = Le32(c + 20), usize32 = Le32(c + 24);
    const size_t name_len = Le16(c + 28), extra_len = Le16(c + 30), comment_len = Le16(c + 32);
    const uint16_t start_disk = Le16(c + 34);
    const uint32_t offset32 = Le32(c + 42);
    const size_t variable = name_len + extra_len + comment_len;
    if (variable > cd_size - pos - kCentralSize) {
      throw InputError(source_, field,
                       "name, extra and comment (" + std::to_string(variable) +
                           " bytes) run past the central directory");
    }
    entry.name.assign(reinterpret_cast<const char*>(c + kCentralSize), name_len);
    const std::string member_field = field + " (" + Printable(entry.name) + ")";
    entry.compressed_size = csize32;
    entry.uncompressed_size = usize32;
    entry.local_header_offset = offset32;
    ApplyZip64Extra(c + kCentralSize + name_len, extra_len, usize32 == kMax32, csize32 == kMax32,
                    offset32 == kMax32, &entry.uncompressed_size, &entry.compressed_size,
                    &entry.local_header_offset, source_, member_field);
    pos += kCentralSize + variable;

    if (flags & 0x0001) {
      throw InputError(source_, member_field, "encrypted members are not supported");
    }
    if (start_disk != 0 && start_disk != kMax16) {
      throw InputError(source_, member_field, "multi-disk archives are not supported");
    }
    if (entry.method != kZipStored && entry.method != kZipDeflated) {
      throw InputError(source_, member_field,
                       "compression method " + std::to_string(entry.method) +
                           " is not supported (expected 0 STORED or 8 DEFLATED)");
    }
    if (entry.method == kZipStored && entry.compressed_size != entry.uncompressed_size) {
      throw InputError(source_, member_field,
                       "STORED member with compressed size " +
                           std::to_string(entry.compressed_size) + " != uncompressed size " +
                           std::to_string(entry.uncompressed_size));
    }
    if (entry.uncompressed_size > options_.max_member_bytes) {
      throw InputError(source_, member_field,
                       "declares " + std::to_string(entry.uncompressed_size) +
                           " uncompressed bytes, more than the limit of " +
                           std::to_string(options_.max_member_bytes));
    }
    if (entry.method == kZipDeflated &&
        entry.uncompressed_size > entry.compressed_size * kZipMaxDeflateRatio + kZipDeflateSlack) {
      throw InputError(source_, member_field,
                       "declares " + std::to_string(entry.uncompressed_size) + " bytes from " +
                           std::to_string(entry.compressed_size) +
                           " compressed: beyond deflate's 1032:1 limit");
    }
    if (entry.method == kZipDeflated) {
      const std::string implausible =
          CheckInflatedSize(entry.compressed_size, entry.uncompressed_size);
      if (!implausible.empty()) throw InputError(source_, member_field, implausible);
    }

    // The local header: only its name and extra lengths are used, since NumPy
    // leaves ZIP64 sentinels there even for tiny members.
    const uint64_t lo = entry.local_header_offset;
    if (lo > cd_offset || cd_offset - lo < kLocalSize) {
      throw InputError(source_, member_field,
                       "local header offset " + std::to_string(lo) +
                           " is past the start of the central directory at " +
                           std::to_string(cd_offset));
    }
    const uint8_t* h = bytes_ + lo;
    if (Le32(h) != kLocalSig) {
      throw InputError(source_, member_field,
                       "local header at " + std::to_string(lo) + ": expected signature " +
                           Hex32(kLocalSig) + ", found " + Hex32(Le32(h)));
    }
    const size_t local_name_len = Le16(h + 26), local_extra_len = Le16(h + 28);
    const uint64_t data_start = lo + kLocalSize + local_name_len + local_extra_len;
    if (data_start > cd_offset || entry.compressed_size > cd_offset - data_start) {
      throw InputError(source_, member_field,
                       "data (" + std::to_string(entry.compressed_size) + " bytes from offset " +
                           std::to_string(data_start) + ") runs past the central directory at " +
                           std::to_string(cd_offset));
    }
    if (local_name_len != name_len ||
        std::memcmp(h + kLocalSize, entry.name.data(), name_len) != 0) {
      throw InputError(source_, member_field,
                       "name in the local header differs from the central directory");
    }
    if (Le16(h + 8) != entry.method) {
      throw InputError(source_, member_field,
                       "compression method in the local header (" + std::to_string(Le16(h + 8)) +
                           ") differs from the central directory (" + std::to_string(entry.method) +
                           ")");
    }
    entry.data_offset = data_start;
    entries_.push_back(std::move(entry));
  }

  // Members sharing bytes are how small archives inflate to huge sizes: refuse them.
  std::vector<size_t> order(entries_.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return entries_[a].local_header_offset < entries_[b].local_header_offset;
  });
  for (size_t k = 1; k < order.size(); ++k) {
    const ZipEntry& prev = entries_[order[k - 1]];
    const ZipEntry& next = entries_[order[k]];
    if (prev.data_offset + prev.compressed_size > next.local_header_offset) {
      throw InputError(
          source_, "central directory",
          "members '" + Printable(prev.name) + "' and '" + Printable(next.name) + "' overlap");
    }
  }
}

const ZipEntry* ZipReader::Find(const std::string& name) const {
  for (const ZipEntry& entry : entries_)
    if (entry.name == name) return &entry;
  return nullptr;
}

ByteView ZipReader::Extract(const ZipEntry& entry, std::vector<uint8_t>* scratch) const {
  const std::string field = "member " + Printable(entry.name);
  const uint8_t* src = bytes_ + entry.data_offset;
  ByteView out;
  if (entry.method == kZipStored) {
    out = {src, static_cast<size_t>(entry.uncompressed_size)};
  } else {
    // Sizes were bounded against the archive and the ratio limit when the
    // directory was read, so this allocation is bounded by the input.
    scratch->assign(static_cast<size_t>(entry.uncompressed_size), 0);
    z_stream strm;
    std::memset(&strm, 0, sizeof(strm));
    if (inflateInit2(&strm, -MAX_WBITS) != Z_OK) {
      throw std::runtime_error("zlib inflateInit2 failed");
    }
    uint8_t probe = 0;
    const uint64_t csize = entry.compressed_size, usize = entry.uncompressed_size;
    uint64_t in_pos = 0, out_pos = 0;
    int ret = Z_OK;
    std::string error;
    while (true) {
      strm.next_in = const_cast<Bytef*>(src + in_pos);
      strm.avail_in = static_cast<uInt>(std::min<uint64_t>(csize - in_pos, kZlibChunk));
      const bool probing = out_pos == usize;
      if (probing) {
        // All declared bytes are out: one more byte would mean a lying size.
        strm.next_out = &probe;
        strm.avail_out = 1;
      } else {
        strm.next_out = scratch->data() + out_pos;
        strm.avail_out = static_cast<uInt>(std::min<uint64_t>(usize - out_pos, kZlibChunk));
      }
      const uInt avail_in = strm.avail_in, avail_out = strm.avail_out;
      ret = inflate(&strm, Z_NO_FLUSH);
      in_pos += avail_in - strm.avail_in;
      if (probing && strm.avail_out == 0) {
        error = "inflates to more than the declared " + std::to_string(usize) + " bytes";
        break;
      }
      if (!probing) out_pos += avail_out - strm.avail_out;
      if (ret == Z_STREAM_END) break;
      if (ret == Z_BUF_ERROR) {  // No progress possible: the input ran out.
        error = "deflate stream is truncated after " + std::to_string(csize) +
                " compressed bytes (" + std::to_string(out_pos) + " of " + std::to_string(usize) +
                " bytes out)";
        break;
      }
      if (ret != Z_OK) {
        error = std::string("corrupt deflate stream: ") + (strm.msg ? strm.msg : "zlib error");
        break;
      }
    }
    inflateEnd(&strm);
    if (!error.empty()) throw InputError(source_, field, error);
    if (out_pos != usize) {
      throw InputError(source_, field,
                       "inflates to " + std::to_string(out_pos) +
                           " bytes, the central directory declares " + std::to_string(usize));
    }
    out = {scratch->data(), scratch->size()};
  }
  const uint32_t crc = Crc32(out.data, out.size);
  if (crc != entry.crc32) {
    throw InputError(source_, field,
                     "CRC-32 mismatch: central directory says " + Hex32(entry.crc32) +
                         ", data has " + Hex32(crc));
  }
  return out;
}

std::vector<uint8_t> ZipReader::ExtractCopy(const ZipEntry& entry) const {
  std::vector<uint8_t> scratch;
  const ByteView view = Extract(entry, &scratch);
  if (view.data == scratch.data()) return scratch;
  return std::vector<uint8_t>(view.data, view.data + view.size);
}

namespace {

void Put16(std::vector<uint8_t>* out, uint16_t v) {
  out->push_back(static_cast<uint8_t>(v));
  out->push_back(static_cast<uint8_t>(v >> 8));
}
void Put32(std::vector<uint8_t>* out, uint32_t v) {
  Put16(out, static_cast<uint16_t>(v));
  Put16(out, static_cast<uint16_t>(v >> 16));
}
void Put64(std::vector<uint8_t>* out, uint64_t v) {
  Put32(out, static_cast<uint32_t>(v));
  Put32(out, static_cast<uint32_t>(v >> 32));
}

std::vector<uint8_t> Deflate(ByteView in, int level) {
  z_stream strm;
  std::memset(&strm, 0, sizeof(strm));
  if (deflateInit2(&strm, level, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    throw std::runtime_error("zlib deflateInit2 failed");
  }
  std::vector<uint8_t> out(deflateBound(&strm, in.size) + 64);
  size_t in_pos = 0;
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    strm.next_in = const_cast<Bytef*>(in.data + in_pos);
    strm.avail_in = static_cast<uInt>(std::min(in.size - in_pos, kZlibChunk));
    const bool last = in.size - in_pos <= kZlibChunk;
    const size_t out_pos = strm.total_out;
    if (out_pos == out.size()) out.resize(out.size() * 2);
    strm.next_out = out.data() + out_pos;
    strm.avail_out = static_cast<uInt>(std::min(out.size() - out_pos, kZlibChunk));
    const uInt avail_in = strm.avail_in;
    ret = deflate(&strm, last ? Z_FINISH : Z_NO_FLUSH);
    in_pos += avail_in - strm.avail_in;
    if (ret != Z_OK && ret != Z_STREAM_END && ret != Z_BUF_ERROR) {
      deflateEnd(&strm);
      throw std::runtime_error("zlib deflate failed");
    }
  }
  out.resize(strm.total_out);
  deflateEnd(&strm);
  return out;
}

bool IsAscii(const std::string& s) {
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return static_cast<unsigned char>(c) < 0x80; });
}

}  // namespace

std::vector<uint8_t> WriteZip(const std::vector<ZipMember>& members,
                              const ZipWriteOptions& options) {
  const std::string reason = options.Check();
  if (!reason.empty()) throw std::invalid_argument("ZipWriteOptions: " + reason);
  constexpr uint16_t kDosTime = 0, kDosDate = (0 << 9) | (1 << 5) | 1;  // 1980-01-01 00:00.
  constexpr uint32_t kUnixFileMode = 0100644u << 16;
  const uint16_t method = options.deflate ? kZipDeflated : kZipStored;

  struct Written {
    uint32_t crc;
    uint64_t csize, usize, offset;
    bool zip64;
  };
  std::vector<Written> written;
  written.reserve(members.size());
  std::vector<uint8_t> out;
  for (const ZipMember& member : members) {
    if (member.name.size() > kMax16) {
      throw std::invalid_argument("zip member name longer than 65535 bytes");
    }
    Written w;
    w.crc = Crc32(member.data.data, member.data.size);
    w.usize = member.data.size;
    w.offset = out.size();
    std::vector<uint8_t> deflated;
    ByteView payload = member.data;
    if (options.deflate) {
      deflated = Deflate(member.data, options.level);
      payload = {deflated.data(), deflated.size()};
    }
    w.csize = payload.size;
    w.zip64 = options.force_zip64 || w.usize >= kMax32 || w.csize >= kMax32 || w.offset >= kMax32;
    const uint16_t version = w.zip64 ? 45 : 20;
    const uint16_t flags = IsAscii(member.name) ? 0 : 0x0800;
    Put32(&out, kLocalSig);
    Put16(&out, version);
    Put16(&out, flags);
    Put16(&out, method);
    Put16(&out, kDosTime);
    Put16(&out, kDosDate);
    Put32(&out, w.crc);
    // A ZIP64 local header must carry both sizes in its extra field.
    Put32(&out, w.zip64 ? kMax32 : static_cast<uint32_t>(w.csize));
    Put32(&out, w.zip64 ? kMax32 : static_cast<uint32_t>(w.usize));
    Put16(&out, static_cast<uint16_t>(member.name.size()));
    Put16(&out, w.zip64 ? 20 : 0);
    out.insert(out.end(), member.name.begin(), member.name.end());
    if (w.zip64) {
      Put16(&out, kZip64ExtraId);
      Put16(&out, 16);
      Put64(&out, w.usize);
      Put64(&out, w.csize);
    }
    out.insert(out.end(), payload.data, payload.data + payload.size);
    written.push_back(w);
  }

  const uint64_t cd_offset = out.size();
  for (size_t i = 0; i < members.size(); ++i) {
    const ZipMember& member = members[i];
    const Written& w = written[i];
    const bool big_usize = w.zip64 && (options.force_zip64 || w.usize >= kMax32);
    const bool big_csize = w.zip64 && (options.force_zip64 || w.csize >= kMax32);
    const bool big_offset = w.zip64 && (options.force_zip64 || w.offset >= kMax32);
    const uint16_t extra_len =
        static_cast<uint16_t>((big_usize || big_csize || big_offset)
                                  ? 4 + 8 * (int{big_usize} + int{big_csize} + int{big_offset})
                                  : 0);
    const uint16_t version = w.zip64 ? 45 : 20;
    Put32(&out, kCentralSig);
    Put16(&out, static_cast<uint16_t>((3 << 8) | version));  // Made by: Unix.
    Put16(&out, version);
    Put16(&out, IsAscii(member.name) ? 0 : 0x0800);
    Put16(&out, method);
    Put16(&out, kDosTime);
    Put16(&out, kDosDate);
    Put32(&out, w.crc);
    Put32(&out, big_csize ? kMax32 : static_cast<uint32_t>(w.csize));
    Put32(&out, big_usize ? kMax32 : static_cast<uint32_t>(w.usize));
    Put16(&out, static_cast<uint16_t>(member.name.size()));
    Put16(&out, extra_len);
    Put16(&out, 0);  // Comment length.
    Put16(&out, 0);  // Disk number start.
    Put16(&out, 0);  // Internal attributes.
    Put32(&out, kUnixFileMode);
    Put32(&out, big_offset ? kMax32 : static_cast<uint32_t>(w.offset));
    out.insert(out.end(), member.name.begin(), member.name.end());
    if (extra_len > 0) {
      Put16(&out, kZip64ExtraId);
      Put16(&out, static_cast<uint16_t>(extra_len - 4));
      if (big_usize) Put64(&out, w.usize);
      if (big_csize) Put64(&out, w.csize);
      if (big_offset) Put64(&out, w.offset);
    }
  }
  const uint64_t cd_size = out.size() - cd_offset;
  const uint64_t count = members.size();
  const bool zip64_end =
      options.force_zip64 || count >= kMax16 || cd_size >= kMax32 || cd_offset >= kMax32 ||
      std::any_of(written.begin(), written.end(), [](const Written& w) { return w.zip64; });
  if (zip64_end) {
    const uint64_t eocd64 = out.size();
    Put32(&out, kEocd64Sig);
    Put64(&out, kEocd64Size - 12);  // Size of the rest of the record.
    Put16(&out, (3 << 8) | 45);
    Put16(&out, 45);
    Put32(&out, 0);
    Put32(&out, 0);
    Put64(&out, count);
    Put64(&out, count);
    Put64(&out, cd_size);
    Put64(&out, cd_offset);
    Put32(&out, kEocd64LocatorSig);
    Put32(&out, 0);
    Put64(&out, eocd64);
    Put32(&out, 1);
  }
  Put32(&out, kEocdSig);
  Put16(&out, 0);
  Put16(&out, 0);
  const uint16_t count16 = zip64_end ? kMax16 : static_cast<uint16_t>(count);
  Put16(&out, count16);
  Put16(&out, count16);
  Put32(&out, zip64_end ? kMax32 : static_cast<uint32_t>(cd_size));
  Put32(&out, zip64_end ? kMax32 : static_cast<uint32_t>(cd_offset));
  Put16(&out, 0);  // Comment length.
  return out;
}

}  // namespace dsag::formats
