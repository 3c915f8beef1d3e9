// JPEG encode and decode through TurboJPEG (libjpeg-turbo 2.x API: tjCompress2, tjDecompress2,
// tjDecompressHeader3).
//
// JpegEncoder and JpegDecoder each own one tjhandle and reuse it (and, for the encoder, its
// output buffer) across frames, so a capture or playback loop allocates nothing per frame once
// the frame size is stable. Keep one per thread: an object is NOT thread-safe (TurboJPEG handles
// carry per-call state and the encoder's output buffer is overwritten by every Encode), but
// distinct objects may be used concurrently from distinct threads.
//
// Corrupt input never crashes: every failure, including libjpeg's warnings about truncated or
// damaged data in strict mode, comes back as a Status naming what failed and TurboJPEG's own
// message (tjGetErrorStr2).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::image {

enum class ChromaSubsampling {
  k444,   // full-resolution chroma (near-lossless at q100)
  k422,   // chroma halved horizontally
  k420,   // chroma halved both ways (the default: a third fewer bytes than 4:4:4)
  kGray,  // luma only
  k440,   // chroma halved vertically (rare)
  k411,   // chroma quartered horizontally (rare)
};
const char* ChromaSubsamplingName(ChromaSubsampling s);

struct JpegEncodeOptions {
  int quality = 90;  // 1 .. 100
  // Used for RGB input; gray input is always written as a one-component (kGray) JPEG.
  ChromaSubsampling subsampling = ChromaSubsampling::k420;
  // TJFLAG_FASTDCT: a little faster, a little less accurate.
  bool fast_dct = false;

  // Ok, or InvalidArgument naming the field.
  Status Validate() const;
};

// What a JPEG header says, without decoding the image.
struct JpegHeader {
  int width = 0;
  int height = 0;
  ChromaSubsampling subsampling = ChromaSubsampling::k420;
  // Components in the file: 1 for gray, 3 for YCbCr/RGB, 4 for CMYK/YCCK.
  int components = 0;
  // The format Decode with JpegDecodeOptions::output = kNative produces for this file.
  PixelFormat native_format = PixelFormat::kRgb8;
};

struct JpegDecodeOptions {
  enum class Output {
    kNative,  // gray files to kGray8, everything else to kRgb8
    kGray8,   // convert to luma
    kRgb8,
  };
  Output output = Output::kNative;
  // When true (the default), any libjpeg warning (truncated data, a damaged scan, extraneous
  // bytes) fails the decode as kCorrupt: a dataset frame is either intact or an error. When
  // false, warnings are ignored and whatever libjpeg reconstructed is returned.
  bool strict = true;
  // Upper bound on width * height, checked from the header before any allocation, so a hostile
  // header cannot demand gigabytes.
  std::int64_t max_pixels = std::int64_t{1} << 26;
  // TJFLAG_FASTUPSAMPLE / TJFLAG_FASTDCT: faster, slightly less accurate.
  bool fast_upsample = false;
  bool fast_dct = false;
};

class JpegEncoder {
 public:
  // Creates the TurboJPEG compressor (kInternal with TurboJPEG's message if that fails).
  static Result<JpegEncoder> Create();

  JpegEncoder(JpegEncoder&&) noexcept;
  JpegEncoder& operator=(JpegEncoder&&) noexcept;
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;
  ~JpegEncoder();

  // Encodes `image` (kGray8 or kRgb8) into the encoder's own buffer and returns a view of the
  // bytes, valid until the next Encode on this object or its destruction. The buffer grows to
  // the worst-case size for the frame once and is reused afterwards.
  Result<std::span<const std::uint8_t>> Encode(ConstImageView image,
                                               const JpegEncodeOptions& options = {});
  // Same, then copies the bytes into *out (resized; its capacity is reused).
  Status EncodeTo(ConstImageView image, const JpegEncodeOptions& options,
                  std::vector<std::uint8_t>* out);

  // Bytes currently reserved for output (for tests of buffer reuse).
  std::size_t buffer_capacity() const;

 private:
  struct State;
  explicit JpegEncoder(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

class JpegDecoder {
 public:
  static Result<JpegDecoder> Create();

  JpegDecoder(JpegDecoder&&) noexcept;
  JpegDecoder& operator=(JpegDecoder&&) noexcept;
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;
  ~JpegDecoder();

  // Reads the header only: size, subsampling, components.
  Result<JpegHeader> ReadHeader(std::span<const std::uint8_t> jpeg);

  // Decodes into *out, which is Reset to the file's size and the requested format: a caller
  // decoding frame after frame of one size into one Image allocates nothing.
  Status Decode(std::span<const std::uint8_t> jpeg, Image* out,
                const JpegDecodeOptions& options = {});
  // Decodes into caller-owned pixels (kGray8 or kRgb8, exactly the file's size; the output
  // option is ignored and the view's format is used). kInvalidArgument on a size mismatch.
  // On a kCorrupt failure the pixels are partly overwritten.
  Status DecodeInto(std::span<const std::uint8_t> jpeg, ImageView out,
                    const JpegDecodeOptions& options = {});
  // Convenience: decodes into a new Image.
  Result<Image> Decode(std::span<const std::uint8_t> jpeg, const JpegDecodeOptions& options = {});

 private:
  struct State;
  explicit JpegDecoder(std::unique_ptr<State> state);
  Status DecodeKnown(std::span<const std::uint8_t> jpeg, const JpegHeader& header, ImageView out,
                     const JpegDecodeOptions& options);
  std::unique_ptr<State> state_;
};

// One-shot helpers that create a handle per call (for tools and tests, not for frame loops).
Result<std::vector<std::uint8_t>> EncodeJpeg(ConstImageView image,
                                             const JpegEncodeOptions& options = {});
Result<Image> DecodeJpeg(std::span<const std::uint8_t> jpeg, const JpegDecodeOptions& options = {});
Result<JpegHeader> ProbeJpeg(std::span<const std::uint8_t> jpeg);

}  // namespace soi::image
