// .npy reading and writing against files written by real NumPy
// (scripts/make_npy_fixtures.py), round trips, and bad input.
#include "formats/npy.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/support/test_files.h"

namespace dsag::formats {
namespace {

namespace fs = std::filesystem;

using dsag::testing::TempDir;

std::string Fixture(const std::string& name) { return dsag::testing::FixturePath("npy/" + name); }

std::vector<uint8_t> FixtureBytes(const std::string& name) { return ReadFileBytes(Fixture(name)); }

// Builds a .npy file from a header dict text (padded like NumPy) and data bytes.
std::vector<uint8_t> MakeNpy(const std::string& dict, const std::vector<uint8_t>& data = {},
                             int major = 1) {
  std::string header = dict;
  const size_t len_bytes = major == 1 ? 2 : 4;
  while ((10 + len_bytes - 2 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', static_cast<uint8_t>(major), 0};
  for (size_t k = 0; k < len_bytes; ++k)
    out.push_back(static_cast<uint8_t>(header.size() >> (8 * k)));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

NpyArray Parse(const std::vector<uint8_t>& bytes) {
  return ParseNpy(bytes.data(), bytes.size(), "test.npy");
}

// The field an InputError names, or "" when no InputError was thrown.
std::string ErrorField(const std::vector<uint8_t>& bytes, std::string* message = nullptr) {
  try {
    Parse(bytes);
  } catch (const core::InputError& e) {
    if (message != nullptr) *message = e.what();
    return e.field();
  }
  return "";
}

bool PythonHasNumpy() {
  return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0;
}

int RunPython(const TempDir& dir, const std::string& script) {
  const std::string path = dir.File("check.py");
  std::ofstream(path) << script;
  return std::system(("/usr/bin/python3 " + path).c_str());
}

TEST(NpyTest, ReadsFloat32COrderFromNumpy) {
  const NpyArray a = ReadNpy(Fixture("f4_c.npy"));
  EXPECT_EQ(a.dtype, DType::kFloat32);
  EXPECT_EQ(a.itemsize, 4u);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{3, 4}));
  EXPECT_FALSE(a.fortran_order);
  EXPECT_EQ(a.size(), 12);
  const std::vector<double> d = a.ToDouble();
  const std::vector<float> f = a.ToFloat();
  ASSERT_EQ(d.size(), 12u);
  for (int k = 0; k < 12; ++k) {
    EXPECT_EQ(d[k], k * 0.5 - 1.0) << k;
    EXPECT_EQ(f[k], static_cast<float>(k * 0.5 - 1.0)) << k;
  }
}

TEST(NpyTest, ReadsFloat64COrderFromNumpy) {
  const NpyArray a = ReadNpy(Fixture("f8_c.npy"));
  EXPECT_EQ(a.dtype, DType::kFloat64);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  const std::vector<double> d = a.ToDouble();
  for (int k = 0; k < 6; ++k) EXPECT_EQ(d[k], k * 0.25 + 0.125) << k;
}

TEST(NpyTest, ReadsInt32AndInt64FromNumpy) {
  const NpyArray i4 = ReadNpy(Fixture("i4_c.npy"));
  EXPECT_EQ(i4.dtype, DType::kInt32);
  EXPECT_EQ(i4.ToInt64(), (std::vector<int64_t>{7, 4, 1, -2, -5}));
  const NpyArray i8 = ReadNpy(Fixture("i8_c.npy"));
  EXPECT_EQ(i8.dtype, DType::kInt64);
  const int64_t big = int64_t{1} << 40;
  EXPECT_EQ(i8.ToInt64(), (std::vector<int64_t>{0, -1, big, -big, int64_t{1} << 62}));
  EXPECT_EQ(i8.ToDouble()[2], 1099511627776.0);
}

TEST(NpyTest, ReadsUInt8AndBoolFromNumpy) {
  const NpyArray u1 = ReadNpy(Fixture("u1_c.npy"));
  EXPECT_EQ(u1.dtype, DType::kUInt8);
  EXPECT_EQ(u1.shape, (std::vector<int64_t>{2, 5}));
  const std::vector<int64_t> u = u1.ToInt64();
  for (int k = 0; k < 10; ++k) EXPECT_EQ(u[k], 25 * k);
  const NpyArray b1 = ReadNpy(Fixture("b1_c.npy"));
  EXPECT_EQ(b1.dtype, DType::kBool);
  EXPECT_EQ(b1.ToInt64(), (std::vector<int64_t>{1, 0, 0, 1, 1}));
  EXPECT_EQ(b1.ToDouble(), (std::vector<double>{1, 0, 0, 1, 1}));
}

TEST(NpyTest, ReadsUnicodeAsUtf8FromNumpy) {
  const NpyArray a = ReadNpy(Fixture("U_c.npy"));
  EXPECT_EQ(a.dtype, DType::kUnicode);
  EXPECT_EQ(a.itemsize, 20u);  // <U5.
  EXPECT_EQ(a.ToStrings(),
            (std::vector<std::string>{"a", "h\xc3\xa9llo", "\xe6\x97\xa5\xe6\x9c\xac", ""}));
}

TEST(NpyTest, ReadsByteStringsFromNumpy) {
  const NpyArray a = ReadNpy(Fixture("S_c.npy"));
  EXPECT_EQ(a.dtype, DType::kBytes);
  EXPECT_EQ(a.itemsize, 4u);
  EXPECT_EQ(a.ToStrings(), (std::vector<std::string>{"ab", "xyz\x01", ""}));
}

TEST(NpyTest, ReadsFortranOrderFromNumpy) {
  const NpyArray f8 = ReadNpy(Fixture("f8_f.npy"));
  EXPECT_TRUE(f8.fortran_order);
  EXPECT_EQ(f8.shape, (std::vector<int64_t>{3, 4}));
  // Raw data stays column-major: the second stored element is row 1, column 0.
  double second;
  std::memcpy(&second, f8.data.data() + 8, 8);
  EXPECT_EQ(second, 1.5 * 4 - 2.0);
  const std::vector<double> d = f8.ToDouble();
  for (int k = 0; k < 12; ++k) EXPECT_EQ(d[k], 1.5 * k - 2.0) << k;

  const NpyArray f3 = ReadNpy(Fixture("f4_f3d.npy"));
  EXPECT_TRUE(f3.fortran_order);
  EXPECT_EQ(f3.shape, (std::vector<int64_t>{2, 3, 4}));
  const std::vector<float> f = f3.ToFloat();
  for (int k = 0; k < 24; ++k) EXPECT_EQ(f[k], static_cast<float>(k)) << k;

  const NpyArray i4 = ReadNpy(Fixture("i4_f.npy"));
  EXPECT_TRUE(i4.fortran_order);
  EXPECT_EQ(i4.ToInt64(), (std::vector<int64_t>{1, 11, 21, 31, 41, 51}));
}

TEST(NpyTest, ReadsZeroDimensionalArrays) {
  const NpyArray f = ReadNpy(Fixture("f8_0d.npy"));
  EXPECT_TRUE(f.shape.empty());
  EXPECT_EQ(f.size(), 1);
  EXPECT_EQ(f.ToDouble(), (std::vector<double>{3.25}));
  const NpyArray u = ReadNpy(Fixture("U_0d.npy"));
  EXPECT_TRUE(u.shape.empty());
  EXPECT_EQ(u.ToStrings(), (std::vector<std::string>{"img_0001.jpg"}));
}

TEST(NpyTest, ReadsEmptyArray) {
  const NpyArray a = ReadNpy(Fixture("f4_empty.npy"));
  EXPECT_EQ(a.shape, (std::vector<int64_t>{0, 3}));
  EXPECT_EQ(a.size(), 0);
  EXPECT_TRUE(a.data.empty());
  EXPECT_TRUE(a.ToDouble().empty());
}

TEST(NpyTest, ReadsVersion2And3Headers) {
  const std::vector<uint8_t> v2 = FixtureBytes("f8_v2.npy");
  EXPECT_EQ(ParseNpyHeader(v2.data(), v2.size(), "v2").major_version, 2);
  EXPECT_EQ(Parse(v2).ToDouble(), (std::vector<double>{1, 3, 5, 7}));
  const std::vector<uint8_t> v3 = FixtureBytes("i8_v3.npy");
  EXPECT_EQ(ParseNpyHeader(v3.data(), v3.size(), "v3").major_version, 3);
  EXPECT_EQ(Parse(v3).ToInt64(), (std::vector<int64_t>{-4, 1, 6}));
}

TEST(NpyTest, SwapsBigEndianData) {
  const std::vector<uint8_t> f8 = FixtureBytes("f8_be.npy");
  EXPECT_TRUE(ParseNpyHeader(f8.data(), f8.size(), "be").big_endian);
  const std::vector<double> d = Parse(f8).ToDouble();
  ASSERT_EQ(d.size(), 6u);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(d[k], 4.0 - 0.75 * k) << k;
  EXPECT_EQ(ReadNpy(Fixture("i4_be.npy")).ToInt64(),
            (std::vector<int64_t>{-7, 999993, 1999993, 2999993}));
  EXPECT_EQ(ReadNpy(Fixture("U_be.npy")).ToStrings(), (std::vector<std::string>{"ab",
                                                                                "\xc3\xa7"
                                                                                "d"}));
}

TEST(NpyTest, RejectsObjectArraysWithClearMessage) {
  try {
    ReadNpy(Fixture("object.npy"));
    FAIL() << "object array accepted";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "descr");
    EXPECT_EQ(e.source(), Fixture("object.npy"));
    EXPECT_NE(std::string(e.what()).find("object arrays"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("unpickling"), std::string::npos) << e.what();
  }
}

TEST(NpyTest, RejectsStructuredDtypes) {
  try {
    ReadNpy(Fixture("structured.npy"));
    FAIL() << "structured dtype accepted";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "descr");
    EXPECT_NE(std::string(e.what()).find("structured dtypes are not supported"), std::string::npos)
        << e.what();
  }
}

TEST(NpyTest, SerializeMatchesNumpyBytes) {
  for (const char* name :
       {"f4_c.npy", "f8_c.npy", "i4_c.npy", "i8_c.npy", "u1_c.npy", "b1_c.npy", "U_c.npy",
        "S_c.npy", "f8_f.npy", "f4_f3d.npy", "i4_f.npy", "f8_0d.npy", "U_0d.npy", "f4_empty.npy"}) {
    const std::vector<uint8_t> numpy = FixtureBytes(name);
    EXPECT_EQ(SerializeNpy(Parse(numpy)), numpy) << name;
  }
}

TEST(NpyTest, RoundTripsEveryConstructor) {
  const std::vector<double> d = {0.5, -1.25, 1e300, -0.0, 7, 8};
  EXPECT_EQ(Parse(SerializeNpy(NpyArray::FromDouble({2, 3}, d))).ToDouble(), d);
  const std::vector<float> f = {1.5f, -2.0f, 3.25f};
  const NpyArray fa = Parse(SerializeNpy(NpyArray::FromFloat({3}, f)));
  EXPECT_EQ(fa.dtype, DType::kFloat32);
  EXPECT_EQ(fa.ToFloat(), f);
  const std::vector<int64_t> i8 = {INT64_MIN, -1, 0, INT64_MAX};
  EXPECT_EQ(Parse(SerializeNpy(NpyArray::FromInt64({2, 2}, i8))).ToInt64(), i8);
  const NpyArray i4 = Parse(SerializeNpy(NpyArray::FromInt32({1, 3}, {-5, 0, 2147483647})));
  EXPECT_EQ(i4.dtype, DType::kInt32);
  EXPECT_EQ(i4.ToInt64(), (std::vector<int64_t>{-5, 0, 2147483647}));
  const NpyArray u1 = Parse(SerializeNpy(NpyArray::FromUInt8({}, {200})));
  EXPECT_EQ(u1.dtype, DType::kUInt8);
  EXPECT_TRUE(u1.shape.empty());
  EXPECT_EQ(u1.ToInt64(), (std::vector<int64_t>{200}));
  const std::vector<std::string> s = {"S001C002P003R002A013", "", "\xf0\x9f\x99\x82 ok"};
  const NpyArray sa = Parse(SerializeNpy(NpyArray::FromStrings({3}, s)));
  EXPECT_EQ(sa.dtype, DType::kUnicode);
  EXPECT_EQ(sa.itemsize, 80u);  // <U20: the longest string.
  EXPECT_EQ(sa.ToStrings(), s);
}

TEST(NpyTest, ConstructorsRejectMismatchedShapes) {
  EXPECT_THROW(NpyArray::FromDouble({2, 2}, {1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(NpyArray::FromFloat({-1}, {}), std::invalid_argument);
  EXPECT_THROW(NpyArray::FromStrings({1}, {"\xff"}), std::invalid_argument);
  NpyArray broken = NpyArray::FromDouble({2}, {1, 2});
  broken.data.pop_back();
  EXPECT_THROW(SerializeNpy(broken), std::invalid_argument);
  EXPECT_THROW(broken.ToDouble(), std::invalid_argument);
}

TEST(NpyTest, HeaderIsPaddedTo64BytesEndingWithNewline) {
  for (const std::vector<int64_t>& shape :
       {std::vector<int64_t>{}, {7}, {123456789, 0}, {1, 2, 3, 1, 2, 3, 1, 2, 3, 2}}) {
    uint64_t n = 1;
    for (int64_t d : shape) n *= static_cast<uint64_t>(d);
    const std::vector<uint8_t> bytes =
        SerializeNpy(NpyArray::FromInt64(shape, std::vector<int64_t>(n, 3)));
    const NpyHeader h = ParseNpyHeader(bytes.data(), bytes.size(), "padded");
    EXPECT_EQ(h.major_version, 1);
    EXPECT_EQ(h.data_offset % 64, 0u);
    EXPECT_EQ(bytes[h.data_offset - 1], '\n');
    EXPECT_EQ(h.shape, shape);
  }
}

TEST(NpyTest, WritesVersion2WhenHeaderExceeds65535) {
  // 30000 unit dimensions make a header of about 90 KB.
  const std::vector<int64_t> shape(30000, 1);
  const std::vector<uint8_t> bytes = SerializeNpy(NpyArray::FromDouble(shape, {2.5}));
  EXPECT_EQ(bytes[6], 2);
  const NpyHeader h = ParseNpyHeader(bytes.data(), bytes.size(), "v2");
  EXPECT_EQ(h.major_version, 2);
  EXPECT_GT(h.data_offset, 65535u);
  EXPECT_EQ(h.data_offset % 64, 0u);
  EXPECT_EQ(h.shape.size(), 30000u);
  EXPECT_EQ(Parse(bytes).ToDouble(), (std::vector<double>{2.5}));
}

TEST(NpyTest, ParsesHeaderKeysInAnyOrderWithSpacesAndDoubleQuotes) {
  const std::vector<uint8_t> data = {1, 0, 0, 0, 2, 0, 0, 0};
  const NpyArray a =
      Parse(MakeNpy("{ \"shape\" : ( 2 , ) ,\t'fortran_order':False,\"descr\":'<i4' ,}", data));
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2}));
  EXPECT_EQ(a.ToInt64(), (std::vector<int64_t>{1, 2}));
  // No trailing comma, shape "(1, 2)" with no spaces, descr without byte order.
  const NpyArray b = Parse(MakeNpy("{'descr':'i4','fortran_order':True,'shape':(1,2)}", data));
  EXPECT_TRUE(b.fortran_order);
  EXPECT_EQ(b.ToInt64(), (std::vector<int64_t>{1, 2}));
}

TEST(NpyTest, AcceptsPython2LongSuffixOnlyBeforeVersion3) {
  const std::vector<uint8_t> data(16, 0);
  const std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2L, 2L), }";
  EXPECT_EQ(Parse(MakeNpy(dict, data, 1)).shape, (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(Parse(MakeNpy(dict, data, 2)).shape, (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(ErrorField(MakeNpy(dict, data, 3)), "header");
}

TEST(NpyTest, RejectsEveryTruncationOfAValidFile) {
  for (const char* name : {"f4_c.npy", "U_c.npy", "f8_v2.npy", "f4_empty.npy", "f8_f.npy"}) {
    const std::vector<uint8_t> whole = FixtureBytes(name);
    for (size_t n = 0; n < whole.size(); ++n) {
      const std::vector<uint8_t> cut(whole.begin(), whole.begin() + n);
      EXPECT_NE(ErrorField(cut), "") << name << " cut to " << n << " bytes";
    }
  }
  std::string message;
  EXPECT_EQ(ErrorField(FixtureBytes("truncated.npy"), &message), "data");
  EXPECT_NE(message.find("needs 12 x 4 bytes, only 43 follow"), std::string::npos) << message;
}

// ReadNpy reads the header and the data separately: it must agree with
// ParseNpy on whole files, long headers and every truncation.
TEST(NpyTest, ReadNpyAgreesWithParseNpy) {
  TempDir dir;
  const std::string path = dir.File("x.npy");
  const std::vector<uint8_t> long_header =
      SerializeNpy(NpyArray::FromDouble(std::vector<int64_t>(3000, 1), {-1.5}));
  ASSERT_GT(long_header.size(), 4096u);
  std::vector<std::vector<uint8_t>> files = {FixtureBytes("f8_be.npy"), FixtureBytes("U_c.npy"),
                                             FixtureBytes("f4_f3d.npy"), long_header};
  for (const std::vector<uint8_t>& whole : files) {
    for (size_t n : {whole.size(), whole.size() - 1, whole.size() / 2, size_t{9}, size_t{0}}) {
      const std::vector<uint8_t> bytes(whole.begin(), whole.begin() + n);
      WriteFileAtomic(path, bytes.data(), bytes.size());
      const std::string field = ErrorField(bytes);
      if (field.empty()) {
        const NpyArray a = ReadNpy(path), b = Parse(bytes);
        EXPECT_EQ(a.shape, b.shape);
        EXPECT_EQ(a.data, b.data);
        EXPECT_EQ(a.fortran_order, b.fortran_order);
      } else {
        try {
          ReadNpy(path);
          ADD_FAILURE() << "ReadNpy accepted " << n << " bytes";
        } catch (const core::InputError& e) {
          EXPECT_EQ(e.field(), field) << n;
        }
      }
    }
  }
}

TEST(NpyTest, RejectsBadMagicAndVersion) {
  std::vector<uint8_t> bytes = FixtureBytes("f4_c.npy");
  std::vector<uint8_t> bad = bytes;
  bad[1] = 'X';
  EXPECT_EQ(ErrorField(bad), "magic");
  EXPECT_EQ(ErrorField({'P', 'K', 3, 4, 0, 0, 0, 0, 0, 0}), "magic");
  bad = bytes;
  bad[6] = 4;
  EXPECT_EQ(ErrorField(bad), "version");
  bad = bytes;
  bad[7] = 1;
  EXPECT_EQ(ErrorField(bad), "version");
  bad = bytes;
  bad[8] = 0xff;  // Header length past the end.
  bad[9] = 0xff;
  EXPECT_EQ(ErrorField(bad), "header_len");
}

TEST(NpyTest, RejectsMalformedHeaderDicts) {
  const std::vector<uint8_t> data(64, 0);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{'descr': '<f8', 'shape': (2,), }", "header"},  // Missing key.
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2,), 'x': 1}", "header"},  // Extra.
      {"{'descr': '<f8', 'fortran_order': False, 'shape': [2], }", "shape"},          // A list.
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2), }", "shape"},  // Not a tuple.
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (-2,), }", "shape"},
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2.0,), }", "header"},
      {"{'descr': '<f8', 'fortran_order': 0, 'shape': (2,), }", "fortran_order"},
      {"{'descr': 8, 'fortran_order': False, 'shape': (2,), }", "descr"},
      {"{'descr': '<f8, 'fortran_order': False, 'shape': (2,), }", "header"},  // Quote.
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2,), } x", "header"},
      {"['descr', '<f8']", "header"},  // Not a dict.
      {"{'descr': '<f8', 'descr': '<f8', 'fortran_order': False, 'shape': (2,)}", "header"},
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999,), }", "header"},
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2,), ", "header"},   // Unclosed.
      {"{'descr': '<f8', 'fortran_order': false, 'shape': (2,), }", "header"},  // Bad name.
      {"{1: '<f8'}", "header"},
      {"", "header"},
      {std::string(200, '(') + std::string(200, ')'), "header"},  // Too deep.
  };
  for (const auto& [dict, field] : cases) {
    std::string message;
    EXPECT_EQ(ErrorField(MakeNpy(dict, data), &message), field) << dict << "\n" << message;
  }
}

TEST(NpyTest, RejectsUnsupportedDtypes) {
  const std::vector<uint8_t> data(64, 0);
  for (const char* descr : {"<f2", "<c16", "<i2", "<u8", "<M8[ns]", "|V8", "<U0", "x", ""}) {
    std::string message;
    const std::string dict =
        std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (2,), }";
    EXPECT_EQ(ErrorField(MakeNpy(dict, data), &message), "descr") << descr;
    EXPECT_NE(message.find("not supported"), std::string::npos) << message;
  }
}

TEST(NpyTest, RejectsShapeOverflowWithoutAllocating) {
  std::string message;
  EXPECT_EQ(ErrorField(MakeNpy("{'descr': '<f8', 'fortran_order': False, "
                               "'shape': (4611686018427387904, 4611686018427387904), }"),
                       &message),
            "shape");
  EXPECT_NE(message.find("overflows"), std::string::npos) << message;
  // The count fits in 64 bits but count * itemsize does not.
  EXPECT_EQ(ErrorField(MakeNpy("{'descr': '<f8', 'fortran_order': False, "
                               "'shape': (1152921504606846976, 4), }"),
                       &message),
            "data");
  EXPECT_NE(message.find("more than 2^64"), std::string::npos) << message;
  // A zero dimension makes the array empty whatever the other dimensions are.
  EXPECT_EQ(Parse(MakeNpy("{'descr': '<f8', 'fortran_order': False, "
                          "'shape': (4611686018427387904, 0), }"))
                .size(),
            0);
}

TEST(NpyTest, RejectsHugeDeclaredSizeWithoutAllocating) {
  std::string message;
  EXPECT_EQ(ErrorField(MakeNpy("{'descr': '<f8', 'fortran_order': False, "
                               "'shape': (1000000000000,), }",
                               std::vector<uint8_t>(16, 0)),
                       &message),
            "data");
  EXPECT_NE(message.find("needs 1000000000000 x 8 bytes, only 16 follow"), std::string::npos)
      << message;
  EXPECT_EQ(ErrorField(MakeNpy("{'descr': '<U100000000000', 'fortran_order': False, "
                               "'shape': (), }")),
            "data");
}

TEST(NpyTest, ToInt64RejectsNonIntegralFloatsAndStringsRejectNumbers) {
  EXPECT_EQ(NpyArray::FromDouble({3}, {1, -2, 3e15}).ToInt64(),
            (std::vector<int64_t>{1, -2, 3000000000000000}));
  EXPECT_THROW(NpyArray::FromDouble({1}, {0.5}).ToInt64(), core::InputError);
  EXPECT_THROW(NpyArray::FromDouble({1}, {NAN}).ToInt64(), core::InputError);
  EXPECT_THROW(NpyArray::FromDouble({1}, {9.3e18}).ToInt64(), core::InputError);
  EXPECT_THROW(NpyArray::FromStrings({1}, {"a"}).ToDouble(), core::InputError);
  EXPECT_THROW(NpyArray::FromDouble({1}, {1}).ToStrings(), core::InputError);
}

TEST(NpyTest, WriteNpyReplacesTheFileAtomically) {
  TempDir dir;
  const std::string path = dir.File("a.npy");
  WriteNpy(path, NpyArray::FromDouble({2}, {1, 2}));
  WriteNpy(path, NpyArray::FromDouble({3}, {4, 5, 6}));
  EXPECT_EQ(ReadNpy(path).ToDouble(), (std::vector<double>{4, 5, 6}));
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "a.npy");
  }
  EXPECT_EQ(files, 1);
  EXPECT_THROW(WriteNpy(dir.File("missing/a.npy"), NpyArray::FromDouble({1}, {1})),
               core::InputError);
  EXPECT_THROW(ReadNpy(dir.File("absent.npy")), core::InputError);
  EXPECT_THROW(ReadFileBytes(dir.path()), core::InputError);
}

TEST(NpyTest, NumpyLoadsOurFiles) {
  if (!PythonHasNumpy()) GTEST_SKIP() << "/usr/bin/python3 has no numpy";
  TempDir dir;
  WriteNpy(dir.File("f4.npy"), NpyArray::FromFloat({2, 2}, {0.5f, -1.5f, 2.0f, 1e-3f}));
  // Column-major data of [[0, 1, 2], [3, 4, 5]].
  NpyArray fortran = NpyArray::FromDouble({2, 3}, {0, 3, 1, 4, 2, 5});
  fortran.fortran_order = true;
  WriteNpy(dir.File("f8_f.npy"), fortran);
  WriteNpy(dir.File("i8_0d.npy"), NpyArray::FromInt64({}, {-42}));
  WriteNpy(dir.File("u1.npy"), NpyArray::FromUInt8({3}, {0, 128, 255}));
  WriteNpy(dir.File("U.npy"), NpyArray::FromStrings({2}, {"h\xc3\xa9llo", ""}));
  WriteNpy(dir.File("empty.npy"), NpyArray::FromInt32({0, 3}, {}));
  const std::string script =
      "import numpy as np, sys, os\n"
      "d = '" +
      dir.path() +
      "'\n"
      "L = lambda n: np.load(os.path.join(d, n), allow_pickle=False)\n"
      "a = L('f4.npy'); assert a.dtype == np.float32\n"
      "assert (a == np.float32([[0.5, -1.5], [2.0, 1e-3]])).all()\n"
      "b = L('f8_f.npy'); assert b.flags.f_contiguous\n"
      "assert (b == np.arange(6.0).reshape(2, 3)).all()\n"
      "c = L('i8_0d.npy'); assert c.shape == () and c == -42\n"
      "assert c.dtype == np.int64\n"
      "assert (L('u1.npy') == np.uint8([0, 128, 255])).all()\n"
      "u = L('U.npy'); assert u.dtype == np.dtype('<U5')\n"
      "assert list(u) == ['h\\u00e9llo', '']\n"
      "e = L('empty.npy'); assert e.shape == (0, 3) and e.dtype == np.int32\n"
      "print('numpy read', len(os.listdir(d)) - 1, 'files')\n";
  EXPECT_EQ(RunPython(dir, script), 0);
}

}  // namespace
}  // namespace dsag::formats
