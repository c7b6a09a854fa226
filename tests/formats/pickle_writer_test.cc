// The joblib writer against files the real joblib wrote
// (scripts/make_pickle_fixtures.py -> tests/fixtures/pickle/).
#include "formats/pickle_writer.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "formats/npy.h"

namespace dsag::formats {
namespace {

using V = PickleValue;

std::string Fixture(const std::string& name) {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return std::string(root != nullptr ? root : ".") + "/tests/fixtures/pickle/" + name;
}

int64_t Product(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

// C-order values k * scale + offset, as the fixture script's ramp(); with
// `fortran` the bytes are laid out in Fortran order, as NumPy stores
// order="F" arrays.
template <typename T>
NpyArray Ramp(DType dtype, std::vector<int64_t> shape, double scale = 1.0, double offset = 0.0,
              bool fortran = false) {
  const int64_t n = Product(shape);
  std::vector<T> c(n);
  for (int64_t k = 0; k < n; ++k) c[k] = static_cast<T>(static_cast<double>(k) * scale + offset);
  std::vector<T> out = c;
  if (fortran) {
    // Element with C index (i0, i1, ...) goes to F position sum(i_k * prod(shape[:k])).
    for (int64_t k = 0; k < n; ++k) {
      int64_t rem = k, f = 0, stride = 1;
      std::vector<int64_t> idx(shape.size());
      for (size_t a = shape.size(); a-- > 0;) {
        idx[a] = rem % shape[a];
        rem /= shape[a];
      }
      for (size_t a = 0; a < shape.size(); ++a) {
        f += idx[a] * stride;
        stride *= shape[a];
      }
      out[f] = c[k];
    }
  }
  NpyArray a;
  a.dtype = dtype;
  a.itemsize = sizeof(T);
  a.shape = std::move(shape);
  a.fortran_order = fortran;
  a.data.resize(n * sizeof(T));
  if (n > 0) std::memcpy(a.data.data(), out.data(), a.data.size());
  return a;
}

V Str(const char* s) { return V::String(s); }

V VibeTrack(int64_t n, double first_frame) {
  V d = V::Dict();
  d.Set(Str("pred_cam"), V::Array(Ramp<float>(DType::kFloat32, {n, 3}, 0.5, 1.0)));
  d.Set(Str("orig_cam"), V::Array(Ramp<double>(DType::kFloat64, {n, 4}, 0.25, -1.0, true)));
  d.Set(Str("verts"), V::Array(Ramp<float>(DType::kFloat32, {n, 5, 3}, 0.0, 0.0)));
  d.Set(Str("pose"), V::Array(Ramp<float>(DType::kFloat32, {n, 72}, 0.01, 0.0)));
  d.Set(Str("betas"), V::Array(Ramp<float>(DType::kFloat32, {n, 10}, -0.1, 0.5)));
  d.Set(Str("joints3d"), V::Array(Ramp<float>(DType::kFloat32, {n, 49, 3}, 0.001, -0.2)));
  d.Set(Str("joints2d"), V::None());
  d.Set(Str("joints2d_img_coord"), V::Array(Ramp<float>(DType::kFloat32, {n, 49, 2}, 2.0, 100.0)));
  d.Set(Str("bboxes"), V::Array(Ramp<float>(DType::kFloat32, {n, 4}, 10.0, 50.0)));
  d.Set(Str("frame_ids"), V::Array(Ramp<int64_t>(DType::kInt64, {n}, 1.0, first_frame)));
  return d;
}

V VibeLike() {
  V d = V::Dict();
  d.Set(V::Int(1), VibeTrack(3, 10));
  d.Set(V::Int(4), VibeTrack(1, 40));
  return d;
}

V Mixed() {
  V d = V::Dict();
  d.Set(Str("text"), Str("h\xc3\xa9llo \xc3\xbc"));
  d.Set(Str("long_text"), V::String(std::string(300, 'x')));
  d.Set(Str("flag"), V::Bool(true));
  d.Set(Str("off"), V::Bool(false));
  d.Set(Str("none"), V::None());
  d.Set(Str("small"), V::Int(7));
  d.Set(Str("medium"), V::Int(300));
  d.Set(Str("large"), V::Int(70000));
  d.Set(Str("neg"), V::Int(-5));
  d.Set(Str("minint"), V::Int(-2147483648LL));
  d.Set(Str("huge"), V::Int(int64_t{1} << 40));
  d.Set(Str("hugeneg"), V::Int(-(int64_t{1} << 40)));
  d.Set(Str("x"), V::Float(1.5));
  d.Set(Str("list"), V::List({V::Int(1), Str("a"), V::None()}));
  d.Set(Str("one"), V::List({V::Int(2)}));
  d.Set(Str("empty_list"), V::List());
  d.Set(Str("tuple"), V::Tuple({V::Int(1), V::Int(2), V::Int(3), V::Int(4)}));
  d.Set(Str("pair"), V::Tuple({V::Int(1), Str("b")}));
  d.Set(Str("empty_tuple"), V::Tuple());
  d.Set(Str("u1"), V::Array(Ramp<uint8_t>(DType::kUInt8, {5})));
  NpyArray b1;
  b1.dtype = DType::kBool;
  b1.itemsize = 1;
  b1.shape = {3};
  b1.data = {1, 0, 1};
  d.Set(Str("b1"), V::Array(b1));
  d.Set(Str("i4"), V::Array(Ramp<int32_t>(DType::kInt32, {2, 3}, -1.0, 0.0, true)));
  d.Set(Str("zero_size"), V::Array(Ramp<float>(DType::kFloat32, {0, 3})));
  d.Set(Str("scalar"), V::Array(NpyArray::FromDouble({}, {2.5})));
  d.Set(Str("U"), V::Array(NpyArray::FromStrings({2}, {"ab", "cde"})));
  NpyArray s;
  s.dtype = DType::kBytes;
  s.itemsize = 2;
  s.shape = {2};
  s.data = {'x', 'y', 'z', 0};
  d.Set(Str("S"), V::Array(s));
  d.Set(Str("f8"), V::Array(Ramp<double>(DType::kFloat64, {2}, 1.0, 0.5)));
  V b = V::Dict();
  b.Set(Str("b"), V::Dict());
  V a = V::Dict();
  a.Set(Str("a"), b);
  d.Set(Str("nested"), a);
  d.Set(Str("repeat"), Str("text"));
  return d;
}

V Large() {
  V d = V::Dict();
  for (int i = 0; i < 1500; ++i) {
    char key[16];
    std::snprintf(key, sizeof(key), "key_%04d", i);
    d.Set(Str(key), V::Int(i));
  }
  d.Set(Str("first"), V::Array(Ramp<float>(DType::kFloat32, {4})));
  V items = V::List();
  for (int i = 0; i < 1001; ++i) items.Append(V::Int(i));
  d.Set(Str("items"), items);
  d.Set(Str("big_string"), V::String(std::string(70000, 'y')));
  d.Set(Str("second"), V::Array(Ramp<double>(DType::kFloat64, {2, 2}, 2.0, 0.0)));
  return d;
}

// Our bytes against joblib's; on a mismatch names the first differing offset.
void ExpectSameBytes(const std::vector<uint8_t>& ours, const std::string& fixture) {
  const std::vector<uint8_t> theirs = ReadFileBytes(Fixture(fixture));
  size_t i = 0;
  while (i < ours.size() && i < theirs.size() && ours[i] == theirs[i]) ++i;
  EXPECT_EQ(i, theirs.size()) << fixture << ": first difference at byte " << i << " (ours "
                              << ours.size() << " bytes, joblib " << theirs.size() << ")";
  EXPECT_EQ(ours.size(), theirs.size()) << fixture;
}

TEST(PickleWriterTest, MatchesJoblib12BytesForVibeLikeTracks) {
  ExpectSameBytes(SerializeJoblib(VibeLike(), JoblibWriteOptions::Joblib12()), "vibe_like_new.pkl");
}

TEST(PickleWriterTest, MatchesJoblib014BytesForVibeLikeTracks) {
  ExpectSameBytes(SerializeJoblib(VibeLike(), JoblibWriteOptions::Joblib014()),
                  "vibe_like_old.pkl");
}

TEST(PickleWriterTest, MatchesJoblibCompressedFilesByteForByte) {
  JoblibWriteOptions zlib3 = JoblibWriteOptions::Joblib12();
  zlib3.compression = JoblibCompression::kZlib;
  zlib3.compression_level = 3;
  ExpectSameBytes(SerializeJoblib(VibeLike(), zlib3), "vibe_like_new_zlib3.pkl");
  JoblibWriteOptions gzip6 = JoblibWriteOptions::Joblib014();
  gzip6.compression = JoblibCompression::kGzip;
  gzip6.compression_level = 6;
  ExpectSameBytes(SerializeJoblib(VibeLike(), gzip6), "vibe_like_old_gzip6.pkl");
  const std::vector<uint8_t> z = SerializeJoblib(VibeLike(), zlib3);
  EXPECT_EQ(z[0], 0x78);
  const std::vector<uint8_t> g = SerializeJoblib(VibeLike(), gzip6);
  EXPECT_EQ(g[0], 0x1f);
  EXPECT_EQ(g[1], 0x8b);
  zlib3.compression_level = 0;
  EXPECT_THROW(SerializeJoblib(VibeLike(), zlib3), std::invalid_argument);
}

TEST(PickleWriterTest, DefaultIsVibesPinnedJoblib) {
  const std::vector<uint8_t> bytes = SerializeJoblib(VibeLike());
  ASSERT_GE(bytes.size(), 2u);
  EXPECT_EQ(bytes[0], 0x80);
  EXPECT_EQ(bytes[1], 3);
  EXPECT_EQ(bytes, SerializeJoblib(VibeLike(), JoblibWriteOptions::Joblib014()));
}

TEST(PickleWriterTest, MatchesJoblibBytesForEveryValueKind) {
  ExpectSameBytes(SerializeJoblib(Mixed(), JoblibWriteOptions::Joblib12()), "mixed_new.pkl");
  ExpectSameBytes(SerializeJoblib(Mixed(), JoblibWriteOptions::Joblib014()), "mixed_old.pkl");
}

TEST(PickleWriterTest, MatchesJoblibBytesAcrossFramesBatchesAndLongMemoIndices) {
  ExpectSameBytes(SerializeJoblib(Large(), JoblibWriteOptions::Joblib12()), "large_new.pkl");
  ExpectSameBytes(SerializeJoblib(Large(), JoblibWriteOptions::Joblib014()), "large_old.pkl");
}

// Finds `needle` in `hay` and returns its offset, or npos.
size_t FindBytes(const std::vector<uint8_t>& hay, const std::vector<uint8_t>& needle) {
  for (size_t i = 0; i + needle.size() <= hay.size(); ++i)
    if (std::memcmp(hay.data() + i, needle.data(), needle.size()) == 0) return i;
  return std::string::npos;
}

TEST(PickleWriterTest, AlignedVariantPutsEveryArrayAtAMultipleOf16) {
  // Arrays after string keys of every length, so the pads take many values.
  V d = V::Dict();
  std::vector<NpyArray> arrays;
  for (int i = 0; i < 20; ++i) {
    arrays.push_back(Ramp<double>(DType::kFloat64, {3}, 1.0, 1000.0 * (i + 1)));
    d.Set(V::String(std::string(i + 1, 'k')), V::Array(arrays.back()));
  }
  const std::vector<uint8_t> aligned = SerializeJoblib(d, JoblibWriteOptions::Joblib12());
  const std::vector<uint8_t> plain = SerializeJoblib(d, JoblibWriteOptions::Joblib014());
  int misaligned_plain = 0;
  for (const NpyArray& a : arrays) {
    const size_t at = FindBytes(aligned, a.data);
    ASSERT_NE(at, std::string::npos);
    EXPECT_EQ(at % 16, 0u);
    // The pad-length byte p and p bytes 0xFF sit right before the data.
    size_t pad = 0;
    while (pad < 17 && aligned[at - 1 - pad] == 0xff) ++pad;
    EXPECT_GE(pad, 1u);
    EXPECT_LE(pad, 16u);
    EXPECT_EQ(aligned[at - 1 - pad], pad);
    const size_t at_plain = FindBytes(plain, a.data);
    ASSERT_NE(at_plain, std::string::npos);
    if (at_plain % 16 != 0) ++misaligned_plain;
  }
  EXPECT_GT(misaligned_plain, 0) << "the unaligned variant should not pad";
  EXPECT_EQ(FindBytes(plain, {'n', 'u', 'm', 'p', 'y', '_', 'a', 'r', 'r', 'a', 'y'}),
            std::string::npos);
}

TEST(PickleWriterTest, RejectsUnsupportedProtocol) {
  JoblibWriteOptions options;
  options.protocol = 5;
  EXPECT_NE(options.Check(), "");
  EXPECT_THROW(SerializeJoblib(V::None(), options), std::invalid_argument);
}

TEST(PickleWriterTest, RejectsArrayWhoseBytesDoNotMatchItsShape) {
  NpyArray a = NpyArray::FromFloat({2, 2}, {1, 2, 3, 4});
  a.shape = {2, 3};
  EXPECT_THROW(SerializeJoblib(V::Array(a)), std::logic_error);
}

TEST(PickleWriterTest, DictRefusesKeysPythonWouldMerge) {
  V d = V::Dict();
  d.Set(V::Int(1), V::None());
  EXPECT_THROW(d.Set(V::Bool(true), V::None()), std::logic_error);
  EXPECT_THROW(d.Set(V::Float(1.0), V::None()), std::logic_error);
  EXPECT_THROW(d.Set(V::List(), V::None()), std::logic_error);
  d.Set(V::Int(2), V::None());
  EXPECT_EQ(d.dict_size(), 2u);
  EXPECT_THROW(V::List().Set(V::Int(1), V::None()), std::logic_error);
}

TEST(PickleWriterTest, FindsValuesByStringKey) {
  const V v = VibeLike();
  ASSERT_EQ(v.dict_size(), 2u);
  const V* pose = v.dict_value(0).Find("pose");
  ASSERT_NE(pose, nullptr);
  EXPECT_EQ(pose->array().shape, (std::vector<int64_t>{3, 72}));
  EXPECT_EQ(v.dict_value(0).Find("nope"), nullptr);
}

}  // namespace
}  // namespace dsag::formats
