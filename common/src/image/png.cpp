#include "soi/common/image/png.hpp"

#include <png.h>

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>

namespace soi::image {

namespace {

// Everything libpng's callbacks touch. Plain data only: it lives in the C++ caller's frame and
// is reached by pointer from the frames that setjmp, so a longjmp skips no destructor.
struct ReadContext {
  char error[256];
  const std::uint8_t* data;
  std::size_t size;
  std::size_t pos;
  png_uint_32 width;
  png_uint_32 height;
  int channels;
  int bit_depth;
  int color_type;
  std::size_t rowbytes;
};

struct WriteContext {
  char error[256];
  std::vector<std::uint8_t>* out;
};

// error_ptr is the first member (char error[256]) of either context.
void OnError(png_structp png, png_const_charp message) {
  char* error = static_cast<char*>(png_get_error_ptr(png));
  // A message cut to the buffer is still the message.
  static_cast<void>(std::snprintf(error, 256, "%s", message != nullptr ? message : "(no message)"));
  png_longjmp(png, 1);
}

// Warnings (e.g. a bad CRC in an ancillary chunk libpng then skips) are not failures.
void OnWarning(png_structp /*png*/, png_const_charp /*message*/) {}

void ReadFromMemory(png_structp png, png_bytep out, png_size_t length) {
  auto* ctx = static_cast<ReadContext*>(png_get_io_ptr(png));
  if (length > ctx->size - ctx->pos) {
    char message[128];
    static_cast<void>(std::snprintf(message, sizeof message,
                                    "unexpected end of data: needed %zu bytes at byte %zu of %zu",
                                    static_cast<std::size_t>(length), ctx->pos, ctx->size));
    png_error(png, message);
  }
  std::memcpy(out, ctx->data + ctx->pos, length);
  ctx->pos += length;
}

// The three *Phase functions are the only frames that setjmp: they hold plain locals only and
// are kept out of line, so libpng's longjmp never crosses or lands in a frame that owns C++
// objects.
[[gnu::noinline]] int ReadHeaderPhase(png_structp png, png_infop info, ReadContext* ctx) {
  if (setjmp(png_jmpbuf(png))) return -1;
  png_set_read_fn(png, ctx, ReadFromMemory);
  png_read_info(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  const int color_type = png_get_color_type(png, info);
  ctx->bit_depth = bit_depth;
  ctx->color_type = color_type;
  if (bit_depth == 16) png_set_scale_16(png);  // rounds, unlike png_set_strip_16
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  // After expansion a palette with tRNS carries alpha too; strip it whatever its source.
  png_set_strip_alpha(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  ctx->width = png_get_image_width(png, info);
  ctx->height = png_get_image_height(png, info);
  ctx->channels = png_get_channels(png, info);
  ctx->rowbytes = png_get_rowbytes(png, info);
  if (png_get_bit_depth(png, info) != 8) png_error(png, "unexpected bit depth after transforms");
  return 0;
}

[[gnu::noinline]] int ReadRowsPhase(png_structp png, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return -1;
  png_read_image(png, rows);
  png_read_end(png, nullptr);  // reads to IEND, so a truncated tail is an error too
  return 0;
}

struct ReadHandles {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~ReadHandles() {
    if (png != nullptr) png_destroy_read_struct(&png, info != nullptr ? &info : nullptr, nullptr);
  }
};

struct WriteHandles {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~WriteHandles() {
    if (png != nullptr) png_destroy_write_struct(&png, info != nullptr ? &info : nullptr);
  }
};

bool AppendBytes(std::vector<std::uint8_t>* out, const std::uint8_t* data, std::size_t n) noexcept {
  try {
    out->insert(out->end(), data, data + n);
    return true;
  } catch (const std::bad_alloc&) {
    return false;
  }
}

void WriteToMemory(png_structp png, png_bytep data, png_size_t length) {
  auto* ctx = static_cast<WriteContext*>(png_get_io_ptr(png));
  // The exception (if any) is caught inside AppendBytes; only then may png_error longjmp.
  if (!AppendBytes(ctx->out, data, length)) png_error(png, "out of memory writing PNG");
}

void FlushNothing(png_structp /*png*/) {}

[[gnu::noinline]] int WritePhase(png_structp png, png_infop info, WriteContext* ctx,
                                 png_uint_32 width, png_uint_32 height, int color_type, int level,
                                 png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return -1;
  png_set_write_fn(png, ctx, WriteToMemory, FlushNothing);
  png_set_compression_level(png, level);
  png_set_IHDR(png, info, width, height, 8, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return 0;
}

Result<std::vector<std::uint8_t>> ReadWholeFile(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return ErrnoStatus("opening PNG " + path.string(), errno);
  std::vector<std::uint8_t> bytes;
  std::uint8_t chunk[1 << 16];
  for (;;) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    bytes.insert(bytes.end(), chunk, chunk + n);
    if (n < sizeof chunk) break;
  }
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  static_cast<void>(std::fclose(f));  // opened for reading: closing loses nothing
  if (failed) return ErrnoStatus("reading PNG " + path.string(), err);
  return bytes;
}

}  // namespace

Status PngWriteOptions::Validate() const {
  if (compression_level < 0 || compression_level > 9) {
    return InvalidArgument("PngWriteOptions.compression_level is " +
                           std::to_string(compression_level) + " (expected 0 .. 9)");
  }
  return Status::Ok();
}

Result<Image> DecodePng(std::span<const std::uint8_t> png, const PngReadOptions& options,
                        std::string_view name) {
  const std::string who = "PNG " + std::string(name);
  if (png.size() < 8 || png_sig_cmp(png.data(), 0, 8) != 0) {
    return ParseError(who + ": bytes 0-7 are not the PNG signature (" + std::to_string(png.size()) +
                      " bytes in all)");
  }
  ReadContext ctx{};
  ctx.data = png.data();
  ctx.size = png.size();
  ReadHandles handles;
  handles.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, ctx.error, OnError, OnWarning);
  if (handles.png == nullptr) return Internal(who + ": png_create_read_struct failed");
  handles.info = png_create_info_struct(handles.png);
  if (handles.info == nullptr) return Internal(who + ": png_create_info_struct failed");

  if (ReadHeaderPhase(handles.png, handles.info, &ctx) != 0) {
    return ParseError(who + ": " + ctx.error);
  }
  const std::int64_t pixels = std::int64_t{ctx.width} * ctx.height;
  if (pixels > options.max_pixels) {
    return InvalidArgument(who + ": header says " + std::to_string(ctx.width) + "x" +
                           std::to_string(ctx.height) + " = " + std::to_string(pixels) +
                           " pixels, above the limit of " + std::to_string(options.max_pixels) +
                           " (PngReadOptions.max_pixels)");
  }
  if (ctx.channels != 1 && ctx.channels != 3) {
    return Internal(who + ": " + std::to_string(ctx.channels) +
                    " channels after normalisation (expected 1 or 3)");
  }
  const PixelFormat format = ctx.channels == 1 ? PixelFormat::kGray8 : PixelFormat::kRgb8;
  Image image(static_cast<int>(ctx.width), static_cast<int>(ctx.height), format);
  if (ctx.rowbytes > image.stride()) {
    return Internal(who + ": libpng row of " + std::to_string(ctx.rowbytes) +
                    " bytes exceeds the image stride");
  }
  std::vector<png_bytep> rows(ctx.height);
  for (png_uint_32 y = 0; y < ctx.height; ++y) rows[y] = image.row(static_cast<int>(y));
  if (ReadRowsPhase(handles.png, rows.data()) != 0) {
    return Corrupt(who + ": " + ctx.error + " (while reading the " + std::to_string(ctx.width) +
                   "x" + std::to_string(ctx.height) + " image data)");
  }
  return image;
}

Result<Image> ReadPng(const std::filesystem::path& path, const PngReadOptions& options) {
  SOI_ASSIGN_OR_RETURN(const std::vector<std::uint8_t> bytes, ReadWholeFile(path));
  return DecodePng(bytes, options, path.string());
}

Result<std::vector<std::uint8_t>> EncodePng(ConstImageView image, const PngWriteOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  SOI_RETURN_IF_ERROR(image.Validate("PNG encode"));
  if (image.format != PixelFormat::kGray8 && image.format != PixelFormat::kRgb8) {
    return Unsupported(std::string("PNG encode: pixel format ") + PixelFormatName(image.format) +
                       " (expected gray8 or rgb8)");
  }
  std::vector<std::uint8_t> out;
  WriteContext ctx{};
  ctx.out = &out;
  WriteHandles handles;
  handles.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, ctx.error, OnError, OnWarning);
  if (handles.png == nullptr) return Internal("PNG encode: png_create_write_struct failed");
  handles.info = png_create_info_struct(handles.png);
  if (handles.info == nullptr) return Internal("PNG encode: png_create_info_struct failed");
  // libpng takes non-const row pointers but only reads them when writing.
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) rows[y] = const_cast<png_bytep>(image.row(y));
  const int color_type =
      image.format == PixelFormat::kGray8 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB;
  if (WritePhase(handles.png, handles.info, &ctx, static_cast<png_uint_32>(image.width),
                 static_cast<png_uint_32>(image.height), color_type, options.compression_level,
                 rows.data()) != 0) {
    return Internal(std::string("PNG encode of ") + std::to_string(image.width) + "x" +
                    std::to_string(image.height) + ": " + ctx.error);
  }
  return out;
}

Status WritePng(const std::filesystem::path& path, ConstImageView image,
                const PngWriteOptions& options) {
  auto encoded = EncodePng(image, options);
  if (!encoded.ok()) return encoded.status().WithContext("writing PNG " + path.string());
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return ErrnoStatus("creating PNG " + path.string(), errno);
  const std::vector<std::uint8_t>& bytes = encoded.value();
  const bool wrote = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  int err = errno;
  if (std::fclose(f) != 0 && wrote) {
    err = errno;
    return ErrnoStatus("closing PNG " + path.string(), err);
  }
  if (!wrote) return ErrnoStatus("writing PNG " + path.string(), err);
  return Status::Ok();
}

}  // namespace soi::image
