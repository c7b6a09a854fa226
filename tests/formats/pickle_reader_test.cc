// The pickle / joblib reader against files the real producers wrote
// (scripts/make_joblib_fixtures.py -> tests/fixtures/joblib/), against the
// joblib writer (formats/pickle_writer.h), and against hand-assembled
// malformed pickles.
#include "formats/pickle_reader.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <new>
#include <string>
#include <vector>

#include "core/error.h"
#include "formats/npy.h"
#include "formats/pickle_writer.h"

// The largest single allocation since the last reset, so tests can show that
// a huge length in a file is rejected before anything that size is allocated.
namespace {
std::atomic<size_t> g_largest_allocation{0};

void* CountedAlloc(size_t n) {
  size_t seen = g_largest_allocation.load(std::memory_order_relaxed);
  while (n > seen && !g_largest_allocation.compare_exchange_weak(seen, n)) {
  }
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(size_t n) { return CountedAlloc(n); }
void* operator new[](size_t n) { return CountedAlloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }

namespace dsag::formats {
namespace {

using core::InputError;
using V = UnpickledValue;
using Kind = UnpickledValue::Kind;

std::string Fixture(const std::string& name, const std::string& folder = "joblib") {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return std::string(root != nullptr ? root : ".") + "/tests/fixtures/" + folder + "/" + name;
}

std::vector<uint8_t> FixtureBytes(const std::string& name) { return ReadFileBytes(Fixture(name)); }

V Parse(const std::vector<uint8_t>& bytes, const PickleReadOptions& options = {}) {
  return ParseJoblib(bytes.data(), bytes.size(), "test.pkl", options);
}

// The InputError message `fn` throws ("" when it does not throw one).
std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string ParseError(const std::vector<uint8_t>& bytes, const PickleReadOptions& options = {}) {
  return ErrorOf([&] { Parse(bytes, options); });
}

size_t LargestAllocationDuring(const std::function<void()>& fn) {
  g_largest_allocation = 0;
  fn();
  return g_largest_allocation.load();
}

int64_t Product(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

// The fixture script's ramp(): C-order element k is T(k * scale + offset).
template <typename T>
void ExpectRamp(const NpyArray& a, DType dtype, const std::vector<int64_t>& shape, double scale,
                double offset, bool fortran, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.dtype, dtype);
  ASSERT_EQ(a.shape, shape);
  EXPECT_EQ(a.fortran_order, fortran);
  ASSERT_EQ(a.data.size(), static_cast<size_t>(Product(shape)) * sizeof(T));
  const std::vector<double> values = a.ToDouble();  // C order whatever the file order.
  for (int64_t k = 0; k < Product(shape); ++k) {
    const double expected =
        static_cast<double>(static_cast<T>(static_cast<double>(k) * scale + offset));
    ASSERT_EQ(values[k], expected) << "element " << k;
  }
}

// vibe_track() of the fixture script.
void ExpectVibeTrack(const UnpickledRef& track, int64_t id, int64_t n, int64_t first_frame) {
  SCOPED_TRACE("track " + std::to_string(id));
  const double bias = 0.5 * static_cast<double>(id);
  EXPECT_EQ(track.StringKeys(),
            (std::vector<std::string>{"pred_cam", "orig_cam", "verts", "pose", "betas", "joints3d",
                                      "joints2d", "joints2d_img_coord", "bboxes", "frame_ids"}));
  ExpectRamp<float>(track.Key("pred_cam").Array(), DType::kFloat32, {n, 3}, 0.5, 1.0 + bias, false,
                    "pred_cam");
  ExpectRamp<double>(track.Key("orig_cam").Array(), DType::kFloat64, {n, 4}, 0.25, -1.0 + bias,
                     true, "orig_cam");
  ExpectRamp<float>(track.Key("verts").Array(), DType::kFloat32, {n, 4, 3}, 0.125, 0.0 + bias,
                    false, "verts");
  ExpectRamp<float>(track.Key("pose").Array({-1, 72}), DType::kFloat32, {n, 72}, 0.01, -0.3 + bias,
                    false, "pose");
  ExpectRamp<float>(track.Key("betas").Array(), DType::kFloat32, {n, 10}, -0.1, 0.5 + bias, false,
                    "betas");
  ExpectRamp<float>(track.Key("joints3d").Array({-1, 49, 3}), DType::kFloat32, {n, 49, 3}, 0.001,
                    -0.2 + bias, false, "joints3d");
  EXPECT_TRUE(track.Key("joints2d").IsNone());
  ExpectRamp<float>(track.Key("joints2d_img_coord").Array(), DType::kFloat32, {n, 49, 2}, 2.0,
                    100.0 + bias, false, "joints2d_img_coord");
  ExpectRamp<float>(track.Key("bboxes").Array(), DType::kFloat32, {n, 4}, 10.0, 50.0 + bias, false,
                    "bboxes");
  ExpectRamp<int64_t>(track.Key("frame_ids").Array(), DType::kInt64, {n}, 1.0,
                      static_cast<double>(first_frame), false, "frame_ids");
}

void ExpectVibeLike(const V& root, const std::string& name) {
  const UnpickledRef ref(root, name);
  ASSERT_EQ(ref.IntKeys(), (std::vector<int64_t>{1, 300}));
  ExpectVibeTrack(ref.Key(1), 1, 3, 0);
  ExpectVibeTrack(ref.Key(300), 300, 2, 17);
}

// --- every joblib variant ---

class JoblibVariantTest : public ::testing::TestWithParam<const char*> {};

TEST_P(JoblibVariantTest, ReadsVibeTracks) {
  const std::string name = GetParam();
  ExpectVibeLike(ReadJoblib(Fixture(name)), name);
}

INSTANTIATE_TEST_SUITE_P(AllVariants, JoblibVariantTest,
                         ::testing::Values("vibe_p4.pkl", "vibe_p3.pkl", "vibe_p5.pkl",
                                           "vibe_p3_joblib014.pkl", "vibe_p3_joblib014_gzip3.pkl",
                                           "vibe_p4_zlib3.pkl", "vibe_p4_gzip3.pkl"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           std::string s = info.param;
                           s = s.substr(0, s.find('.'));
                           return s;
                         });

TEST(PickleReaderTest, KeepsOrigCamBytesInFortranOrder) {
  const V root = ReadJoblib(Fixture("vibe_p3_joblib014.pkl"));
  const NpyArray& cam = UnpickledRef(root, "f").Key(1).Key("orig_cam").Array();
  ASSERT_TRUE(cam.fortran_order);
  // File order is column-major: the second stored value is row 1, column 0,
  // which is C-order element 4 of the (3, 4) ramp.
  double second;
  std::memcpy(&second, cam.data.data() + 8, 8);
  EXPECT_EQ(second, 4 * 0.25 + (-1.0 + 0.5));
}

TEST(PickleReaderTest, CompressedAndPlainFilesGiveEqualValues) {
  const V plain = ReadJoblib(Fixture("vibe_p4.pkl"));
  EXPECT_EQ(ReadJoblib(Fixture("vibe_p4_zlib3.pkl")), plain);
  EXPECT_EQ(ReadJoblib(Fixture("vibe_p4_gzip3.pkl")), plain);
  EXPECT_EQ(ReadJoblib(Fixture("vibe_p3_joblib014.pkl")), plain);
  EXPECT_EQ(ReadJoblib(Fixture("vibe_p3_joblib014_gzip3.pkl")), plain);
}

TEST(PickleReaderTest, RejectsXzFilesNamingTheCompressor) {
  const std::string error = ErrorOf([] { ReadJoblib(Fixture("vibe_p4_xz3.pkl")); });
  EXPECT_NE(error.find("vibe_p4_xz3.pkl"), std::string::npos) << error;
  EXPECT_NE(error.find("xz-compressed"), std::string::npos) << error;
}

TEST(PickleReaderTest, RejectsOtherCompressorsByTheirMagic) {
  const std::vector<std::pair<std::vector<uint8_t>, std::string>> cases = {
      {{'B', 'Z', 'h', '9', 0x31, 0x41}, "bz2"},
      {{0x5d, 0x00, 0x00, 0x80, 0x00}, "lzma"},
      {{0x04, 0x22, 0x4d, 0x18, 0x64}, "lz4"},
      {{'Z', 'F', '0', 'x'}, "'ZF'"},
  };
  for (const auto& [bytes, name] : cases)
    EXPECT_NE(ParseError(bytes).find(name), std::string::npos) << name << ": " << ParseError(bytes);
}

TEST(PickleReaderTest, RejectsObjectArraysInJoblibFiles) {
  const std::string error = ErrorOf([] { ReadJoblib(Fixture("object_array.pkl")); });
  EXPECT_NE(error.find("object arrays"), std::string::npos) << error;
  EXPECT_NE(error.find("'O8'"), std::string::npos) << error;
}

TEST(PickleReaderTest, RejectsObjectArraysInPlainPickles) {
  const std::string error = ErrorOf([] { ReadJoblib(Fixture("object_array_plain.pkl")); });
  EXPECT_NE(error.find("object arrays"), std::string::npos) << error;
}

TEST(PickleReaderTest, RejectsOsSystemByNameWithoutRunningIt) {
  // The command the fixture's REDUCE would run (see the fixture script).
  const char* marker = "/tmp/dsag_pickle_reader_executed_os_system";
  std::remove(marker);
  const std::string error = ErrorOf([] { ReadJoblib(Fixture("os_system.pkl")); });
  EXPECT_NE(error.find("global 'posix.system' is not allowed"), std::string::npos) << error;
  EXPECT_NE(error.find("(GLOBAL)"), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(marker));
}

// --- a small assembler for hand-made pickles ---

class Ops {
 public:
  explicit Ops(int protocol = 3) {
    if (protocol > 0) Op(0x80).Byte(protocol);
  }
  Ops& Op(uint8_t op) { return Byte(op); }
  Ops& Byte(int b) {
    bytes_.push_back(static_cast<uint8_t>(b));
    return *this;
  }
  Ops& Le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) Byte(static_cast<int>((v >> (8 * i)) & 0xff));
    return *this;
  }
  Ops& Raw(const std::string& s) {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    return *this;
  }
  Ops& Raw(const std::vector<uint8_t>& b) {
    bytes_.insert(bytes_.end(), b.begin(), b.end());
    return *this;
  }
  Ops& Str(const std::string& s) { return Op('X').Le(s.size(), 4).Raw(s); }
  Ops& Int(int32_t v) { return Op('J').Le(static_cast<uint32_t>(v), 4); }
  Ops& Global(const std::string& module, const std::string& name) {
    return Op('c').Raw(module + "\n" + name + "\n");
  }
  // numpy.dtype(descr, False, True) then BUILD of its state tuple.
  Ops& Dtype(const std::string& descr, const std::string& order = "<", int32_t elsize = -1) {
    Global("numpy", "dtype").Str(descr).Op(0x89).Op(0x88).Op(0x87).Op('R');
    return Op('(').Int(3).Str(order).Op('N').Op('N').Op('N').Int(elsize).Int(-1).Int(0).Op('t').Op(
        'b');
  }
  size_t size() const { return bytes_.size(); }
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

// One joblib array: NumpyArrayWrapper state, BUILD, padding, data, STOP.
struct Wrapper {
  std::vector<int32_t> shape = {2};
  std::string descr = "f8";
  std::string byteorder = "<";
  std::string order = "C";
  int alignment = 16;  // 0: no alignment key (joblib 0.14); -1: key set to None.
  uint8_t pad_fill = 0xff;
  std::string extra_key;  // An attribute joblib never writes.
  std::vector<uint8_t> data = std::vector<uint8_t>(16, 0);

  std::vector<uint8_t> Bytes() const {
    Ops o;
    o.Global("joblib.numpy_pickle", "NumpyArrayWrapper").Op(')').Op(0x81);
    o.Op('}').Op('(');
    o.Str("subclass").Global("numpy", "ndarray");
    o.Str("shape").Op('(');
    for (int32_t d : shape) o.Int(d);
    o.Op('t');
    o.Str("order").Str(order);
    o.Str("dtype").Dtype(descr, byteorder);
    o.Str("allow_mmap").Op(0x88);
    if (alignment > 0) o.Str("numpy_array_alignment_bytes").Int(alignment);
    if (alignment < 0) o.Str("numpy_array_alignment_bytes").Op('N');
    if (!extra_key.empty()) o.Str(extra_key).Op('N');
    o.Op('u').Op('b');
    if (alignment > 0) {
      const size_t pad = 16 - (o.size() + 1) % 16;
      o.Byte(static_cast<int>(pad));
      for (size_t i = 0; i < pad; ++i) o.Byte(pad_fill);
    }
    o.Raw(data).Op('.');
    return o.bytes();
  }
};

std::vector<uint8_t> DoublesLe(const std::vector<double>& v) {
  std::vector<uint8_t> out(v.size() * 8);
  std::memcpy(out.data(), v.data(), out.size());
  return out;
}

TEST(PickleReaderTest, ReadsHandAssembledWrapperInBothLayouts) {
  Wrapper w;
  w.shape = {2, 2};
  w.order = "F";
  w.data = DoublesLe({1, 3, 2, 4});  // Column-major [[1, 2], [3, 4]].
  for (int alignment : {16, 0, -1}) {
    w.alignment = alignment;
    const V v = Parse(w.Bytes());
    ASSERT_EQ(v.kind(), Kind::kArray);
    EXPECT_TRUE(v.array().fortran_order);
    EXPECT_EQ(v.array().ToDouble(), (std::vector<double>{1, 2, 3, 4})) << alignment;
  }
}

TEST(PickleReaderTest, SwapsBigEndianArraysToLittleEndian) {
  Wrapper w;
  w.byteorder = ">";
  w.shape = {1};
  w.data = {0x3f, 0xf8, 0, 0, 0, 0, 0, 0};  // 1.5 big-endian.
  EXPECT_EQ(Parse(w.Bytes()).array().ToDouble(), std::vector<double>{1.5});
}

TEST(PickleReaderTest, RejectsPaddingThatIsNotFF) {
  Wrapper w;
  w.pad_fill = 0x00;
  EXPECT_NE(ParseError(w.Bytes()).find("padding"), std::string::npos) << ParseError(w.Bytes());
}

TEST(PickleReaderTest, RejectsUnknownWrapperAttributes) {
  Wrapper w;
  w.extra_key = "compression";
  EXPECT_NE(ParseError(w.Bytes()).find("unexpected NumpyArrayWrapper attribute 'compression'"),
            std::string::npos)
      << ParseError(w.Bytes());
}

TEST(PickleReaderTest, RejectsUnsupportedDtypesByName) {
  Wrapper w;
  w.descr = "i2";
  EXPECT_NE(ParseError(w.Bytes()).find("dtype 'i2' is not supported"), std::string::npos);
  w.descr = "V16";
  EXPECT_NE(ParseError(w.Bytes()).find("dtype 'V16' is not supported"), std::string::npos);
}

TEST(PickleReaderTest, RejectsArrayDataInsideAnUnfinishedFrame) {
  // Protocol 4 with one frame holding the whole file: joblib always closes the
  // frame before an array's bytes.
  const std::vector<uint8_t> inner = Wrapper().Bytes();
  Ops o(4);
  o.Op(0x95).Le(inner.size() - 2, 8);
  o.Raw(std::vector<uint8_t>(inner.begin() + 2, inner.end()));
  EXPECT_NE(ParseError(o.bytes()).find("unfinished frame"), std::string::npos)
      << ParseError(o.bytes());
}

TEST(PickleReaderTest, RejectsReadsThatStraddleAFrameEnd) {
  Ops o(4);
  o.Op(0x95).Le(3, 8).Op('J').Byte(1).Byte(2);  // BININT needs 4 bytes, the frame has 2.
  o.Byte(3).Byte(4).Op('.');
  EXPECT_NE(ParseError(o.bytes()).find("exhausted before the end of its frame"), std::string::npos)
      << ParseError(o.bytes());
}

TEST(PickleReaderTest, RejectsDangerousGlobalsInEveryForm) {
  // GLOBAL, as protocols 0-3 write it.
  Ops a(2);
  a.Global("os", "system").Str("true").Op(0x85).Op('R').Op('.');
  EXPECT_NE(ParseError(a.bytes()).find("global 'os.system' is not allowed"), std::string::npos)
      << ParseError(a.bytes());
  // STACK_GLOBAL, as protocol 4 writes it.
  Ops b(4);
  b.Op(0x8c).Byte(8).Raw("builtins").Op(0x8c).Byte(4).Raw("eval").Op(0x93);
  b.Str("1").Op(0x85).Op('R').Op('.');
  EXPECT_NE(ParseError(b.bytes()).find("global 'builtins.eval' is not allowed"), std::string::npos)
      << ParseError(b.bytes());
  // An allowed global may not be called with REDUCE unless it is a constructor
  // the reader implements.
  Ops c(3);
  c.Global("numpy", "ndarray").Op(')').Op('R').Op('.');
  EXPECT_NE(ParseError(c.bytes()).find("REDUCE of numpy.ndarray is not supported"),
            std::string::npos)
      << ParseError(c.bytes());
  // Nor may a global be returned as a value.
  Ops d(3);
  d.Global("numpy", "ndarray").Op('.');
  EXPECT_NE(ParseError(d.bytes()).find("not a data value"), std::string::npos);
}

TEST(PickleReaderTest, RejectsUnknownAndUnsupportedOpcodesByName) {
  EXPECT_NE(ParseError(Ops(4).Op(0xff).bytes()).find("unknown opcode"), std::string::npos);
  EXPECT_NE(ParseError(Ops(4).Op(0x8f).Op('.').bytes()).find("opcode EMPTY_SET is not supported"),
            std::string::npos);
  EXPECT_NE(ParseError(Ops(5).Op(0x97).Op('.').bytes()).find("NEXT_BUFFER"), std::string::npos);
  EXPECT_NE(ParseError(Ops(2).Raw("I1\n.").bytes()).find("opcode INT is not supported"),
            std::string::npos);
  EXPECT_NE(ParseError(Ops(3).Raw("P0\n.").bytes()).find("PERSID"), std::string::npos);
  EXPECT_NE(ParseError(Ops(6).Op('N').Op('.').bytes()).find("pickle protocol 6"),
            std::string::npos);
  const std::string error = ParseError(Ops(3).Op('N').Op(0xff).bytes());
  EXPECT_NE(error.find("test.pkl: byte 3 (opcode 0xff)"), std::string::npos) << error;
}

TEST(PickleReaderTest, RejectsHugeLengthsWithoutAllocatingThem) {
  const std::vector<std::vector<uint8_t>> files = {
      Ops(4).Op(0x8d).Le(uint64_t{1} << 62, 8).Raw("abc").bytes(),         // BINUNICODE8
      Ops(4).Op(0x8e).Le(~uint64_t{0}, 8).Raw("abc").bytes(),              // BINBYTES8
      Ops(5).Op(0x96).Le(uint64_t{1} << 40, 8).Raw("abc").bytes(),         // BYTEARRAY8
      Ops(3).Op('X').Le(0xffffffffu, 4).Raw("abc").bytes(),                // BINUNICODE
      Ops(3).Op('B').Le(0xffffffffu, 4).Raw("abc").bytes(),                // BINBYTES
      Ops(4).Op(0x95).Le(uint64_t{1} << 60, 8).Op('N').Op('.').bytes(),    // FRAME
      Ops(3).Op('N').Op('r').Le(0xffffffffu, 4).Op('j').Le(7, 4).bytes(),  // LONG_BINPUT / GET
  };
  for (size_t i = 0; i < files.size(); ++i) {
    std::string error;
    const size_t largest = LargestAllocationDuring([&] { error = ParseError(files[i]); });
    EXPECT_NE(error, "") << "file " << i;
    EXPECT_LT(largest, size_t{1} << 20) << "file " << i << ": " << error;
  }
  // Array shapes whose byte count overflows, or exceeds what is left.
  Wrapper overflow;
  overflow.shape = {0x7fffffff, 0x7fffffff, 0x7fffffff};
  Wrapper too_big;
  too_big.shape = {1 << 30, 1 << 10};
  for (const Wrapper& w : {overflow, too_big}) {
    std::string error;
    const size_t largest = LargestAllocationDuring([&] { error = ParseError(w.Bytes()); });
    EXPECT_NE(error, "");
    EXPECT_LT(largest, size_t{1} << 20) << error;
  }
  EXPECT_NE(ParseError(overflow.Bytes()).find("overflows 64 bits"), std::string::npos);
  EXPECT_NE(ParseError(too_big.Bytes()).find("needs 8796093022208 bytes"), std::string::npos)
      << ParseError(too_big.Bytes());
}

TEST(PickleReaderTest, RejectsEveryTruncationOfEveryFixture) {
  for (const char* name : {"vibe_p4.pkl", "vibe_p3_joblib014.pkl", "vibe_p5.pkl",
                           "vibe_p4_zlib3.pkl", "vibe_p3_joblib014_gzip3.pkl", "actor_p4.pkl",
                           "ndarrays_p2.pkl", "ndarrays_p5.pkl", "scalars_p4.pkl"}) {
    const std::vector<uint8_t> bytes = FixtureBytes(name);
    ASSERT_NO_THROW(Parse(bytes)) << name;
    size_t rejected = 0;
    for (size_t n = 0; n < bytes.size(); ++n) {
      const std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + n);
      try {
        Parse(prefix);
      } catch (const InputError&) {
        ++rejected;
      }
    }
    EXPECT_EQ(rejected, bytes.size()) << name;
  }
}

TEST(PickleReaderTest, RejectsCorruptAndOverlongCompressedStreams) {
  std::vector<uint8_t> z = FixtureBytes("vibe_p4_zlib3.pkl");
  std::vector<uint8_t> flipped = z;
  flipped[flipped.size() / 2] ^= 0x5a;
  EXPECT_NE(ParseError(flipped).find("zlib"), std::string::npos) << ParseError(flipped);
  std::vector<uint8_t> trailing = z;
  trailing.push_back(0);
  EXPECT_NE(ParseError(trailing).find("1 bytes follow the end of the zlib stream"),
            std::string::npos);
  PickleReadOptions small;
  small.max_decompressed_bytes = 1000;
  EXPECT_NE(ParseError(z, small).find("max_decompressed_bytes"), std::string::npos);
  std::vector<uint8_t> g = FixtureBytes("vibe_p4_gzip3.pkl");
  g[g.size() - 2] ^= 1;  // The gzip trailer's length field.
  EXPECT_NE(ParseError(g).find("gzip"), std::string::npos) << ParseError(g);
}

// --- plain pickles: ACTOR, protocol 2 and 5 arrays, scalars ---

void ExpectActorLike(const V& root, const std::string& name) {
  SCOPED_TRACE(name);
  const UnpickledRef ref(root, name);
  ASSERT_EQ(ref.StringKeys(), (std::vector<std::string>{"poses", "joints3D", "y"}));
  ASSERT_EQ(ref.Key("poses").size(), 2u);
  ExpectRamp<double>(ref.Key("poses").Index(0).Array(), DType::kFloat64, {4, 72}, 0.01, 0.0, false,
                     "poses[0]");
  ExpectRamp<double>(ref.Key("poses").Index(1).Array(), DType::kFloat64, {2, 72}, -0.02, 1.0, false,
                     "poses[1]");
  ExpectRamp<float>(ref.Key("joints3D").Index(0).Array(), DType::kFloat32, {4, 24, 3}, 0.001, 0.0,
                    false, "joints3D[0]");
  ExpectRamp<float>(ref.Key("joints3D").Index(1).Array(), DType::kFloat32, {2, 24, 3}, 0.002, -1.0,
                    false, "joints3D[1]");
  EXPECT_EQ(ref.Key("y").Index(0).Int(), 3);
  EXPECT_EQ(ref.Key("y").Index(1).Int(), 11);
}

TEST(PickleReaderTest, ReadsActorPlainPicklesThroughReconstruct) {
  ExpectActorLike(ReadJoblib(Fixture("actor_p3.pkl")), "actor_p3.pkl");
  ExpectActorLike(ReadJoblib(Fixture("actor_p4.pkl")), "actor_p4.pkl");
}

TEST(PickleReaderTest, ReadsNumpy2ModuleNames) {
  // NumPy 2 writes numpy._core where NumPy 1 wrote numpy.core.
  std::vector<uint8_t> bytes = FixtureBytes("actor_p3.pkl");
  const std::string from = "numpy.core.multiarray\n", to = "numpy._core.multiarray\n";
  std::string text(bytes.begin(), bytes.end());
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), to);
  const V renamed = Parse(std::vector<uint8_t>(text.begin(), text.end()));
  EXPECT_EQ(renamed, ReadJoblib(Fixture("actor_p3.pkl")));
}

void ExpectNdarrays(const V& root, const std::string& name) {
  SCOPED_TRACE(name);
  const UnpickledRef ref(root, name);
  ASSERT_EQ(ref.kind(), Kind::kTuple);
  ASSERT_EQ(ref.size(), 6u);
  ExpectRamp<double>(ref.Index(0).Array(), DType::kFloat64, {3, 4}, 0.5, -2.0, true, "f8 F");
  ExpectRamp<float>(ref.Index(1).Array(), DType::kFloat32, {0, 2}, 0.0, 0.0, false, "empty");
  ExpectRamp<int32_t>(ref.Index(2).Array(), DType::kInt32, {5}, -3.0, 7.0, false, ">i4");
  ExpectRamp<int64_t>(ref.Index(3).Array(), DType::kInt64, {2, 3}, 1000000007.0, -5.0, false, "i8");
  EXPECT_EQ(ref.Index(4).Array().ToStrings(), (std::vector<std::string>{"ab", "\xc3\xa9"}));
  ExpectRamp<float>(ref.Index(5).Array(), DType::kFloat32, {2, 2}, 0.25, 0.0, true, ">f4 F");
}

TEST(PickleReaderTest, ReadsProtocol2ArraysSpelledWithCodecsEncode) {
  ExpectNdarrays(ReadJoblib(Fixture("ndarrays_p2.pkl")), "ndarrays_p2.pkl");
}

TEST(PickleReaderTest, ReadsProtocol5ArraysFromInBandBuffers) {
  const V p5 = ReadJoblib(Fixture("ndarrays_p5.pkl"));
  ExpectNdarrays(p5, "ndarrays_p5.pkl");
  EXPECT_EQ(p5, ReadJoblib(Fixture("ndarrays_p2.pkl")));
}

TEST(PickleReaderTest, ReadsPythonValuesAndNumpyScalars) {
  const UnpickledRef s(ReadJoblib(Fixture("scalars_p4.pkl")), "scalars_p4.pkl");
  EXPECT_EQ(s.Key("f32").Array().dtype, DType::kFloat32);
  EXPECT_TRUE(s.Key("f32").Array().shape.empty());
  EXPECT_EQ(s.Key("f32").Number(), 1.5);
  EXPECT_EQ(s.Key("f64").Number(), -0.1);
  EXPECT_EQ(s.Key("i64").Int(), -3);
  EXPECT_EQ(s.Key("float").value().float_value(), 0.1);
  EXPECT_EQ(s.Key("int").Int(), -70000);
  EXPECT_EQ(s.Key("big").Int(), int64_t{1} << 40);
  EXPECT_EQ(s.Key("bytes").Bytes(), std::string("\x00\xff"
                                                "ab",
                                                4));
  std::string pattern;
  for (int r = 0; r < 2; ++r)
    for (int i = 0; i < 256; ++i) pattern.push_back(static_cast<char>(i));
  EXPECT_EQ(s.Key("long_bytes").Bytes(), pattern);
  EXPECT_TRUE(s.Key("true").Bool());
  EXPECT_FALSE(s.Key("false").Bool());
  EXPECT_TRUE(s.Key("none").IsNone());
  EXPECT_EQ(s.Key("text").String(), "\xc3\xbc\xc3\xbc\xc3\xbc");
  const UnpickledRef nested = s.Key("nested");
  ASSERT_EQ(nested.size(), 2u);
  EXPECT_EQ(nested.Index(0).value(), V::Tuple({V::Int(1), V::Float(2.0), V::None()}));
  EXPECT_EQ(nested.Index(1).value(), V::Tuple({}));
}

TEST(PickleReaderTest, ReadsEveryValueKindOfTheWriterFixtures) {
  // Written by the real joblib for the writer's tests (scripts/make_pickle_fixtures.py).
  const V fresh = ReadJoblib(Fixture("mixed_new.pkl", "pickle"));
  EXPECT_EQ(fresh, ReadJoblib(Fixture("mixed_old.pkl", "pickle")));
  const UnpickledRef m(fresh, "mixed_new.pkl");
  EXPECT_EQ(m.Key("text").String(), "h\xc3\xa9llo \xc3\xbc");
  EXPECT_EQ(m.Key("minint").Int(), -2147483648LL);
  EXPECT_EQ(m.Key("hugeneg").Int(), -(int64_t{1} << 40));
  EXPECT_EQ(m.Key("U").Array().ToStrings(), (std::vector<std::string>{"ab", "cde"}));
  EXPECT_EQ(m.Key("S").Array().ToStrings(), (std::vector<std::string>{"xy", "z"}));
  EXPECT_EQ(m.Key("b1").Array().data, (std::vector<uint8_t>{1, 0, 1}));
  ExpectRamp<int32_t>(m.Key("i4").Array(), DType::kInt32, {2, 3}, -1.0, 0.0, true, "i4");
  EXPECT_EQ(m.Key("scalar").Array().shape, std::vector<int64_t>{});
  EXPECT_EQ(m.Key("scalar").Number(), 2.5);
  EXPECT_EQ(m.Key("zero_size").Array().shape, (std::vector<int64_t>{0, 3}));
  EXPECT_EQ(m.Key("nested").Key("a").Key("b").size(), 0u);
  const V large = ReadJoblib(Fixture("large_new.pkl", "pickle"));
  EXPECT_EQ(large, ReadJoblib(Fixture("large_old.pkl", "pickle")));
  const UnpickledRef l(large, "large_new.pkl");
  EXPECT_EQ(l.size(), 1504u);
  EXPECT_EQ(l.Key("key_1499").Int(), 1499);
  EXPECT_EQ(l.Key("items").size(), 1001u);
  EXPECT_EQ(l.Key("big_string").String(), std::string(70000, 'y'));
}

// --- round trips through the writer ---

// What reading back a value written by the writer must give.
V FromWriter(const PickleValue& v) {
  switch (v.kind()) {
    case PickleValue::Kind::kNone:
      return V::None();
    case PickleValue::Kind::kBool:
      return V::Bool(v.bool_value());
    case PickleValue::Kind::kInt:
      return V::Int(v.int_value());
    case PickleValue::Kind::kFloat:
      return V::Float(v.float_value());
    case PickleValue::Kind::kString:
      return V::String(v.string_value());
    case PickleValue::Kind::kList:
    case PickleValue::Kind::kTuple: {
      std::vector<V> items;
      for (const PickleValue& e : v.elements()) items.push_back(FromWriter(e));
      return v.kind() == PickleValue::Kind::kList ? V::List(items) : V::Tuple(items);
    }
    case PickleValue::Kind::kDict: {
      std::vector<V> keys, values;
      for (size_t i = 0; i < v.dict_size(); ++i) {
        keys.push_back(FromWriter(v.dict_key(i)));
        values.push_back(FromWriter(v.dict_value(i)));
      }
      return V::Dict(keys, values);
    }
    case PickleValue::Kind::kArray: {
      NpyArray a = v.array();
      if (AlsoCContiguous(a)) a.fortran_order = false;  // The writer says 'C' then.
      return V::Array(a);
    }
  }
  return V::None();
}

PickleValue WriterSample() {
  PickleValue track = PickleValue::Dict();
  track.Set(PickleValue::String("pose"),
            PickleValue::Array(NpyArray::FromFloat({2, 3}, {0.5f, -1, 2, 3, 4, 1e-8f})));
  NpyArray cam = NpyArray::FromDouble({2, 2}, {1, 3, 2, 4});
  cam.fortran_order = true;
  track.Set(PickleValue::String("orig_cam"), PickleValue::Array(cam));
  track.Set(PickleValue::String("frame_ids"),
            PickleValue::Array(NpyArray::FromInt64({3}, {-1, 0, int64_t{1} << 40})));
  track.Set(PickleValue::String("names"),
            PickleValue::Array(NpyArray::FromStrings({2}, {"a\xc3\xa9", "bc"})));
  track.Set(PickleValue::String("joints2d"), PickleValue::None());
  track.Set(PickleValue::String("n"), PickleValue::Int(-123456789012LL));
  track.Set(PickleValue::String("x"), PickleValue::Float(std::nan("")));
  track.Set(PickleValue::String("flags"),
            PickleValue::List({PickleValue::Bool(true), PickleValue::Bool(false),
                               PickleValue::Tuple({PickleValue::Int(70000),
                                                   PickleValue::String(std::string(300, 'z'))})}));
  PickleValue root = PickleValue::Dict();
  root.Set(PickleValue::Int(0), track);
  root.Set(PickleValue::Int(65536), PickleValue::Dict());
  return root;
}

TEST(PickleReaderTest, ReadsWhatTheWriterWritesInEveryVariant) {
  const PickleValue sample = WriterSample();
  const V expected = FromWriter(sample);
  for (JoblibWriteOptions options :
       {JoblibWriteOptions::Joblib014(), JoblibWriteOptions::Joblib12()}) {
    for (JoblibCompression compression :
         {JoblibCompression::kNone, JoblibCompression::kZlib, JoblibCompression::kGzip}) {
      options.compression = compression;
      const std::vector<uint8_t> bytes = SerializeJoblib(sample, options);
      EXPECT_EQ(Parse(bytes), expected)
          << "protocol " << options.protocol << " compression " << static_cast<int>(compression);
    }
  }
}

TEST(PickleReaderTest, RoundTripsJoblibFixturesThroughTheWriter) {
  for (const char* name : {"vibe_p4.pkl", "vibe_p3_joblib014.pkl", "actor_p3.pkl"}) {
    const V v = ReadJoblib(Fixture(name));
    for (const JoblibWriteOptions& options :
         {JoblibWriteOptions::Joblib014(), JoblibWriteOptions::Joblib12()}) {
      const std::vector<uint8_t> bytes = SerializeJoblib(ToPickleValue(v), options);
      EXPECT_EQ(Parse(bytes), v) << name << " protocol " << options.protocol;
    }
  }
}

// --- machine semantics and limits ---

TEST(PickleReaderTest, SharesMemoizedContainersFilledAfterTheirPut) {
  // d = {}; memo 0; d['a'] = [1]; then (d, d) via GET: both see the item.
  Ops o(3);
  o.Op('(').Op('}').Op('q').Byte(0).Str("a").Op(']').Op('K').Byte(1).Op('a').Op('s');
  o.Op('h').Byte(0).Op('t').Op('.');
  const V v = Parse(o.bytes());
  ASSERT_EQ(v.kind(), Kind::kTuple);
  ASSERT_EQ(v.elements().size(), 2u);
  const V expected = V::Dict({V::String("a")}, {V::List({V::Int(1)})});
  EXPECT_EQ(v.elements()[0], expected);
  EXPECT_EQ(v.elements()[1], expected);
}

TEST(PickleReaderTest, KeepsFirstPositionAndLastValueOfARepeatedKey) {
  Ops o(3);
  o.Op('}').Op('(').Str("a").Int(1).Str("b").Int(2).Str("a").Int(3).Op('u').Op('.');
  EXPECT_EQ(Parse(o.bytes()), V::Dict({V::String("a"), V::String("b")}, {V::Int(3), V::Int(2)}));
}

TEST(PickleReaderTest, RejectsRecursiveContainers) {
  Ops o(3);
  o.Op(']').Op('q').Byte(0).Op('h').Byte(0).Op('a').Op('.');
  EXPECT_NE(ParseError(o.bytes()).find("recursive structure"), std::string::npos);
}

TEST(PickleReaderTest, BoundsNestingDepth) {
  Ops o(3);
  for (int i = 0; i < 150; ++i) o.Op(']');
  for (int i = 0; i < 149; ++i) o.Op('a');
  o.Op('.');
  EXPECT_NE(ParseError(o.bytes()).find("nested deeper than 100"), std::string::npos);
  PickleReadOptions deep;
  deep.max_depth = 150;
  EXPECT_NO_THROW(Parse(o.bytes(), deep));
}

// L[i+1] = [L[i], L[i]]: the memo shares each level, so the file is small but
// the result, walked as a tree, has 2^(levels+1) - 1 values.
std::vector<uint8_t> SharedChain(int levels) {
  Ops chain(3);
  chain.Op(']').Op('q').Byte(0);
  for (int i = 0; i < levels; ++i)
    chain.Op(']').Op('(').Op('h').Byte(i).Op('h').Byte(i).Op('e').Op('q').Byte(i + 1);
  chain.Op('.');
  return chain.bytes();
}

TEST(PickleReaderTest, SharesRepeatedSubtreesInsteadOfCopyingThem) {
  V v = Parse(SharedChain(12));
  int depth = 0;
  while (v.kind() == Kind::kList && !v.elements().empty()) {
    ASSERT_EQ(v.elements().size(), 2u);
    EXPECT_EQ(v.elements()[0], v.elements()[1]);
    v = v.elements()[1];
    ++depth;
  }
  EXPECT_EQ(depth, 12);
}

TEST(PickleReaderTest, RejectsSharedSubtreesThatExpandBeyondMaxObjects) {
  // 2^61 values as a tree: a recursive walk of the result would never end.
  EXPECT_NE(ParseError(SharedChain(60)).find("counting shared values once per reference"),
            std::string::npos);
  PickleReadOptions o;
  o.max_objects = (1 << 13) - 2;
  EXPECT_NE(ParseError(SharedChain(12), o).find("max_objects"), std::string::npos);
  o.max_objects = (1 << 13) - 1;
  EXPECT_NO_THROW(Parse(SharedChain(12), o));
}

TEST(PickleReaderTest, BoundsStackMemoAndObjectCounts) {
  Ops nones(3);
  for (int i = 0; i < 20; ++i) nones.Op('N');
  nones.Op('.');
  PickleReadOptions o;
  o.max_stack = 10;
  EXPECT_NE(ParseError(nones.bytes(), o).find("max_stack"), std::string::npos);
  Ops puts(3);
  puts.Op('N').Op('q').Byte(0).Op('q').Byte(1).Op('q').Byte(2).Op('.');
  o = PickleReadOptions();
  o.max_memo = 2;
  EXPECT_NE(ParseError(puts.bytes(), o).find("max_memo"), std::string::npos);
  o.max_memo = 3;
  EXPECT_NO_THROW(Parse(puts.bytes(), o));
  Ops ints(3);
  ints.Op(']');
  for (int i = 0; i < 20; ++i) ints.Op('K').Byte(i).Op('a');
  ints.Op('.');
  o = PickleReadOptions();
  o.max_objects = 10;
  EXPECT_NE(ParseError(ints.bytes(), o).find("max_objects"), std::string::npos);
  o.max_depth = 0;
  EXPECT_NE(o.Check(), "");
  EXPECT_THROW(Parse(ints.bytes(), o), std::invalid_argument);
}

TEST(PickleReaderTest, ChecksStackMarksAndMemoReferences) {
  EXPECT_NE(ParseError(Ops(3).Op('a').bytes()).find("stack underflow"), std::string::npos);
  EXPECT_NE(ParseError(Ops(3).Op('N').Op('e').bytes()).find("no MARK"), std::string::npos);
  // TUPLE1 may not reach below the current MARK.
  EXPECT_NE(ParseError(Ops(3).Op('N').Op('(').Op(0x85).bytes()).find("stack underflow"),
            std::string::npos);
  EXPECT_NE(ParseError(Ops(3).Op('h').Byte(4).bytes()).find("memo entry 4 was never stored"),
            std::string::npos);
  EXPECT_NE(ParseError(Ops(3).Op('}').Op('(').Str("a").Op('u').Op('.').bytes()).find("odd"),
            std::string::npos);
  EXPECT_NE(ParseError(Ops(3).Op('}').Op(']').Op('N').Op('s').Op('.').bytes())
                .find("dict keys must be int or str"),
            std::string::npos);
  EXPECT_NE(ParseError(Ops(3).Op('N').Op('N').Op('a').Op('.').bytes()).find("not a list"),
            std::string::npos);
  EXPECT_EQ(Parse(Ops(0).Raw("N").Raw("p12\n").Raw("g12\n").Op(0x86).Op('.').bytes()),
            V::Tuple({V::None(), V::None()}));
  EXPECT_NE(ParseError(Ops(0).Raw("Np-1\n.").bytes()).find("decimal memo index"),
            std::string::npos);
}

TEST(PickleReaderTest, DecodesIntegersOfEveryWidth) {
  Ops o(4);
  o.Op('(');
  o.Op('K').Byte(255);
  o.Op('M').Le(65535, 2);
  o.Int(-2);
  o.Op(0x8a).Byte(0);                                   // 0
  o.Op(0x8a).Byte(1).Byte(0xff);                        // -1
  o.Op(0x8a).Byte(8).Le(0x8000000000000000u, 8);        // INT64_MIN
  o.Op(0x8a).Byte(9).Le(~uint64_t{0} >> 1, 8).Byte(0);  // INT64_MAX with a sign byte.
  o.Op('t').Op('.');
  EXPECT_EQ(Parse(o.bytes()), V::Tuple({V::Int(255), V::Int(65535), V::Int(-2), V::Int(0),
                                        V::Int(-1), V::Int(INT64_MIN), V::Int(INT64_MAX)}));
  Ops big(4);
  big.Op(0x8a).Byte(9).Le(0, 8).Byte(1).Op('.');  // 2^64.
  EXPECT_NE(ParseError(big.bytes()).find("does not fit in 64 bits"), std::string::npos);
}

TEST(PickleReaderTest, RejectsInvalidUtf8Text) {
  Ops o(4);
  o.Op(0x8c).Byte(2).Byte(0xc3).Byte(0x28).Op('.');
  EXPECT_NE(ParseError(o.bytes()).find("not valid UTF-8"), std::string::npos);
  EXPECT_NE(ParseError({}).find("empty file"), std::string::npos);
}

TEST(PickleReaderTest, IgnoresBytesAfterStopAsPickleLoadDoes) {
  EXPECT_EQ(Parse(Ops(3).Op('K').Byte(7).Op('.').Raw("trailing").bytes()), V::Int(7));
}

// --- lookups with errors naming the file and the key path ---

TEST(PickleReaderTest, LookupErrorsNameFileKeyPathAndWhatWasFound) {
  const UnpickledRef root(ReadJoblib(Fixture("vibe_p4.pkl")), "vibe_p4.pkl");
  EXPECT_TRUE(root.Key(1).Has("pose"));
  EXPECT_FALSE(root.Key(1).Has("posee"));
  EXPECT_EQ(root.Key(1).Key("pose").path(), "[1]['pose']");
  std::string e = ErrorOf([&] { root.Key(1).Key("posee"); });
  EXPECT_NE(e.find("vibe_p4.pkl: [1]['posee']: missing key"), std::string::npos) << e;
  EXPECT_NE(e.find("'pose'"), std::string::npos) << e;
  e = ErrorOf([&] { root.Key(2); });
  EXPECT_NE(e.find("vibe_p4.pkl: [2]: missing key; the dict has keys [1, 300]"), std::string::npos)
      << e;
  e = ErrorOf([&] { root.Key(1).Key("joints2d").Array(); });
  EXPECT_NE(e.find("[1]['joints2d']: expected an ndarray, found None"), std::string::npos) << e;
  e = ErrorOf([&] { root.Key(1).Key("pose").Array({-1, 71}); });
  EXPECT_NE(e.find("expected an ndarray of shape (N, 71), found ndarray f4 (3, 72)"),
            std::string::npos)
      << e;
  e = ErrorOf([&] { root.Key(1).IntKeys(); });
  EXPECT_NE(e.find("[1]: expected int keys, found key str 'pred_cam'"), std::string::npos) << e;
  e = ErrorOf([&] { root.Key("pose"); });
  EXPECT_NE(e.find("['pose']: missing key"), std::string::npos) << e;
  e = ErrorOf([&] { root.Index(0); });
  EXPECT_NE(e.find("<root>: expected a list or tuple, found dict of 2"), std::string::npos) << e;
  e = ErrorOf([&] { root.Key(1).Key("pose").Number(); });
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;
}

TEST(PickleReaderTest, ValueAccessorsOfTheWrongKindThrowLogicError) {
  const V v = V::Int(3);
  EXPECT_THROW(v.string_value(), std::logic_error);
  EXPECT_THROW(v.array(), std::logic_error);
  EXPECT_THROW(V::Dict({V::Int(1), V::Int(1)}, {V::None(), V::None()}), std::invalid_argument);
  EXPECT_THROW(V::Dict({V::Float(1)}, {V::None()}), std::invalid_argument);
}

}  // namespace
}  // namespace dsag::formats
