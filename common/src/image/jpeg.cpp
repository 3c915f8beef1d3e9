#include "soi/common/image/jpeg.hpp"

#include <turbojpeg.h>

#include <climits>
#include <cstring>
#include <string>
#include <utility>

namespace soi::image {

namespace {

int ToTjSamp(ChromaSubsampling s) {
  switch (s) {
    case ChromaSubsampling::k444: return TJSAMP_444;
    case ChromaSubsampling::k422: return TJSAMP_422;
    case ChromaSubsampling::k420: return TJSAMP_420;
    case ChromaSubsampling::kGray: return TJSAMP_GRAY;
    case ChromaSubsampling::k440: return TJSAMP_440;
    case ChromaSubsampling::k411: return TJSAMP_411;
  }
  return TJSAMP_420;
}

bool FromTjSamp(int samp, ChromaSubsampling* out) {
  switch (samp) {
    case TJSAMP_444: *out = ChromaSubsampling::k444; return true;
    case TJSAMP_422: *out = ChromaSubsampling::k422; return true;
    case TJSAMP_420: *out = ChromaSubsampling::k420; return true;
    case TJSAMP_GRAY: *out = ChromaSubsampling::kGray; return true;
    case TJSAMP_440: *out = ChromaSubsampling::k440; return true;
    case TJSAMP_411: *out = ChromaSubsampling::k411; return true;
    default: return false;
  }
}

// TurboJPEG's message for the last failure on `handle` (it keeps one per handle).
std::string TjMessage(tjhandle handle) {
  const char* msg = tjGetErrorStr2(handle);
  return msg != nullptr ? std::string(msg) : std::string("(no message)");
}

int TjPixelFormat(PixelFormat f) {
  return f == PixelFormat::kGray8 ? TJPF_GRAY : TJPF_RGB;
}

}  // namespace

const char* ChromaSubsamplingName(ChromaSubsampling s) {
  switch (s) {
    case ChromaSubsampling::k444: return "4:4:4";
    case ChromaSubsampling::k422: return "4:2:2";
    case ChromaSubsampling::k420: return "4:2:0";
    case ChromaSubsampling::kGray: return "gray";
    case ChromaSubsampling::k440: return "4:4:0";
    case ChromaSubsampling::k411: return "4:1:1";
  }
  return "unknown";
}

Status JpegEncodeOptions::Validate() const {
  if (quality < 1 || quality > 100) {
    return InvalidArgument("JpegEncodeOptions.quality is " + std::to_string(quality) +
                           " (expected 1 .. 100)");
  }
  return Status::Ok();
}

// ---- encoder ------------------------------------------------------------------------------

struct JpegEncoder::State {
  tjhandle handle = nullptr;
  unsigned char* buffer = nullptr;  // tjAlloc'd, reused across frames
  unsigned long capacity = 0;
  bool stale = false;  // after a failure the handle is replaced, as in the decoder below

  Status Ready() {
    if (!stale && handle != nullptr) return Status::Ok();
    if (handle != nullptr) tjDestroy(handle);
    handle = tjInitCompress();
    if (handle == nullptr) return Internal("tjInitCompress failed: " + TjMessage(nullptr));
    stale = false;
    return Status::Ok();
  }

  ~State() {
    if (buffer != nullptr) tjFree(buffer);
    if (handle != nullptr) tjDestroy(handle);
  }
};

JpegEncoder::JpegEncoder(std::unique_ptr<State> state) : state_(std::move(state)) {}
JpegEncoder::JpegEncoder(JpegEncoder&&) noexcept = default;
JpegEncoder& JpegEncoder::operator=(JpegEncoder&&) noexcept = default;
JpegEncoder::~JpegEncoder() = default;

Result<JpegEncoder> JpegEncoder::Create() {
  auto state = std::make_unique<State>();
  state->handle = tjInitCompress();
  if (state->handle == nullptr) {
    return Internal("tjInitCompress failed: " + TjMessage(nullptr));
  }
  return JpegEncoder(std::move(state));
}

std::size_t JpegEncoder::buffer_capacity() const {
  return state_ ? state_->capacity : 0;
}

Result<std::span<const std::uint8_t>> JpegEncoder::Encode(ConstImageView image,
                                                          const JpegEncodeOptions& options) {
  if (!state_) return FailedPrecondition("JpegEncoder: used after move");
  SOI_RETURN_IF_ERROR(options.Validate());
  SOI_RETURN_IF_ERROR(image.Validate("JPEG encode"));
  if (image.format != PixelFormat::kGray8 && image.format != PixelFormat::kRgb8) {
    return Unsupported(std::string("JPEG encode: pixel format ") + PixelFormatName(image.format) +
                       " (expected gray8 or rgb8)");
  }
  if (image.stride > static_cast<std::size_t>(INT_MAX)) {
    return InvalidArgument("JPEG encode: stride " + std::to_string(image.stride) +
                           " bytes does not fit TurboJPEG's int pitch");
  }
  const int samp =
      image.format == PixelFormat::kGray8 ? TJSAMP_GRAY : ToTjSamp(options.subsampling);
  const unsigned long need = tjBufSize(image.width, image.height, samp);
  if (need == static_cast<unsigned long>(-1)) {
    return InvalidArgument("JPEG encode: " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) +
                           " is too large for JPEG: " + TjMessage(nullptr));
  }
  if (need > static_cast<unsigned long>(INT_MAX)) {
    return InvalidArgument("JPEG encode: worst-case output of " + std::to_string(need) +
                           " bytes exceeds what tjAlloc can provide");
  }
  if (need > state_->capacity) {
    // Grow once to the worst case for this frame size; TJFLAG_NOREALLOC then guarantees
    // TurboJPEG writes into this buffer and never reallocates behind our back.
    if (state_->buffer != nullptr) tjFree(state_->buffer);
    state_->capacity = 0;
    state_->buffer = tjAlloc(static_cast<int>(need));
    if (state_->buffer == nullptr) {
      return Internal("JPEG encode: tjAlloc of " + std::to_string(need) + " bytes failed");
    }
    state_->capacity = need;
  }
  SOI_RETURN_IF_ERROR(state_->Ready());
  unsigned long size = state_->capacity;
  int flags = TJFLAG_NOREALLOC;
  if (options.fast_dct) flags |= TJFLAG_FASTDCT;
  if (tjCompress2(state_->handle, image.data, image.width, static_cast<int>(image.stride),
                  image.height, TjPixelFormat(image.format), &state_->buffer, &size, samp,
                  options.quality, flags) != 0) {
    state_->stale = true;
    return Internal("JPEG encode of " + std::to_string(image.width) + "x" +
                    std::to_string(image.height) + " " + PixelFormatName(image.format) +
                    ": tjCompress2 failed: " + TjMessage(state_->handle));
  }
  return std::span<const std::uint8_t>(state_->buffer, size);
}

Status JpegEncoder::EncodeTo(ConstImageView image, const JpegEncodeOptions& options,
                             std::vector<std::uint8_t>* out) {
  SOI_ASSIGN_OR_RETURN(const std::span<const std::uint8_t> bytes, Encode(image, options));
  out->assign(bytes.begin(), bytes.end());
  return Status::Ok();
}

// ---- decoder ------------------------------------------------------------------------------

// libjpeg-turbo 2.1's tjDecompressHeader3 returns from a failure without aborting the
// decompressor, so the next call on that handle resumes the old marker parser on new data
// ("Bogus marker length" on a valid file). After any failure the handle is therefore replaced
// before its next use: failures are rare, and tjInitDecompress costs microseconds.
struct JpegDecoder::State {
  tjhandle handle = nullptr;
  bool stale = false;

  Status Ready() {
    if (!stale && handle != nullptr) return Status::Ok();
    if (handle != nullptr) tjDestroy(handle);
    handle = tjInitDecompress();
    if (handle == nullptr) return Internal("tjInitDecompress failed: " + TjMessage(nullptr));
    stale = false;
    return Status::Ok();
  }
  ~State() {
    if (handle != nullptr) tjDestroy(handle);
  }
};

JpegDecoder::JpegDecoder(std::unique_ptr<State> state) : state_(std::move(state)) {}
JpegDecoder::JpegDecoder(JpegDecoder&&) noexcept = default;
JpegDecoder& JpegDecoder::operator=(JpegDecoder&&) noexcept = default;
JpegDecoder::~JpegDecoder() = default;

Result<JpegDecoder> JpegDecoder::Create() {
  auto state = std::make_unique<State>();
  state->handle = tjInitDecompress();
  if (state->handle == nullptr) {
    return Internal("tjInitDecompress failed: " + TjMessage(nullptr));
  }
  return JpegDecoder(std::move(state));
}

Result<JpegHeader> JpegDecoder::ReadHeader(std::span<const std::uint8_t> jpeg) {
  if (!state_) return FailedPrecondition("JpegDecoder: used after move");
  if (jpeg.empty()) return ParseError("JPEG header: empty buffer (0 bytes)");
  if (jpeg.size() < 2 || jpeg[0] != 0xFF || jpeg[1] != 0xD8) {
    return ParseError("JPEG header: bytes 0-1 are not the SOI marker FF D8 (not a JPEG file)");
  }
  SOI_RETURN_IF_ERROR(state_->Ready());
  int width = 0;
  int height = 0;
  int samp = -1;
  int colorspace = -1;
  if (tjDecompressHeader3(state_->handle, jpeg.data(), jpeg.size(), &width, &height, &samp,
                          &colorspace) != 0) {
    state_->stale = true;
    // A warning (e.g. extraneous bytes) with a usable header is not a failure of the probe;
    // strict decoding reports it.
    const bool usable =
        tjGetErrorCode(state_->handle) == TJERR_WARNING && width > 0 && height > 0 && samp >= 0;
    if (!usable) {
      return ParseError("JPEG header (" + std::to_string(jpeg.size()) +
                        " bytes): " + TjMessage(state_->handle));
    }
  }
  JpegHeader header;
  header.width = width;
  header.height = height;
  if (!FromTjSamp(samp, &header.subsampling)) {
    return Unsupported("JPEG header: unknown chroma subsampling code " + std::to_string(samp));
  }
  switch (colorspace) {
    case TJCS_GRAY: header.components = 1; break;
    case TJCS_RGB:
    case TJCS_YCbCr: header.components = 3; break;
    case TJCS_CMYK:
    case TJCS_YCCK: header.components = 4; break;
    default:
      return Unsupported("JPEG header: unknown colour space code " + std::to_string(colorspace));
  }
  header.native_format = header.components == 1 ? PixelFormat::kGray8 : PixelFormat::kRgb8;
  return header;
}

namespace {

Status CheckPixelLimit(const JpegHeader& header, const JpegDecodeOptions& options) {
  const std::int64_t pixels = std::int64_t{header.width} * header.height;
  if (pixels > options.max_pixels) {
    return InvalidArgument("JPEG decode: header says " + std::to_string(header.width) + "x" +
                           std::to_string(header.height) + " = " + std::to_string(pixels) +
                           " pixels, above the limit of " + std::to_string(options.max_pixels) +
                           " (JpegDecodeOptions.max_pixels)");
  }
  return Status::Ok();
}

}  // namespace

Status JpegDecoder::DecodeInto(std::span<const std::uint8_t> jpeg, ImageView out,
                               const JpegDecodeOptions& options) {
  SOI_ASSIGN_OR_RETURN(const JpegHeader header, ReadHeader(jpeg));
  SOI_RETURN_IF_ERROR(CheckPixelLimit(header, options));
  return DecodeKnown(jpeg, header, out, options);
}

Status JpegDecoder::DecodeKnown(std::span<const std::uint8_t> jpeg, const JpegHeader& header,
                                ImageView out, const JpegDecodeOptions& options) {
  SOI_RETURN_IF_ERROR(out.Validate("JPEG decode destination"));
  if (out.format != PixelFormat::kGray8 && out.format != PixelFormat::kRgb8) {
    return Unsupported(std::string("JPEG decode: destination format ") +
                       PixelFormatName(out.format) + " (expected gray8 or rgb8)");
  }
  if (out.width != header.width || out.height != header.height) {
    return InvalidArgument("JPEG decode: destination is " + std::to_string(out.width) + "x" +
                           std::to_string(out.height) + " but the JPEG is " +
                           std::to_string(header.width) + "x" + std::to_string(header.height));
  }
  if (out.stride > static_cast<std::size_t>(INT_MAX)) {
    return InvalidArgument("JPEG decode: destination stride does not fit TurboJPEG's int pitch");
  }
  SOI_RETURN_IF_ERROR(state_->Ready());
  // LIMITSCANS bounds the work a hostile progressive file can demand.
  int flags = TJFLAG_LIMITSCANS;
  if (options.strict) flags |= TJFLAG_STOPONWARNING;
  if (options.fast_upsample) flags |= TJFLAG_FASTUPSAMPLE;
  if (options.fast_dct) flags |= TJFLAG_FASTDCT;
  if (tjDecompress2(state_->handle, jpeg.data(), jpeg.size(), out.data, out.width,
                    static_cast<int>(out.stride), out.height, TjPixelFormat(out.format),
                    flags) != 0) {
    state_->stale = true;
    const bool warning = tjGetErrorCode(state_->handle) == TJERR_WARNING;
    if (options.strict || !warning) {
      return Corrupt("JPEG decode of " + std::to_string(header.width) + "x" +
                     std::to_string(header.height) + " (" + std::to_string(jpeg.size()) +
                     " bytes): " + TjMessage(state_->handle));
    }
  }
  return Status::Ok();
}

Status JpegDecoder::Decode(std::span<const std::uint8_t> jpeg, Image* out,
                           const JpegDecodeOptions& options) {
  SOI_ASSIGN_OR_RETURN(const JpegHeader header, ReadHeader(jpeg));
  SOI_RETURN_IF_ERROR(CheckPixelLimit(header, options));
  PixelFormat format = header.native_format;
  if (options.output == JpegDecodeOptions::Output::kGray8) format = PixelFormat::kGray8;
  if (options.output == JpegDecodeOptions::Output::kRgb8) format = PixelFormat::kRgb8;
  SOI_RETURN_IF_ERROR(out->Reset(header.width, header.height, format));
  return DecodeKnown(jpeg, header, out->view(), options);
}

Result<Image> JpegDecoder::Decode(std::span<const std::uint8_t> jpeg,
                                  const JpegDecodeOptions& options) {
  Image out;
  SOI_RETURN_IF_ERROR(Decode(jpeg, &out, options));
  return out;
}

// ---- one-shot helpers ---------------------------------------------------------------------

Result<std::vector<std::uint8_t>> EncodeJpeg(ConstImageView image,
                                             const JpegEncodeOptions& options) {
  SOI_ASSIGN_OR_RETURN(JpegEncoder encoder, JpegEncoder::Create());
  std::vector<std::uint8_t> out;
  SOI_RETURN_IF_ERROR(encoder.EncodeTo(image, options, &out));
  return out;
}

Result<Image> DecodeJpeg(std::span<const std::uint8_t> jpeg, const JpegDecodeOptions& options) {
  SOI_ASSIGN_OR_RETURN(JpegDecoder decoder, JpegDecoder::Create());
  return decoder.Decode(jpeg, options);
}

Result<JpegHeader> ProbeJpeg(std::span<const std::uint8_t> jpeg) {
  SOI_ASSIGN_OR_RETURN(JpegDecoder decoder, JpegDecoder::Create());
  return decoder.ReadHeader(jpeg);
}

}  // namespace soi::image
