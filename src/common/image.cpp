#include "sa_rl/common/image.h"

#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <unordered_map>

#include "sa_rl/common/atomic_file.h"

namespace sa_rl {

RgbImage::RgbImage(int w, int h, RgbColor fill) : width(w), height(h), pixels(3 * w * h) {
  fill_rect(0, 0, w, h, fill);
}

RgbColor RgbImage::at(int x, int y) const {
  const uint8_t* p = &pixels[3 * (y * width + x)];
  return {p[0], p[1], p[2]};
}

void RgbImage::set(int x, int y, RgbColor c) {
  uint8_t* p = &pixels[3 * (y * width + x)];
  p[0] = c.r;
  p[1] = c.g;
  p[2] = c.b;
}

void RgbImage::fill_rect(int x0, int y0, int w, int h, RgbColor c) {
  for (int y = std::max(0, y0); y < std::min(height, y0 + h); ++y) {
    for (int x = std::max(0, x0); x < std::min(width, x0 + w); ++x) set(x, y, c);
  }
}

void RgbImage::paste(const RgbImage& other, int x0, int y0) {
  for (int y = 0; y < other.height; ++y) {
    for (int x = 0; x < other.width; ++x) {
      if (x0 + x >= 0 && x0 + x < width && y0 + y >= 0 && y0 + y < height) {
        set(x0 + x, y0 + y, other.at(x, y));
      }
    }
  }
}

namespace {

void put_u32_be(std::string& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<char>(v >> shift));
}

void png_chunk(std::string& out, const char* type, const std::string& data) {
  put_u32_be(out, static_cast<uint32_t>(data.size()));
  const std::string body = std::string(type, 4) + data;
  out += body;
  put_u32_be(out, static_cast<uint32_t>(
                      crc32(0, reinterpret_cast<const Bytef*>(body.data()), body.size())));
}

void put_u16_le(std::string& out, int v) {
  out.push_back(static_cast<char>(v & 0xff));
  out.push_back(static_cast<char>((v >> 8) & 0xff));
}

}  // namespace

void write_png(const std::string& path, const RgbImage& image) {
  if (image.width <= 0 || image.height <= 0) throw std::runtime_error("write_png: empty image");
  // Every scanline with filter type 0 (none): the cells are flat, zlib does the rest.
  std::string raw;
  raw.reserve(static_cast<size_t>(image.height) * (3 * image.width + 1));
  for (int y = 0; y < image.height; ++y) {
    raw.push_back('\0');
    raw.append(reinterpret_cast<const char*>(&image.pixels[3 * y * image.width]), 3 * image.width);
  }
  uLongf size = compressBound(raw.size());
  std::string packed(size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(&packed[0]), &size,
                reinterpret_cast<const Bytef*>(raw.data()), raw.size(), 9) != Z_OK) {
    throw std::runtime_error("write_png: zlib failed");
  }
  packed.resize(size);
  std::string out = "\x89PNG\r\n\x1a\n";
  std::string header;
  put_u32_be(header, image.width);
  put_u32_be(header, image.height);
  header +=
      std::string("\x08\x02\x00\x00\x00", 5);  // 8 bits, RGB, deflate, no filter, no interlace
  png_chunk(out, "IHDR", header);
  png_chunk(out, "IDAT", packed);
  png_chunk(out, "IEND", "");
  write_file_atomically(path, out);
}

namespace {

uint32_t get_u32_be(const std::string& s, size_t at) {
  return static_cast<uint32_t>(static_cast<uint8_t>(s[at])) << 24 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 1])) << 16 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 2])) << 8 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 3]));
}

}  // namespace

RgbImage read_png(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("read_png: cannot open " + path);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto fail = [&](const std::string& why) {
    throw std::runtime_error("read_png: " + path + ": " + why);
  };
  if (data.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) fail("not a PNG");
  int width = 0, height = 0;
  std::string packed;
  for (size_t at = 8; at + 12 <= data.size();) {
    const uint32_t length = get_u32_be(data, at);
    if (at + 12 + length > data.size()) fail("truncated chunk");
    const std::string type = data.substr(at + 4, 4);
    if (type == "IHDR") {
      if (length != 13) fail("bad IHDR");
      width = static_cast<int>(get_u32_be(data, at + 8));
      height = static_cast<int>(get_u32_be(data, at + 12));
      if (data.compare(at + 16, 5, std::string("\x08\x02\x00\x00\x00", 5)) != 0)
        fail("only 8-bit RGB without interlace is read");
    } else if (type == "IDAT") {
      packed += data.substr(at + 8, length);
    }
    at += 12 + length;
  }
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535) fail("bad size");
  const size_t stride = static_cast<size_t>(3) * width;
  std::string raw(static_cast<size_t>(height) * (stride + 1), '\0');
  uLongf size = raw.size();
  if (uncompress(reinterpret_cast<Bytef*>(&raw[0]), &size,
                 reinterpret_cast<const Bytef*>(packed.data()), packed.size()) != Z_OK ||
      size != raw.size())
    fail("bad image data");
  RgbImage image(width, height);
  std::vector<uint8_t> previous(stride, 0);
  for (int y = 0; y < height; ++y) {
    const uint8_t filter = static_cast<uint8_t>(raw[y * (stride + 1)]);
    uint8_t* row = &image.pixels[y * stride];
    const auto* in_row = reinterpret_cast<const uint8_t*>(&raw[y * (stride + 1) + 1]);
    for (size_t x = 0; x < stride; ++x) {
      const int a = x >= 3 ? row[x - 3] : 0, b = previous[x], c = x >= 3 ? previous[x - 3] : 0;
      int predicted = 0;
      switch (filter) {
        case 0:
          predicted = 0;
          break;
        case 1:
          predicted = a;
          break;
        case 2:
          predicted = b;
          break;
        case 3:
          predicted = (a + b) / 2;
          break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          predicted = pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
          break;
        }
        default:
          fail("bad row filter");
      }
      row[x] = static_cast<uint8_t>(in_row[x] + predicted);
    }
    std::copy_n(row, stride, previous.begin());
  }
  return image;
}

GifEncoder::GifEncoder(int width, int height, int delay, std::vector<RgbColor> palette)
    : width_(width), height_(height), delay_(delay), colors_(std::move(palette)) {
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535) {
    throw std::invalid_argument("GifEncoder: bad size");
  }
  if (colors_.size() > 40) throw std::invalid_argument("GifEncoder: at most 40 exact colours");
  exact_ = static_cast<int>(colors_.size());
  for (int r = 0; r < 6; ++r) {
    for (int g = 0; g < 6; ++g) {
      for (int b = 0; b < 6; ++b) {
        colors_.push_back({static_cast<uint8_t>(51 * r), static_cast<uint8_t>(51 * g),
                           static_cast<uint8_t>(51 * b)});
      }
    }
  }
  colors_.resize(256);
}

uint8_t GifEncoder::index_of(RgbColor c) const {
  for (int i = 0; i < exact_; ++i) {
    if (colors_[i] == c) return static_cast<uint8_t>(i);
  }
  const auto level = [](uint8_t v) { return (v + 25) / 51; };
  return static_cast<uint8_t>(exact_ + 36 * level(c.r) + 6 * level(c.g) + level(c.b));
}

namespace {

// Variable-width LZW codes packed least-significant bit first, as GIF wants.
class CodeWriter {
 public:
  void write(int code, int bits) {
    acc_ |= static_cast<uint32_t>(code) << nbits_;
    nbits_ += bits;
    while (nbits_ >= 8) {
      bytes_.push_back(static_cast<char>(acc_ & 0xff));
      acc_ >>= 8;
      nbits_ -= 8;
    }
  }
  std::string finish() {
    if (nbits_ > 0) bytes_.push_back(static_cast<char>(acc_ & 0xff));
    return bytes_;
  }

 private:
  uint32_t acc_ = 0;
  int nbits_ = 0;
  std::string bytes_;
};

constexpr int kClear = 256, kEnd = 257, kMaxCode = 4095;

std::string lzw(const std::vector<uint8_t>& indices) {
  CodeWriter out;
  int width = 9, last = kEnd;
  std::unordered_map<uint32_t, int> table;
  out.write(kClear, width);
  int prefix = indices[0];
  for (size_t i = 1; i < indices.size(); ++i) {
    const uint32_t key = static_cast<uint32_t>(prefix) << 8 | indices[i];
    const auto found = table.find(key);
    if (found != table.end()) {
      prefix = found->second;
      continue;
    }
    out.write(prefix, width);
    table[key] = ++last;
    // The decoder adds its entry one code later, so it widens when `last` needs the next bit.
    if (last >= (1 << width) && width < 12) ++width;
    if (last == kMaxCode) {
      out.write(kClear, width);
      table.clear();
      width = 9;
      last = kEnd;
    }
    prefix = indices[i];
  }
  out.write(prefix, width);
  out.write(kEnd, width);
  return out.finish();
}

}  // namespace

void GifEncoder::add_frame(const RgbImage& frame) {
  if (frame.width != width_ || frame.height != height_) {
    throw std::invalid_argument("GifEncoder: frame of another size");
  }
  std::vector<uint8_t> indices(static_cast<size_t>(width_) * height_);
  for (size_t p = 0; p < indices.size(); ++p) {
    indices[p] = index_of({frame.pixels[3 * p], frame.pixels[3 * p + 1], frame.pixels[3 * p + 2]});
  }
  // Graphic control extension (the delay), image descriptor, LZW data in sub-blocks.
  body_ += std::string("\x21\xf9\x04\x00", 4);
  put_u16_le(body_, delay_);
  body_ += std::string("\x00\x00", 2);
  body_.push_back('\x2c');
  put_u16_le(body_, 0);
  put_u16_le(body_, 0);
  put_u16_le(body_, width_);
  put_u16_le(body_, height_);
  body_.push_back('\0');
  body_.push_back('\x08');
  const std::string data = lzw(indices);
  for (size_t at = 0; at < data.size(); at += 255) {
    const size_t n = std::min<size_t>(255, data.size() - at);
    body_.push_back(static_cast<char>(n));
    body_.append(data, at, n);
  }
  body_.push_back('\0');
  ++frames_;
}

std::string GifEncoder::bytes() const {
  std::string out = "GIF89a";
  put_u16_le(out, width_);
  put_u16_le(out, height_);
  out += std::string("\xf7\x00\x00", 3);  // global table of 256 colours
  for (const RgbColor& c : colors_) {
    out.push_back(static_cast<char>(c.r));
    out.push_back(static_cast<char>(c.g));
    out.push_back(static_cast<char>(c.b));
  }
  out += std::string("\x21\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00", 19);  // loop forever
  return out + body_ + "\x3b";
}

void GifEncoder::save(const std::string& path) const {
  if (frames_ == 0) throw std::runtime_error("GifEncoder: no frames to save to " + path);
  write_file_atomically(path, bytes());
}

std::vector<std::vector<uint8_t>> decode_gif_indices(const std::string& s, int* width,
                                                     int* height) {
  const auto u16 = [&](size_t at) {
    return static_cast<uint8_t>(s.at(at)) | static_cast<uint8_t>(s.at(at + 1)) << 8;
  };
  if (s.compare(0, 6, "GIF89a") != 0) throw std::runtime_error("not a GIF89a file");
  *width = u16(6);
  *height = u16(8);
  const uint8_t flags = static_cast<uint8_t>(s.at(10));
  size_t at = 13 + ((flags & 0x80) ? 3 * (2 << (flags & 7)) : 0);
  std::vector<std::vector<uint8_t>> frames;
  while (at < s.size()) {
    const uint8_t tag = static_cast<uint8_t>(s.at(at));
    if (tag == 0x3b) break;
    if (tag == 0x21) {  // extension: skip its sub-blocks
      at += 2;
      while (s.at(at) != 0) at += 1 + static_cast<uint8_t>(s.at(at));
      ++at;
      continue;
    }
    if (tag != 0x2c) throw std::runtime_error("GIF: unexpected block");
    const int w = u16(at + 5), h = u16(at + 7);
    at += 10;
    const int min_code = static_cast<uint8_t>(s.at(at++));
    std::string data;
    while (s.at(at) != 0) {
      const int n = static_cast<uint8_t>(s.at(at));
      data.append(s, at + 1, n);
      at += 1 + n;
    }
    ++at;
    const int clear = 1 << min_code, end = clear + 1;
    std::vector<std::vector<uint8_t>> table;
    const auto reset = [&] {
      table.assign(clear + 2, {});
      for (int i = 0; i < clear; ++i) table[i] = {static_cast<uint8_t>(i)};
    };
    reset();
    int width_bits = min_code + 1, prev = -1;
    size_t bit = 0;
    std::vector<uint8_t> out;
    for (;;) {
      if (bit + width_bits > 8 * data.size()) throw std::runtime_error("GIF: truncated data");
      int code = 0;
      for (int k = 0; k < width_bits; ++k, ++bit) {
        code |= ((static_cast<uint8_t>(data[bit / 8]) >> (bit % 8)) & 1) << k;
      }
      if (code == clear) {
        reset();
        width_bits = min_code + 1;
        prev = -1;
        continue;
      }
      if (code == end) break;
      std::vector<uint8_t> entry;
      if (code < static_cast<int>(table.size())) {
        entry = table[code];
      } else if (code == static_cast<int>(table.size()) && prev >= 0) {
        entry = table[prev];
        entry.push_back(table[prev][0]);
      } else {
        throw std::runtime_error("GIF: bad code");
      }
      if (prev >= 0) {
        std::vector<uint8_t> added = table[prev];
        added.push_back(entry[0]);
        table.push_back(added);
        if (static_cast<int>(table.size()) == (1 << width_bits) && width_bits < 12) ++width_bits;
      }
      out.insert(out.end(), entry.begin(), entry.end());
      prev = code;
    }
    if (static_cast<int>(out.size()) != w * h) throw std::runtime_error("GIF: wrong pixel count");
    frames.push_back(out);
  }
  return frames;
}

}  // namespace sa_rl
