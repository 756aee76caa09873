#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/image.h"
#include "sa_rl/common/rng.h"

namespace sa_rl {
namespace {

std::string temp_path(const std::string& name) {
  return "/tmp/sa_rl_test_image_" + std::to_string(getpid()) + "_" + name;
}

uint32_t be32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v = v << 8 | static_cast<uint8_t>(s[at + k]);
  return v;
}

TEST(Png, RoundTripsThroughItsChunksWithValidCrcs) {
  RgbImage image(7, 5, {10, 20, 30});
  image.set(3, 2, {255, 0, 128});
  image.fill_rect(5, 0, 10, 2, {1, 2, 3});  // clipped at the border
  const std::string path = temp_path("a.png");
  write_png(path, image);
  const std::string s = read_file(path);
  ASSERT_EQ(s.substr(0, 8), std::string("\x89PNG\r\n\x1a\n"));
  std::string idat;
  size_t at = 8;
  std::vector<std::string> types;
  while (at < s.size()) {
    const uint32_t len = be32(s, at);
    const std::string type = s.substr(at + 4, 4);
    const std::string data = s.substr(at + 8, len);
    const std::string body = s.substr(at + 4, 4 + len);
    EXPECT_EQ(be32(s, at + 8 + len),
              crc32(0, reinterpret_cast<const Bytef*>(body.data()), body.size()))
        << type;
    if (type == "IHDR") {
      EXPECT_EQ(be32(data, 0), 7u);
      EXPECT_EQ(be32(data, 4), 5u);
    }
    if (type == "IDAT") idat += data;
    types.push_back(type);
    at += 12 + len;
  }
  EXPECT_EQ(types, std::vector<std::string>({"IHDR", "IDAT", "IEND"}));
  std::string raw(5 * (1 + 7 * 3), '\0');
  uLongf size = raw.size();
  ASSERT_EQ(uncompress(reinterpret_cast<Bytef*>(&raw[0]), &size,
                       reinterpret_cast<const Bytef*>(idat.data()), idat.size()),
            Z_OK);
  ASSERT_EQ(size, raw.size());
  for (int y = 0; y < 5; ++y) {
    EXPECT_EQ(raw[y * 22], 0);  // filter type none
    for (int x = 0; x < 7; ++x) {
      const RgbColor c = image.at(x, y);
      EXPECT_EQ(static_cast<uint8_t>(raw[y * 22 + 1 + 3 * x]), c.r);
      EXPECT_EQ(static_cast<uint8_t>(raw[y * 22 + 3 + 3 * x]), c.b);
    }
  }
  EXPECT_EQ(image.at(6, 1), (RgbColor{1, 2, 3}));
  EXPECT_THROW(write_png(path, RgbImage()), std::runtime_error);
  unlink(path.c_str());
}

TEST(Png, ReadsBackWhatItWroteAndEveryRowFilter) {
  Rng rng(3);
  RgbImage image(9, 6);
  for (uint8_t& p : image.pixels) p = static_cast<uint8_t>(rng.uniform() * 256);
  const std::string path = temp_path("b.png");
  write_png(path, image);
  EXPECT_EQ(read_png(path).pixels, image.pixels);
  // The same pixels with rows filtered 0, 1, 2, 3, 4, 1 (PNG's Sub, Up, Average, Paeth), written
  // by hand: a PNG that another encoder made.
  const size_t stride = 27;
  std::string raw;
  std::vector<int> previous(stride, 0);
  for (int y = 0; y < 6; ++y) {
    const int filter = y < 5 ? y : 1;
    raw.push_back(static_cast<char>(filter));
    for (size_t x = 0; x < stride; ++x) {
      const int v = image.pixels[y * stride + x];
      const int a = x >= 3 ? image.pixels[y * stride + x - 3] : 0, b = previous[x],
                c = x >= 3 ? previous[x - 3] : 0;
      const int p = a + b - c;
      const int paeth = std::abs(p - a) <= std::abs(p - b) && std::abs(p - a) <= std::abs(p - c)
                            ? a
                            : (std::abs(p - b) <= std::abs(p - c) ? b : c);
      const int predicted[] = {0, a, b, (a + b) / 2, paeth};
      raw.push_back(static_cast<char>((v - predicted[filter]) & 0xff));
    }
    for (size_t x = 0; x < stride; ++x) previous[x] = image.pixels[y * stride + x];
  }
  uLongf size = compressBound(raw.size());
  std::string packed(size, '\0');
  ASSERT_EQ(compress2(reinterpret_cast<Bytef*>(&packed[0]), &size,
                      reinterpret_cast<const Bytef*>(raw.data()), raw.size(), 6),
            Z_OK);
  packed.resize(size);
  const std::string original = read_file(path);
  const uint32_t ihdr_end = 8 + 12 + 13;
  auto chunk = [](const std::string& type, const std::string& data) {
    std::string c;
    for (int k = 3; k >= 0; --k) c.push_back(static_cast<char>(data.size() >> (8 * k)));
    const std::string body = type + data;
    const uLong crc = crc32(0, reinterpret_cast<const Bytef*>(body.data()), body.size());
    c += body;
    for (int k = 3; k >= 0; --k) c.push_back(static_cast<char>(crc >> (8 * k)));
    return c;
  };
  write_file_atomically(path,
                        original.substr(0, ihdr_end) + chunk("IDAT", packed) + chunk("IEND", ""));
  EXPECT_EQ(read_png(path).pixels, image.pixels);
  write_file_atomically(path, "not a png");
  EXPECT_THROW(read_png(path), std::runtime_error);
  unlink(path.c_str());
}

TEST(Gif, FramesDecodeToTheirPaletteIndices) {
  const std::vector<RgbColor> palette = {{0, 0, 0}, {200, 10, 10}, {10, 200, 10}, {7, 7, 250}};
  const int w = 97, h = 61;  // odd sizes; the noise frame forces dictionary resets
  GifEncoder gif(w, h, 5, palette);
  Rng rng(3);
  std::vector<std::vector<uint8_t>> expected;
  for (int f = 0; f < 3; ++f) {
    RgbImage frame(w, h);
    std::vector<uint8_t> idx(w * h);
    for (int p = 0; p < w * h; ++p) {
      // Frame 0: flat runs; frame 1: noise over the 4 exact colours; frame 2: off-palette colours.
      const int i = f == 0 ? (p / 40) % 4 : static_cast<int>(rng.uniform_int(4));
      RgbColor c = palette[i];
      if (f == 2) c = {static_cast<uint8_t>(51 * (p % 6)), 100, 255};
      frame.set(p % w, p / w, c);
      idx[p] = f == 2 ? static_cast<uint8_t>(4 + 36 * (p % 6) + 6 * 2 + 5) : i;
    }
    gif.add_frame(frame);
    expected.push_back(idx);
  }
  EXPECT_EQ(gif.frames(), 3);
  int dw = 0, dh = 0;
  const auto frames = decode_gif_indices(gif.bytes(), &dw, &dh);
  EXPECT_EQ(dw, w);
  EXPECT_EQ(dh, h);
  ASSERT_EQ(frames.size(), 3u);
  for (int f = 0; f < 3; ++f) EXPECT_EQ(frames[f], expected[f]) << "frame " << f;
  EXPECT_THROW(gif.add_frame(RgbImage(w + 1, h)), std::invalid_argument);
  const std::string path = temp_path("a.gif");
  gif.save(path);
  EXPECT_EQ(read_file(path), gif.bytes());
  unlink(path.c_str());
  EXPECT_THROW(GifEncoder(4, 4, 5, {}).save(path), std::runtime_error);
}

}  // namespace
}  // namespace sa_rl
