#include "soi/host/sea/codec.hpp"

#include <jxl/decode.h>
#include <jxl/decode_cxx.h>
#include <jxl/encode.h>
#include <jxl/encode_cxx.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "soi/common/image/jpeg.hpp"

namespace soi::sea {

const char* CodecName(Codec codec) {
  switch (codec) {
    case Codec::kJpeg: return "jpeg";
    case Codec::kJxl: return "jxl";
  }
  return "unknown";
}

Result<Codec> ParseCodec(const std::string& name) {
  if (name == "jpeg") return Codec::kJpeg;
  if (name == "jxl") return Codec::kJxl;
  return InvalidArgument("codec '" + name + "': expected jpeg or jxl");
}

Status CodecOptions::Validate() const {
  if (quality < 1 || quality > 100)
    return InvalidArgument("quality must be 1..100, got " + std::to_string(quality));
  if (jxl_effort < 1 || jxl_effort > 9)
    return InvalidArgument("jxl_effort must be 1..9, got " + std::to_string(jxl_effort));
  if (codec != Codec::kJpeg && codec != Codec::kJxl) return InvalidArgument("unknown codec");
  return Status::Ok();
}

namespace {

// cjxl's mapping from a JPEG-like quality to a Butteraugli distance.
float JxlDistance(int q) {
  if (q >= 100) return 0.0f;
  if (q >= 30) return 0.1f + static_cast<float>(100 - q) * 0.09f;
  return 6.4f + std::pow(2.5f, static_cast<float>(30 - q) / 5.0f) / 6.25f;
}

Result<std::vector<std::uint8_t>> EncodeJxl(const image::Image& rgb, const CodecOptions& o) {
  JxlEncoderPtr enc = JxlEncoderMake(nullptr);
  if (!enc) return Internal("jxl: cannot create an encoder");
  JxlBasicInfo info;
  JxlEncoderInitBasicInfo(&info);
  info.xsize = static_cast<std::uint32_t>(rgb.width());
  info.ysize = static_cast<std::uint32_t>(rgb.height());
  info.bits_per_sample = 8;
  info.num_color_channels = 3;
  info.uses_original_profile = JXL_FALSE;
  if (JxlEncoderSetBasicInfo(enc.get(), &info) != JXL_ENC_SUCCESS)
    return Internal("jxl: JxlEncoderSetBasicInfo failed");
  JxlColorEncoding color;
  JxlColorEncodingSetToSRGB(&color, JXL_FALSE);
  if (JxlEncoderSetColorEncoding(enc.get(), &color) != JXL_ENC_SUCCESS)
    return Internal("jxl: JxlEncoderSetColorEncoding failed");
  JxlEncoderFrameSettings* fs = JxlEncoderFrameSettingsCreate(enc.get(), nullptr);
  JxlEncoderSetFrameDistance(fs, JxlDistance(o.quality));
  JxlEncoderFrameSettingsSetOption(fs, JXL_ENC_FRAME_SETTING_EFFORT, o.jxl_effort);
  const JxlPixelFormat fmt{3, JXL_TYPE_UINT8, JXL_NATIVE_ENDIAN, 0};
  std::vector<std::uint8_t> packed(static_cast<std::size_t>(rgb.width()) * 3 *
                                   static_cast<std::size_t>(rgb.height()));
  const std::size_t row = static_cast<std::size_t>(rgb.width()) * 3;
  for (int y = 0; y < rgb.height(); ++y)
    std::memcpy(packed.data() + row * static_cast<std::size_t>(y), rgb.row(y), row);
  if (JxlEncoderAddImageFrame(fs, &fmt, packed.data(), packed.size()) != JXL_ENC_SUCCESS)
    return Internal("jxl: JxlEncoderAddImageFrame failed");
  JxlEncoderCloseInput(enc.get());
  std::vector<std::uint8_t> out(std::size_t{64} * 1024);
  std::uint8_t* next = out.data();
  std::size_t avail = out.size();
  for (;;) {
    const JxlEncoderStatus st = JxlEncoderProcessOutput(enc.get(), &next, &avail);
    if (st == JXL_ENC_SUCCESS) break;
    if (st != JXL_ENC_NEED_MORE_OUTPUT) return Internal("jxl: JxlEncoderProcessOutput failed");
    const std::size_t used = static_cast<std::size_t>(next - out.data());
    out.resize(out.size() * 2);
    next = out.data() + used;
    avail = out.size() - used;
  }
  out.resize(static_cast<std::size_t>(next - out.data()));
  return out;
}

Result<image::Image> DecodeJxl(std::span<const std::uint8_t> bytes, int width, int height) {
  JxlDecoderPtr dec = JxlDecoderMake(nullptr);
  if (!dec) return Internal("jxl: cannot create a decoder");
  if (JxlDecoderSubscribeEvents(dec.get(), JXL_DEC_BASIC_INFO | JXL_DEC_FULL_IMAGE) !=
      JXL_DEC_SUCCESS)
    return Internal("jxl: JxlDecoderSubscribeEvents failed");
  JxlDecoderSetInput(dec.get(), bytes.data(), bytes.size());
  JxlDecoderCloseInput(dec.get());
  const JxlPixelFormat fmt{3, JXL_TYPE_UINT8, JXL_NATIVE_ENDIAN, 0};
  std::vector<std::uint8_t> packed;
  for (;;) {
    const JxlDecoderStatus st = JxlDecoderProcessInput(dec.get());
    if (st == JXL_DEC_ERROR) return Corrupt("jxl: the stream does not decode");
    if (st == JXL_DEC_NEED_MORE_INPUT) return Corrupt("jxl: the stream is truncated");
    if (st == JXL_DEC_BASIC_INFO) {
      JxlBasicInfo info;
      if (JxlDecoderGetBasicInfo(dec.get(), &info) != JXL_DEC_SUCCESS)
        return Corrupt("jxl: no basic info");
      if (static_cast<int>(info.xsize) != width || static_cast<int>(info.ysize) != height) {
        return Corrupt("jxl: image is " + std::to_string(info.xsize) + "x" +
                       std::to_string(info.ysize) + ", expected " + std::to_string(width) + "x" +
                       std::to_string(height));
      }
    } else if (st == JXL_DEC_NEED_IMAGE_OUT_BUFFER) {
      packed.assign(static_cast<std::size_t>(width) * 3 * static_cast<std::size_t>(height), 0);
      if (JxlDecoderSetImageOutBuffer(dec.get(), &fmt, packed.data(), packed.size()) !=
          JXL_DEC_SUCCESS)
        return Corrupt("jxl: output buffer refused");
    } else if (st == JXL_DEC_FULL_IMAGE) {
      break;
    } else if (st == JXL_DEC_SUCCESS) {
      return Corrupt("jxl: the stream ended without an image");
    }
  }
  image::Image out(width, height, image::PixelFormat::kRgb8);
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  for (int y = 0; y < height; ++y)
    std::memcpy(out.row(y), packed.data() + row * static_cast<std::size_t>(y), row);
  return out;
}

Status CheckPair(const image::Image& a, const image::Image& b) {
  if (a.format() != image::PixelFormat::kRgb8 || b.format() != image::PixelFormat::kRgb8)
    return InvalidArgument("residual: images must be RGB8");
  if (a.width() != b.width() || a.height() != b.height()) {
    return InvalidArgument("residual: sizes differ (" + std::to_string(a.width()) + "x" +
                           std::to_string(a.height()) + " and " + std::to_string(b.width()) + "x" +
                           std::to_string(b.height()) + ")");
  }
  return Status::Ok();
}

}  // namespace

Result<std::vector<std::uint8_t>> EncodeImage(const image::Image& rgb,
                                              const CodecOptions& options) {
  SOI_RETURN_IF_ERROR(options.Validate());
  if (rgb.format() != image::PixelFormat::kRgb8 || rgb.empty())
    return InvalidArgument("encode: expected a non-empty RGB8 image");
  if (options.codec == Codec::kJxl) return EncodeJxl(rgb, options);
  image::JpegEncodeOptions jo;
  jo.quality = options.quality;
  return image::EncodeJpeg(rgb, jo);
}

Result<image::Image> DecodeImage(std::span<const std::uint8_t> bytes, Codec codec, int width,
                                 int height) {
  if (width <= 0 || height <= 0 || static_cast<std::int64_t>(width) * height > (1ll << 26)) {
    return InvalidArgument("decode: bad image size " + std::to_string(width) + "x" +
                           std::to_string(height));
  }
  if (codec == Codec::kJxl) return DecodeJxl(bytes, width, height);
  if (codec != Codec::kJpeg) return Corrupt("decode: unknown codec");
  image::JpegDecodeOptions jo;
  jo.output = image::JpegDecodeOptions::Output::kRgb8;
  jo.max_pixels = static_cast<std::int64_t>(width) * height;
  SOI_ASSIGN_OR_RETURN(image::Image img, image::DecodeJpeg(bytes, jo));
  if (img.width() != width || img.height() != height) {
    return Corrupt("jpeg: image is " + std::to_string(img.width()) + "x" +
                   std::to_string(img.height()) + ", expected " + std::to_string(width) + "x" +
                   std::to_string(height));
  }
  return img;
}

Result<image::Image> ResidualOf(const image::Image& target, const image::Image& prediction) {
  SOI_RETURN_IF_ERROR(CheckPair(target, prediction));
  image::Image r(target.width(), target.height(), image::PixelFormat::kRgb8);
  const int n = target.width() * 3;
  for (int y = 0; y < target.height(); ++y) {
    const std::uint8_t* t = target.row(y);
    const std::uint8_t* p = prediction.row(y);
    std::uint8_t* o = r.row(y);
    for (int i = 0; i < n; ++i)
      o[i] = static_cast<std::uint8_t>(std::clamp(t[i] - p[i] + 128, 0, 255));
  }
  return r;
}

Result<image::Image> AddResidual(const image::Image& prediction, const image::Image& residual) {
  SOI_RETURN_IF_ERROR(CheckPair(prediction, residual));
  image::Image r(prediction.width(), prediction.height(), image::PixelFormat::kRgb8);
  const int n = prediction.width() * 3;
  for (int y = 0; y < prediction.height(); ++y) {
    const std::uint8_t* p = prediction.row(y);
    const std::uint8_t* d = residual.row(y);
    std::uint8_t* o = r.row(y);
    for (int i = 0; i < n; ++i)
      o[i] = static_cast<std::uint8_t>(std::clamp(p[i] + d[i] - 128, 0, 255));
  }
  return r;
}

double ResidualEnergy(const image::Image& target, const image::Image& prediction, int step) {
  if (!CheckPair(target, prediction).ok() || step < 1) return INFINITY;
  double sum = 0;
  std::int64_t count = 0;
  for (int y = 0; y < target.height(); y += step) {
    const std::uint8_t* t = target.row(y);
    const std::uint8_t* p = prediction.row(y);
    for (int x = 0; x < target.width(); x += step) {
      for (int c = 0; c < 3; ++c) {
        const double d = t[3 * x + c] - p[3 * x + c];
        sum += d * d;
      }
      ++count;
    }
  }
  return count ? sum / static_cast<double>(count) : 0.0;
}

}  // namespace soi::sea
