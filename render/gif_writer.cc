#include "render/gif_writer.h"

#include <gif_lib.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/file_io.h"

namespace dsag::render {
namespace {

int Append(GifFileType* gif, const GifByteType* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(gif->UserData);
  out->insert(out->end(), data, data + size);
  return size;
}

[[noreturn]] void Fail(const std::string& path, int code) {
  throw core::InputError(path, "", std::string("GIF encoder: ") + GifErrorString(code));
}

}  // namespace

void WriteGif(const std::string& path, const std::vector<cv::Mat>& frames, double fps) {
  if (frames.empty()) throw core::InputError(path, "", "a GIF needs at least one frame");
  const int w = frames[0].cols, h = frames[0].rows;
  for (const cv::Mat& f : frames)
    if (f.cols != w || f.rows != h || f.type() != CV_8UC3)
      throw core::InputError(path, "", "GIF frames must share one size and be 8-bit BGR");
  std::vector<uint8_t> bytes;
  int error = 0;
  GifFileType* gif = EGifOpen(&bytes, Append, &error);
  if (gif == nullptr) Fail(path, error);
  const auto check = [&](int status) {
    if (status == GIF_ERROR) {
      const int code = gif->Error;
      EGifCloseFile(gif, &error);
      Fail(path, code);
    }
  };
  EGifSetGifVersion(gif, true);
  check(EGifPutScreenDesc(gif, w, h, 8, 0, nullptr));
  // Loop forever (the NETSCAPE2.0 application extension).
  const GifByteType loop[3] = {1, 0, 0};
  check(EGifPutExtensionLeader(gif, APPLICATION_EXT_FUNC_CODE));
  check(EGifPutExtensionBlock(gif, 11, "NETSCAPE2.0"));
  check(EGifPutExtensionBlock(gif, 3, loop));
  check(EGifPutExtensionTrailer(gif));
  const int delay = std::max(2, static_cast<int>(std::lround(100.0 / (fps > 0 ? fps : 30.0))));
  std::vector<GifByteType> r(static_cast<size_t>(w) * h), g(r.size()), b(r.size()), index(r.size());
  for (const cv::Mat& f : frames) {
    for (int y = 0; y < h; ++y) {
      const uint8_t* row = f.ptr<uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        const size_t k = static_cast<size_t>(y) * w + x;
        b[k] = row[3 * x], g[k] = row[3 * x + 1], r[k] = row[3 * x + 2];
      }
    }
    int colours = 256;
    GifColorType palette[256];
    if (GifQuantizeBuffer(w, h, &colours, r.data(), g.data(), b.data(), index.data(), palette) ==
        GIF_ERROR)
      Fail(path, D_GIF_ERR_NOT_ENOUGH_MEM);
    ColorMapObject* map = GifMakeMapObject(256, palette);
    GraphicsControlBlock gcb;
    gcb.DisposalMode = DISPOSE_DO_NOT;
    gcb.UserInputFlag = false;
    gcb.DelayTime = delay;
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    GifByteType ext[4];
    const size_t n = EGifGCBToExtension(&gcb, ext);
    check(EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, static_cast<int>(n), ext));
    const int put = EGifPutImageDesc(gif, 0, 0, w, h, false, map);
    GifFreeMapObject(map);
    check(put);
    for (int y = 0; y < h; ++y) check(EGifPutLine(gif, index.data() + static_cast<size_t>(y) * w, w));
  }
  if (EGifCloseFile(gif, &error) == GIF_ERROR) Fail(path, error);
  core::WriteFileAtomic(path, bytes.data(), bytes.size());
}

}  // namespace dsag::render
