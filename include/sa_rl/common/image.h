#pragma once

// RGB images and the two file formats the renderers write: PNG (one frame, zlib-compressed)
// and animated GIF (an episode). Both are written atomically.

#include <cstdint>
#include <string>
#include <vector>

namespace sa_rl {

struct RgbColor {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const RgbColor& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const RgbColor& o) const { return !(*this == o); }
};

struct RgbImage {
  RgbImage() = default;
  RgbImage(int width, int height, RgbColor fill = {});
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;  // row-major, 3 bytes per pixel

  RgbColor at(int x, int y) const;
  void set(int x, int y, RgbColor c);
  void fill_rect(int x, int y, int w, int h, RgbColor c);
  // Copies `other` with its top-left corner at (x, y), clipped to this image.
  void paste(const RgbImage& other, int x, int y);
};

// Throws std::runtime_error on an empty image or an I/O failure.
void write_png(const std::string& path, const RgbImage& image);
// Reads a PNG as write_png writes them (8-bit RGB, not interlaced, any of the five row
// filters); throws std::runtime_error on anything else.
RgbImage read_png(const std::string& path);

// Frames of one size, encoded as they come; save() writes the looping animation. Colours map
// exactly onto the palette given at construction (up to 40 colours) and otherwise to the
// nearest colour of a 6x6x6 cube.
class GifEncoder {
 public:
  GifEncoder(int width, int height, int delay_centiseconds, std::vector<RgbColor> palette);
  void add_frame(const RgbImage& frame);  // throws std::invalid_argument on another size
  int frames() const { return frames_; }
  std::string bytes() const;  // the whole file
  void save(const std::string& path) const;

 private:
  uint8_t index_of(RgbColor c) const;
  int width_, height_, delay_;
  std::vector<RgbColor> colors_;  // 256 entries
  int exact_ = 0;                 // colours_[0, exact_) are the given palette
  std::string body_;
  int frames_ = 0;
};

// The inverse of the encoder's frame data (tests): the palette indices of every frame.
std::vector<std::vector<uint8_t>> decode_gif_indices(const std::string& bytes, int* width,
                                                     int* height);

}  // namespace sa_rl
