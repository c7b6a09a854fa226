// .npz (zip) reading and writing against archives written by real NumPy
// (scripts/make_npy_fixtures.py), round trips, and damaged archives.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "formats/npy.h"
#include "formats/zip.h"
#include "tests/support/test_files.h"

namespace dsag::formats {
namespace {

namespace fs = std::filesystem;

using dsag::testing::TempDir;

std::string Fixture(const std::string& name) { return dsag::testing::FixturePath("npy/" + name); }

std::vector<uint8_t> FixtureBytes(const std::string& name) { return ReadFileBytes(Fixture(name)); }

NpzArchive Parse(const std::vector<uint8_t>& bytes) {
  return ParseNpz(bytes.data(), bytes.size(), "test.npz");
}

// The message of the InputError parsing throws, or "" when none is thrown.
std::string ParseError(const std::vector<uint8_t>& bytes) {
  try {
    Parse(bytes);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

uint32_t Get32(const std::vector<uint8_t>& b, size_t at) {
  return b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) | (static_cast<uint32_t>(b[at + 3]) << 24);
}
void Set16(std::vector<uint8_t>* b, size_t at, uint16_t v) {
  (*b)[at] = static_cast<uint8_t>(v);
  (*b)[at + 1] = static_cast<uint8_t>(v >> 8);
}
void Set32(std::vector<uint8_t>* b, size_t at, uint32_t v) {
  Set16(b, at, static_cast<uint16_t>(v));
  Set16(b, at + 2, static_cast<uint16_t>(v >> 16));
}

// Offsets of the end record and of central directory entry 0 (no comment, no ZIP64).
size_t EocdAt(const std::vector<uint8_t>& b) { return b.size() - 22; }
size_t CentralAt(const std::vector<uint8_t>& b) { return Get32(b, EocdAt(b) + 16); }

bool PythonHasNumpy() {
  return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0;
}

TEST(ZipTest, Crc32MatchesTheStandardCheckValue) {
  const std::string text = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(text.data()), text.size()), 0xCBF43926u);
  EXPECT_EQ(Crc32(nullptr, 0), 0u);
}

TEST(NpzTest, ReadsSavezStoredArchiveFromNumpy) {
  const std::vector<uint8_t> bytes = FixtureBytes("savez.npz");
  const ZipReader zip(bytes.data(), bytes.size(), "savez");
  ASSERT_EQ(zip.entries().size(), 4u);
  for (const ZipEntry& e : zip.entries()) EXPECT_EQ(e.method, kZipStored) << e.name;

  const NpzArchive npz = ReadNpz(Fixture("savez.npz"));
  ASSERT_EQ(npz.size(), 4u);
  const std::vector<float> a = npz.at("a").ToFloat();
  EXPECT_EQ(npz.at("a").shape, (std::vector<int64_t>{2, 3}));
  for (int k = 0; k < 6; ++k) EXPECT_EQ(a[k], 0.5f * k);
  EXPECT_EQ(npz.at("b").ToInt64(), (std::vector<int64_t>{-1, 2, 5, 8, 11}));
  EXPECT_EQ(npz.at("labels").ToInt64(), (std::vector<int64_t>{2, 0, 1}));
  EXPECT_EQ(npz.at("fname").ToStrings(), (std::vector<std::string>{"S001C002P003R002A013"}));
}

TEST(NpzTest, ReadsSavezCompressedExposeLikeArchive) {
  const NpzArchive npz = ReadNpz(Fixture("expose_like.npz"));
  ASSERT_EQ(npz.size(), 7u);
  const NpyArray& body = npz.at("body_pose");
  EXPECT_EQ(body.shape, (std::vector<int64_t>{21, 3, 3}));
  const std::vector<float> r = body.ToFloat();
  for (int j = 0; j < 21; ++j)
    for (int i = 0; i < 9; ++i) EXPECT_EQ(r[j * 9 + i], i % 4 == 0 ? j + 1.0f : 0.0f);
  EXPECT_EQ(npz.at("global_orient").shape, (std::vector<int64_t>{1, 3, 3}));
  const std::vector<float> betas = npz.at("betas").ToFloat();
  for (int k = 0; k < 10; ++k) EXPECT_EQ(betas[k], static_cast<float>(0.1 * k - 0.5));
  EXPECT_EQ(npz.at("transl").dtype, DType::kFloat64);
  EXPECT_EQ(npz.at("transl").ToDouble(), (std::vector<double>{0.1, -0.2, 3.5}));
  EXPECT_EQ(npz.at("focal_length_in_px").ToDouble(), (std::vector<double>{5000.0}));
  EXPECT_EQ(npz.at("fname").ToStrings(), (std::vector<std::string>{"frame_000123.jpg"}));
  const NpyArray& joints = npz.at("joints");
  EXPECT_TRUE(joints.fortran_order);
  EXPECT_EQ(joints.shape, (std::vector<int64_t>{127, 3}));
  const std::vector<float> x = joints.ToFloat();
  for (int k = 0; k < 127 * 3; ++k) EXPECT_EQ(x[k], static_cast<float>(0.01 * k)) << k;
}

TEST(NpzTest, ListsKeysWithoutInflating) {
  std::vector<uint8_t> bytes = FixtureBytes("expose_like.npz");
  const ZipReader zip(bytes.data(), bytes.size(), "expose");
  for (const ZipEntry& e : zip.entries()) {
    // Damage every member's compressed stream: listing must not notice.
    for (uint64_t k = 0; k < e.compressed_size; k += 3) bytes[e.data_offset + k] ^= 0x5a;
  }
  EXPECT_EQ(ListNpzKeys(bytes.data(), bytes.size(), "expose"),
            (std::vector<std::string>{"global_orient", "body_pose", "betas", "transl",
                                      "focal_length_in_px", "fname", "joints"}));
  EXPECT_NE(ParseError(bytes), "");
}

TEST(NpzTest, ReadsOneMemberByKey) {
  EXPECT_EQ(ReadNpzMember(Fixture("expose_like.npz"), "transl").ToDouble(),
            (std::vector<double>{0.1, -0.2, 3.5}));
  EXPECT_EQ(ListNpzKeys(Fixture("savez.npz")),
            (std::vector<std::string>{"a", "b", "labels", "fname"}));
  try {
    ReadNpzMember(Fixture("savez.npz"), "vertices");
    FAIL() << "missing key accepted";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "vertices");
    EXPECT_TRUE(Contains(e.what(), "a, b, labels, fname")) << e.what();
  }
}

TEST(NpzTest, RejectsObjectMemberUnlessSkipped) {
  try {
    ReadNpz(Fixture("expose_object.npz"));
    FAIL() << "object member accepted";
  } catch (const core::InputError& e) {
    EXPECT_TRUE(Contains(e.source(), "v_shaped.npy")) << e.source();
    EXPECT_TRUE(Contains(e.what(), "object arrays")) << e.what();
  }
  NpzReadOptions options;
  options.skip_object_arrays = true;
  const NpzArchive npz = ReadNpz(Fixture("expose_object.npz"), options);
  ASSERT_EQ(npz.size(), 2u);
  EXPECT_EQ(npz.at("fname").ToStrings(), (std::vector<std::string>{"frame_000124.jpg"}));
  EXPECT_EQ(npz.count("v_shaped"), 0u);
}

TEST(NpzTest, ReadsZip64CentralDirectory) {
  const std::vector<uint8_t> bytes = FixtureBytes("zip64.npz");
  const ZipReader zip(bytes.data(), bytes.size(), "zip64");
  ASSERT_EQ(zip.entries().size(), 2u);
  EXPECT_EQ(zip.entries()[1].local_header_offset, zip.entries()[0].data_offset + 160);
  const NpzArchive npz = Parse(bytes);
  EXPECT_EQ(npz.at("x").ToDouble(), (std::vector<double>{0.5, 1.5, 2.5, 3.5}));
  EXPECT_EQ(npz.at("y").ToInt64(), (std::vector<int64_t>{0, -1, -2, -3}));
}

NpzArchive SampleArchive() {
  NpzArchive npz;
  std::vector<float> joints(64 * 52 * 3);
  for (size_t i = 0; i < joints.size(); ++i) joints[i] = static_cast<float>(i % 97) * 0.01f;
  npz["joints"] = NpyArray::FromFloat({64, 52, 3}, joints);
  npz["labels"] = NpyArray::FromInt64({4}, {3, 1, 4, 1});
  npz["name"] = NpyArray::FromStrings({}, {"S001C002P003R002A013"});
  npz["empty"] = NpyArray::FromDouble({0}, {});
  return npz;
}

void ExpectSameArchive(const NpzArchive& got, const NpzArchive& want) {
  ASSERT_EQ(got.size(), want.size());
  for (const auto& [key, array] : want) {
    ASSERT_EQ(got.count(key), 1u) << key;
    const NpyArray& g = got.at(key);
    EXPECT_EQ(g.dtype, array.dtype) << key;
    EXPECT_EQ(g.shape, array.shape) << key;
    EXPECT_EQ(g.data, array.data) << key;
  }
}

TEST(NpzTest, RoundTripsStoredAndDeflated) {
  const NpzArchive npz = SampleArchive();
  for (bool compressed : {false, true}) {
    const std::vector<uint8_t> bytes = SerializeNpz(npz, compressed);
    const ZipReader zip(bytes.data(), bytes.size(), "ours");
    for (const ZipEntry& e : zip.entries()) {
      EXPECT_EQ(e.method, compressed ? kZipDeflated : kZipStored) << e.name;
    }
    ExpectSameArchive(Parse(bytes), npz);
  }
  const size_t stored = SerializeNpz(npz, false).size();
  const size_t deflated = SerializeNpz(npz, true).size();
  EXPECT_LT(deflated, stored / 2);
}

TEST(NpzTest, WritesZip64RecordsWhenForced) {
  const NpzArchive npz = SampleArchive();
  ZipWriteOptions options;
  options.deflate = true;
  options.force_zip64 = true;
  const std::vector<uint8_t> bytes = SerializeNpz(npz, options);
  // The ZIP64 end record and locator precede the 22-byte classic end record.
  EXPECT_EQ(Get32(bytes, bytes.size() - 22 - 20), 0x07064b50u);
  EXPECT_EQ(Get32(bytes, bytes.size() - 22 + 16), 0xffffffffu);
  ExpectSameArchive(Parse(bytes), npz);
}

TEST(NpzTest, SerializationIsDeterministic) {
  const NpzArchive npz = SampleArchive();
  EXPECT_EQ(SerializeNpz(npz, true), SerializeNpz(npz, true));
  EXPECT_EQ(SerializeNpz(npz, false), SerializeNpz(npz, false));
}

TEST(NpzTest, WriteNpzIsAtomicAndReadable) {
  TempDir dir;
  const std::string path = dir.File("out.npz");
  WriteNpz(path, SampleArchive(), true);
  ExpectSameArchive(ReadNpz(path), SampleArchive());
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(NpzTest, RejectsTruncatedArchiveFromFixture) {
  const std::string message = ParseError(FixtureBytes("truncated.npz"));
  EXPECT_TRUE(Contains(message, "end of central directory")) << message;
  EXPECT_THROW(ReadNpz(Fixture("truncated.npz")), core::InputError);
  EXPECT_THROW(ListNpzKeys(Fixture("truncated.npz")), core::InputError);
}

TEST(NpzTest, RejectsEveryTruncation) {
  for (const char* name : {"savez.npz", "expose_object.npz", "zip64.npz"}) {
    const std::vector<uint8_t> whole = FixtureBytes(name);
    for (size_t n = 0; n < whole.size(); ++n) {
      const std::vector<uint8_t> cut(whole.begin(), whole.begin() + n);
      EXPECT_NE(ParseError(cut), "") << name << " cut to " << n << " bytes";
    }
  }
}

TEST(NpzTest, RejectsNonZipInput) {
  const std::vector<uint8_t> npy = FixtureBytes("f4_c.npy");
  EXPECT_TRUE(Contains(ParseError(npy), "magic")) << ParseError(npy);
  EXPECT_TRUE(Contains(ParseError({}), "end of central directory"));
}

TEST(NpzTest, RejectsCrcMismatch) {
  // STORED: one data byte changed.
  std::vector<uint8_t> stored = FixtureBytes("savez.npz");
  const ZipReader zip(stored.data(), stored.size(), "savez");
  stored[zip.entries()[1].data_offset + zip.entries()[1].compressed_size - 1] ^= 1;
  EXPECT_TRUE(Contains(ParseError(stored), "CRC-32 mismatch")) << ParseError(stored);
  // DEFLATED: the stream is intact, the directory's CRC is not.
  std::vector<uint8_t> deflated = FixtureBytes("expose_like.npz");
  Set32(&deflated, CentralAt(deflated) + 16, Get32(deflated, CentralAt(deflated) + 16) ^ 1);
  EXPECT_TRUE(Contains(ParseError(deflated), "CRC-32 mismatch")) << ParseError(deflated);
}

TEST(NpzTest, RejectsMemberOffsetsPastTheEnd) {
  std::vector<uint8_t> bytes = FixtureBytes("savez.npz");
  Set32(&bytes, CentralAt(bytes) + 42, 0x7ffffff0);
  const std::string message = ParseError(bytes);
  EXPECT_TRUE(Contains(message, "central directory entry 0 (a.npy)")) << message;
  EXPECT_TRUE(Contains(message, "past the start of the central directory")) << message;
  // The central directory itself past the end.
  bytes = FixtureBytes("savez.npz");
  Set32(&bytes, EocdAt(bytes) + 16, static_cast<uint32_t>(bytes.size()));
  EXPECT_TRUE(Contains(ParseError(bytes), "runs past")) << ParseError(bytes);
}

TEST(NpzTest, RejectsHugeDeclaredSizesWithoutAllocating) {
  // DEFLATED member claiming ~4 GiB from ~100 compressed bytes.
  std::vector<uint8_t> bytes = FixtureBytes("expose_like.npz");
  Set32(&bytes, CentralAt(bytes) + 24, 0xfffffff0u);
  EXPECT_TRUE(Contains(ParseError(bytes), "1032:1")) << ParseError(bytes);
  // STORED member whose sizes run past the archive.
  bytes = FixtureBytes("savez.npz");
  Set32(&bytes, CentralAt(bytes) + 20, 0xfffffff0u);
  Set32(&bytes, CentralAt(bytes) + 24, 0xfffffff0u);
  EXPECT_TRUE(Contains(ParseError(bytes), "runs past")) << ParseError(bytes);
  // A ZIP64 size of 2^40 bytes is beyond the 64 GiB cap.
  bytes = FixtureBytes("zip64.npz");
  const size_t cd = Get32(bytes, bytes.size() - 22 - 20 - 56 + 48);
  const size_t extra = cd + 46 + 5;  // After the "x.npy" name.
  for (size_t k : {extra + 4, extra + 12}) {
    Set32(&bytes, k, 0);
    Set32(&bytes, k + 4, 256);
  }
  EXPECT_TRUE(Contains(ParseError(bytes), "more than the limit")) << ParseError(bytes);
  // And a lowered limit applies to honest archives too.
  NpzReadOptions options;
  options.max_member_bytes = 100;
  const std::vector<uint8_t> small = FixtureBytes("savez.npz");
  EXPECT_THROW(ParseNpz(small.data(), small.size(), "s", options), core::InputError);
  options.max_member_bytes = 0;
  EXPECT_NE(options.Check(), "");
  EXPECT_THROW(ParseNpz(small.data(), small.size(), "s", options), std::invalid_argument);
}

TEST(NpzTest, RejectsImplausibleEntryCount) {
  std::vector<uint8_t> bytes = FixtureBytes("savez.npz");
  Set16(&bytes, EocdAt(bytes) + 8, 0xfffe);
  Set16(&bytes, EocdAt(bytes) + 10, 0xfffe);
  EXPECT_TRUE(Contains(ParseError(bytes), "65534 entries cannot fit")) << ParseError(bytes);
}

TEST(NpzTest, RejectsOverlappingMembers) {
  // A second directory entry for the same member: the classic zip-bomb shape.
  std::vector<uint8_t> bytes = FixtureBytes("savez.npz");
  const size_t cd = CentralAt(bytes), eocd = EocdAt(bytes);
  const size_t first_len =
      46 + (bytes[cd + 28] | (bytes[cd + 29] << 8)) + (bytes[cd + 30] | (bytes[cd + 31] << 8));
  std::vector<uint8_t> copy(bytes.begin() + cd, bytes.begin() + cd + first_len);
  copy[46] = 'z';  // Another name, same data.
  bytes.insert(bytes.begin() + eocd, copy.begin(), copy.end());
  const size_t new_eocd = eocd + first_len;
  Set16(&bytes, new_eocd + 8, 5);
  Set16(&bytes, new_eocd + 10, 5);
  Set32(&bytes, new_eocd + 12, static_cast<uint32_t>(new_eocd - cd));
  const std::string message = ParseError(bytes);
  EXPECT_TRUE(Contains(message, "name in the local header differs") || Contains(message, "overlap"))
      << message;
  // Same name too: only the overlap check can catch it.
  copy[46] = bytes[cd + 46];
  std::vector<uint8_t> same = FixtureBytes("savez.npz");
  same.insert(same.begin() + eocd, copy.begin(), copy.end());
  Set16(&same, new_eocd + 8, 5);
  Set16(&same, new_eocd + 10, 5);
  Set32(&same, new_eocd + 12, static_cast<uint32_t>(new_eocd - cd));
  EXPECT_TRUE(Contains(ParseError(same), "overlap")) << ParseError(same);
}

TEST(NpzTest, RejectsEncryptedAndUnknownMethods) {
  std::vector<uint8_t> bytes = FixtureBytes("savez.npz");
  Set16(&bytes, CentralAt(bytes) + 8, 1);
  EXPECT_TRUE(Contains(ParseError(bytes), "encrypted")) << ParseError(bytes);
  bytes = FixtureBytes("savez.npz");
  Set16(&bytes, CentralAt(bytes) + 10, 12);
  EXPECT_TRUE(Contains(ParseError(bytes), "compression method 12")) << ParseError(bytes);
}

TEST(NpzTest, RejectsDeflateStreamsThatDisagreeWithTheirSizes) {
  std::vector<uint8_t> bytes = FixtureBytes("expose_like.npz");
  const size_t usize_at = CentralAt(bytes) + 24;
  const uint32_t usize = Get32(bytes, usize_at);
  Set32(&bytes, usize_at, usize - 1);
  EXPECT_TRUE(Contains(ParseError(bytes), "more than the declared")) << ParseError(bytes);
  Set32(&bytes, usize_at, usize + 1);
  EXPECT_TRUE(Contains(ParseError(bytes), "inflates to " + std::to_string(usize) + " bytes"))
      << ParseError(bytes);
}

TEST(NpzTest, NumpyLoadsOurArchives) {
  if (!PythonHasNumpy()) GTEST_SKIP() << "/usr/bin/python3 has no numpy";
  TempDir dir;
  NpzArchive npz;
  npz["joints"] = NpyArray::FromFloat({2, 2, 3}, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11});
  npz["labels"] = NpyArray::FromInt64({3}, {7, -1, 1LL << 40});
  npz["fname"] = NpyArray::FromStrings({}, {"S001C002P003R002A013"});
  NpyArray fortran = NpyArray::FromDouble({2, 3}, {0, 3, 1, 4, 2, 5});
  fortran.fortran_order = true;
  npz["f"] = fortran;
  WriteNpz(dir.File("stored.npz"), npz, false);
  WriteNpz(dir.File("deflated.npz"), npz, true);
  ZipWriteOptions zip64;
  zip64.deflate = true;
  zip64.force_zip64 = true;
  const std::vector<uint8_t> bytes = SerializeNpz(npz, zip64);
  WriteFileAtomic(dir.File("zip64.npz"), bytes.data(), bytes.size());
  const std::string script =
      "import numpy as np, os, zipfile\n"
      "d = '" +
      dir.path() +
      "'\n"
      "for name, method in [('stored.npz', zipfile.ZIP_STORED),\n"
      "                     ('deflated.npz', zipfile.ZIP_DEFLATED),\n"
      "                     ('zip64.npz', zipfile.ZIP_DEFLATED)]:\n"
      "    p = os.path.join(d, name)\n"
      "    assert zipfile.ZipFile(p).testzip() is None\n"
      "    with np.load(p, allow_pickle=False) as z:\n"
      "        assert sorted(z.files) == ['f', 'fname', 'joints', 'labels'], z.files\n"
      "        assert all(i.compress_type == method for i in z.zip.infolist())\n"
      "        assert (z['joints'] == np.arange(12, dtype=np.float32).reshape(2, 2, 3)).all()\n"
      "        assert z['labels'].dtype == np.int64\n"
      "        assert list(z['labels']) == [7, -1, 2**40]\n"
      "        assert z['fname'].shape == () and str(z['fname']) == 'S001C002P003R002A013'\n"
      "        assert (z['f'] == np.arange(6.0).reshape(2, 3)).all()\n"
      "print('numpy read 3 archives')\n";
  const std::string path = dir.File("check.py");
  std::ofstream(path) << script;
  EXPECT_EQ(std::system(("/usr/bin/python3 " + path).c_str()), 0);
}

}  // namespace
}  // namespace dsag::formats
