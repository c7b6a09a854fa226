// The zip container under .npz files: reading (central directory, ZIP64,
// STORED and DEFLATED members, CRC-32 checked) and writing.
//
// The reader never trusts a count from the file: the central directory is
// bounded by the archive, every member's bytes must lie inside it without
// overlapping another member, and a DEFLATED member may not declare more than
// kZipMaxMemberBytes nor more than deflate's 1032:1 expansion of its
// compressed size, so a zip bomb fails before anything is allocated.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dsag::formats {

// Hard cap on one member's uncompressed size (64 GiB); options may lower it.
inline constexpr uint64_t kZipMaxMemberBytes = uint64_t{64} << 30;
// Deflate cannot expand one byte to more than 1032 bytes (258-byte matches at
// 2 bits each); kZipDeflateSlack covers block headers of tiny streams.
inline constexpr uint64_t kZipMaxDeflateRatio = 1032;
inline constexpr uint64_t kZipDeflateSlack = 1024;

inline constexpr uint16_t kZipStored = 0;
inline constexpr uint16_t kZipDeflated = 8;

// One member as the central directory describes it (ZIP64 fields applied).
struct ZipEntry {
  std::string name;
  uint16_t method = kZipStored;
  uint32_t crc32 = 0;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
  uint64_t local_header_offset = 0;
  uint64_t data_offset = 0;  // First byte of the member's data, after its local header.
};

// A view of bytes owned by someone else.
struct ByteView {
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct ZipReadOptions {
  // Largest uncompressed member accepted, in bytes; at most kZipMaxMemberBytes.
  uint64_t max_member_bytes = kZipMaxMemberBytes;

  // Empty when valid, else the reason.
  std::string Check() const;
};

// Reads the central directory of an in-memory archive. The bytes are not
// copied and must outlive the reader. Throws core::InputError naming `source`.
class ZipReader {
 public:
  ZipReader(const uint8_t* bytes, size_t size, std::string source,
            const ZipReadOptions& options = ZipReadOptions());

  // Entries in central directory order.
  const std::vector<ZipEntry>& entries() const { return entries_; }
  // The entry called `name`, or nullptr.
  const ZipEntry* Find(const std::string& name) const;

  // The member's uncompressed bytes, CRC-32 checked: a view into the archive
  // for STORED members, into `*scratch` (resized) for DEFLATED ones.
  ByteView Extract(const ZipEntry& entry, std::vector<uint8_t>* scratch) const;
  // Same, always copied.
  std::vector<uint8_t> ExtractCopy(const ZipEntry& entry) const;

  const std::string& source() const { return source_; }

 private:
  void ReadCentralDirectory();

  const uint8_t* bytes_;
  size_t size_;
  std::string source_;
  ZipReadOptions options_;
  std::vector<ZipEntry> entries_;
};

struct ZipWriteOptions {
  bool deflate = false;      // DEFLATED members (raw deflate) instead of STORED.
  int level = 6;             // zlib level 1..9 when deflating; 6 is zlib's default.
  bool force_zip64 = false;  // ZIP64 records even when every size fits 32 bits.

  // Empty when valid, else the reason.
  std::string Check() const;
};

struct ZipMember {
  std::string name;  // UTF-8; flagged as such when not ASCII.
  ByteView data;
};

// A complete archive. Timestamps are fixed (1980-01-01 00:00) so the same
// members give the same bytes. ZIP64 records appear only where a size, offset
// or count needs them, or everywhere with force_zip64. Throws
// std::invalid_argument for invalid options or a name longer than 65535 bytes.
std::vector<uint8_t> WriteZip(const std::vector<ZipMember>& members,
                              const ZipWriteOptions& options = ZipWriteOptions());

// CRC-32 as zip (and zlib) define it.
uint32_t Crc32(const uint8_t* bytes, size_t size);

}  // namespace dsag::formats
