#include "formats/torch_state_dict.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>

#include "core/error.h"
#include "formats/zip.h"
#include "tests/support/test_files.h"

namespace dsag::formats {
namespace {

TorchTensor Floats(const std::string& name, std::vector<int64_t> shape, std::vector<float> v) {
  TorchTensor t;
  t.name = name;
  t.dtype = "float32";
  t.shape = std::move(shape);
  t.bytes.resize(v.size() * 4);
  std::memcpy(t.bytes.data(), v.data(), t.bytes.size());
  return t;
}

TEST(TorchStateDictTest, RoundTripsOurOwnFilesByteForByte) {
  std::vector<TorchTensor> in = {Floats("a.weight", {2, 3}, {1, 2, 3, 4, 5, 6}),
                                 Floats("a.bias", {2}, {-1, 0.5})};
  TorchTensor n;
  n.name = "bn.num_batches_tracked";
  n.dtype = "int64";
  n.bytes.resize(8);
  const int64_t v = 1234567890123;
  std::memcpy(n.bytes.data(), &v, 8);
  in.push_back(n);
  const std::vector<uint8_t> bytes = SerializeTorchStateDict(in);
  EXPECT_EQ(bytes, SerializeTorchStateDict(in));
  const std::vector<TorchTensor> out = ParseTorchStateDict(bytes.data(), bytes.size(), "mem");
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].name, "a.weight");
  EXPECT_EQ(out[0].shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(out[0].AsFloat(), (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(out[2].shape, std::vector<int64_t>{});
  EXPECT_EQ(out[2].AsInt64(), std::vector<int64_t>{v});
}

TEST(TorchStateDictTest, RejectsWhatIsNotAStateDictNamingTheFile) {
  const auto fails = [](const std::vector<uint8_t>& b, const std::string& needle) {
    try {
      ParseTorchStateDict(b.data(), b.size(), "w.pt");
      ADD_FAILURE() << "accepted";
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("w.pt"), std::string::npos) << e.what();
    }
  };
  fails({0x80, 2, ']', '.'}, "not a zip file");
  // A pickle that names os.system is refused, not run.
  const std::string evil = std::string("\x80\x02") + "cos\nsystem\n" + "X\x02\0\0\0ls" + "\x85R.";
  const std::vector<uint8_t> pkl(evil.begin(), evil.end());
  const std::vector<uint8_t> zip = WriteZip({{"archive/data.pkl", {pkl.data(), pkl.size()}}});
  fails(zip, "'os.system' is not part of a state_dict");
  // A storage whose record is missing or too short.
  std::vector<uint8_t> good = SerializeTorchStateDict({Floats("w", {4}, {1, 2, 3, 4})});
  ZipReader reader(good.data(), good.size(), "x");
  std::vector<ZipMember> members;
  std::vector<std::vector<uint8_t>> keep;
  for (const ZipEntry& e : reader.entries()) {
    keep.push_back(reader.ExtractCopy(e));
    if (e.name == "archive/data/0") keep.back().resize(8);
    members.push_back({e.name, {keep.back().data(), keep.back().size()}});
  }
  for (size_t i = 0; i < members.size(); ++i) members[i].data = {keep[i].data(), keep[i].size()};
  fails(WriteZip(members), "fewer than its 4 elements need");
  // Truncated anywhere: an InputError, never a crash.
  for (size_t cut = 0; cut < good.size(); cut += 7) {
    try {
      ParseTorchStateDict(good.data(), cut, "cut");
    } catch (const core::InputError&) {
    }
  }
}

TEST(TorchStateDictTest, ReadsWhatPyTorchWrites) {
  if (std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 lacks torch";
  testing::TempDir dir;
  const std::string script = dir.File("make.py");
  std::ofstream(script) << "import collections, torch\n"
                           "sd = collections.OrderedDict()\n"
                           "sd['w'] = torch.arange(12, dtype=torch.float32).reshape(3, 4).t()\n"
                           "sd['d'] = torch.tensor([0.25, -2.0], dtype=torch.float64)\n"
                           "sd['h'] = torch.tensor([1.5, -0.125], dtype=torch.float16)\n"
                           "base = torch.arange(10, dtype=torch.float32)\n"
                           "sd['view'] = base[3:7]\n"
                           "sd['n'] = torch.tensor(7)\n"
                           "torch.save(sd, '" + dir.File("sd.pt") + "')\n"
                           "torch.save({'epoch': 3, 'model': sd}, '" + dir.File("ckpt.pt") + "')\n";
  ASSERT_EQ(std::system(("/usr/bin/python3 " + script).c_str()), 0);
  for (const char* file : {"sd.pt", "ckpt.pt"}) {
    const std::vector<TorchTensor> t = ReadTorchStateDict(dir.File(file));
    ASSERT_EQ(t.size(), 5u) << file;
    EXPECT_EQ(t[0].shape, (std::vector<int64_t>{4, 3}));
    // The transpose of arange(12).reshape(3, 4), gathered in C order.
    EXPECT_EQ(t[0].AsFloat(), (std::vector<float>{0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11}));
    EXPECT_EQ(t[1].AsFloat(), (std::vector<float>{0.25f, -2.0f}));
    EXPECT_EQ(t[2].AsFloat(), (std::vector<float>{1.5f, -0.125f}));
    EXPECT_EQ(t[3].AsFloat(), (std::vector<float>{3, 4, 5, 6}));
    EXPECT_EQ(t[4].AsInt64(), std::vector<int64_t>{7});
  }
  // And PyTorch reads ours.
  const std::vector<uint8_t> ours = SerializeTorchStateDict({Floats("a.b", {2, 2}, {1, 2, 3, 4})});
  {
    std::ofstream out(dir.File("ours.pt"), std::ios::binary);
    out.write(reinterpret_cast<const char*>(ours.data()), ours.size());
  }
  const std::string check = "/usr/bin/python3 -c \"import torch; sd = torch.load('" + dir.File("ours.pt") +
                            "'); assert list(sd) == ['a.b'] and sd['a.b'].tolist() == [[1, 2], [3, 4]]\"";
  EXPECT_EQ(std::system(check.c_str()), 0);
}

}  // namespace
}  // namespace dsag::formats
