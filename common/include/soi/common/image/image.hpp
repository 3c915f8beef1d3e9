// Image: an owning 2-D pixel buffer (8-bit gray, 8-bit RGB, float gray, float RGB) that is a
// cv::Mat underneath, so OpenCV algorithms run on it without copies; ImageView and
// ConstImageView: non-owning views of someone else's pixels (a camera buffer, a cv::Mat, a
// sub-rectangle) that the codecs and metrics accept.
//
// Value semantics: copying an Image copies its pixels (deep copy); moving it moves the buffer.
// Clone() is the explicit spelling of a copy. The exceptions are the cv::Mat headers that
// AsMat() returns and the buffer adopted by Adopt(): they share the pixels with the Image (that
// is what "zero-copy" means), so writes through one are seen through the other.
//
// Channel order is R, G, B (what JPEG and PNG store), not OpenCV's default B, G, R: convert with
// cv::cvtColor(..., cv::COLOR_RGB2BGR) before cv::imshow or cv::imwrite.
//
// Thread-safety: an Image is a plain value; concurrent reads are safe, a write needs exclusive
// access. Views do not synchronise anything.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core/mat.hpp>

#include "soi/common/core/status.hpp"

namespace soi::image {

enum class PixelFormat {
  kGray8,    // 1 x uint8
  kRgb8,     // 3 x uint8, R G B
  kGray32F,  // 1 x float (residuals, intermediate results)
  kRgb32F,   // 3 x float
};

const char* PixelFormatName(PixelFormat format);
int Channels(PixelFormat format);
// Bytes per pixel (all channels).
int BytesPerPixel(PixelFormat format);
// The OpenCV type (CV_8UC1, CV_8UC3, CV_32FC1, CV_32FC3).
int CvType(PixelFormat format);
// The PixelFormat of an OpenCV type, or kUnsupported naming the type.
Result<PixelFormat> FormatOfCvType(int cv_type);

// A non-owning, read-only view of pixels: rows `stride` bytes apart. Trivially copyable.
struct ConstImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::size_t stride = 0;  // bytes from one row to the next, >= width * BytesPerPixel(format)
  PixelFormat format = PixelFormat::kGray8;

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  const std::uint8_t* row(int y) const { return data + static_cast<std::size_t>(y) * stride; }
  template <typename T>
  const T* row_as(int y) const {
    return reinterpret_cast<const T*>(row(y));
  }
  // Ok if the view is non-empty and its stride holds a row; otherwise InvalidArgument naming
  // `what` and the offending field.
  Status Validate(const char* what) const;
  // A cv::Mat header on these pixels (no copy). The Mat is writable in type only: do not write.
  cv::Mat AsMat() const;
};

// A non-owning, writable view of pixels.
struct ImageView {
  std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::size_t stride = 0;
  PixelFormat format = PixelFormat::kGray8;

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  std::uint8_t* row(int y) const { return data + static_cast<std::size_t>(y) * stride; }
  template <typename T>
  T* row_as(int y) const {
    return reinterpret_cast<T*>(row(y));
  }
  Status Validate(const char* what) const {
    const ConstImageView view = *this;
    return view.Validate(what);
  }
  cv::Mat AsMat() const;
  operator ConstImageView() const {  // NOLINT(google-explicit-constructor)
    return {data, width, height, stride, format};
  }
};

// A view of an OpenCV matrix (2-D, one of the four supported types), or kUnsupported.
Result<ConstImageView> ViewOfMat(const cv::Mat& mat);
Result<ImageView> MutableViewOfMat(cv::Mat& mat);

class Image {
 public:
  // An empty image (width = height = 0, format kGray8).
  Image() = default;
  // A width x height image with every byte zero. Throws std::invalid_argument on negative sizes.
  Image(int width, int height, PixelFormat format);

  Image(const Image& other);             // deep copy
  Image& operator=(const Image& other);  // deep copy, reusing this buffer when the shape matches
  Image(Image&& other) noexcept;
  Image& operator=(Image&& other) noexcept;
  ~Image() = default;

  Image Clone() const { return Image(*this); }

  // Copies the pixels of `mat` (2-D, CV_8UC1, CV_8UC3, CV_32FC1 or CV_32FC3; channel order is
  // taken as is, so a BGR Mat gives a BGR image) or of a view.
  static Result<Image> FromMat(const cv::Mat& mat);
  static Result<Image> FromView(ConstImageView view);
  // Takes over the buffer of `mat` without copying. Allowed when `mat` is 2-D, of a supported
  // type, and owns its data (allocated by OpenCV, not a header on foreign memory: such a Mat is
  // copied by FromMat instead). Sub-matrices are allowed (the stride is kept). Any other
  // cv::Mat header on the same buffer keeps aliasing the image's pixels.
  static Result<Image> Adopt(cv::Mat&& mat);

  // Makes this a width x height image of `format`. Keeps the current buffer (and its contents
  // are then unspecified) when shape and format already match, which is what a decoder writing
  // frame after frame into one Image relies on; otherwise allocates. Fails on negative sizes.
  Status Reset(int width, int height, PixelFormat format);

  bool empty() const { return mat_.empty(); }
  int width() const { return mat_.cols; }
  int height() const { return mat_.rows; }
  PixelFormat format() const { return format_; }
  int channels() const { return Channels(format_); }
  std::size_t stride() const { return mat_.step[0]; }

  std::uint8_t* data() { return mat_.data; }
  const std::uint8_t* data() const { return mat_.data; }
  std::uint8_t* row(int y) { return mat_.ptr<std::uint8_t>(y); }
  const std::uint8_t* row(int y) const { return mat_.ptr<std::uint8_t>(y); }
  template <typename T>
  T* row_as(int y) {
    return mat_.ptr<T>(y);
  }
  template <typename T>
  const T* row_as(int y) const {
    return mat_.ptr<T>(y);
  }

  // Zero-copy cv::Mat headers on the pixels (they share the buffer, see the file comment).
  cv::Mat AsMat() { return mat_; }
  const cv::Mat AsMat() const { return mat_; }  // do not write through it

  ImageView view() { return {mat_.data, width(), height(), stride(), format_}; }
  ConstImageView view() const { return {mat_.data, width(), height(), stride(), format_}; }
  operator ConstImageView() const { return view(); }  // NOLINT(google-explicit-constructor)

  // Sets every channel of every pixel to `value` (cast to the channel type).
  void Fill(double value);

 private:
  cv::Mat mat_;
  PixelFormat format_ = PixelFormat::kGray8;
};

// True when both have the same shape, format and pixel values (strides may differ; float
// pixels compare bitwise-equal as values, so NaN != NaN).
bool SameContent(ConstImageView a, ConstImageView b);

}  // namespace soi::image
