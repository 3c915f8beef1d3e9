#include "soi/common/image/image.hpp"

#include <cstring>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>

namespace soi::image {

const char* PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kGray8: return "gray8";
    case PixelFormat::kRgb8: return "rgb8";
    case PixelFormat::kGray32F: return "gray32f";
    case PixelFormat::kRgb32F: return "rgb32f";
  }
  return "unknown";
}

int Channels(PixelFormat format) {
  return format == PixelFormat::kRgb8 || format == PixelFormat::kRgb32F ? 3 : 1;
}

int BytesPerPixel(PixelFormat format) {
  const int channel_bytes =
      format == PixelFormat::kGray32F || format == PixelFormat::kRgb32F ? 4 : 1;
  return channel_bytes * Channels(format);
}

int CvType(PixelFormat format) {
  switch (format) {
    case PixelFormat::kGray8: return CV_8UC1;
    case PixelFormat::kRgb8: return CV_8UC3;
    case PixelFormat::kGray32F: return CV_32FC1;
    case PixelFormat::kRgb32F: return CV_32FC3;
  }
  return CV_8UC1;
}

Result<PixelFormat> FormatOfCvType(int cv_type) {
  switch (cv_type) {
    case CV_8UC1: return PixelFormat::kGray8;
    case CV_8UC3: return PixelFormat::kRgb8;
    case CV_32FC1: return PixelFormat::kGray32F;
    case CV_32FC3: return PixelFormat::kRgb32F;
    default: break;
  }
  return Unsupported("cv::Mat type " + cv::typeToString(cv_type) +
                     " is not an image type (expected CV_8UC1, CV_8UC3, CV_32FC1 or CV_32FC3)");
}

Status ConstImageView::Validate(const char* what) const {
  if (data == nullptr) return InvalidArgument(std::string(what) + ": image has no pixels");
  if (width <= 0 || height <= 0) {
    return InvalidArgument(std::string(what) + ": image size " + std::to_string(width) + "x" +
                           std::to_string(height) + " (expected both > 0)");
  }
  const std::size_t row_bytes = static_cast<std::size_t>(width) * BytesPerPixel(format);
  if (stride < row_bytes) {
    return InvalidArgument(std::string(what) + ": stride " + std::to_string(stride) +
                           " bytes is shorter than a row of " + std::to_string(row_bytes) +
                           " bytes");
  }
  return Status::Ok();
}

cv::Mat ConstImageView::AsMat() const {
  if (empty()) return {};
  // cv::Mat has no read-only header; the const_cast is confined here and documented.
  return cv::Mat(height, width, CvType(format), const_cast<std::uint8_t*>(data), stride);
}

cv::Mat ImageView::AsMat() const {
  if (empty()) return {};
  return cv::Mat(height, width, CvType(format), data, stride);
}

namespace {
Status CheckMatShape(const cv::Mat& mat) {
  if (mat.dims != 2) {
    return InvalidArgument("cv::Mat has " + std::to_string(mat.dims) + " dimensions (expected 2)");
  }
  return Status::Ok();
}
}  // namespace

Result<ConstImageView> ViewOfMat(const cv::Mat& mat) {
  SOI_RETURN_IF_ERROR(CheckMatShape(mat));
  SOI_ASSIGN_OR_RETURN(const PixelFormat format, FormatOfCvType(mat.type()));
  return ConstImageView{mat.data, mat.cols, mat.rows, mat.step[0], format};
}

Result<ImageView> MutableViewOfMat(cv::Mat& mat) {
  SOI_RETURN_IF_ERROR(CheckMatShape(mat));
  SOI_ASSIGN_OR_RETURN(const PixelFormat format, FormatOfCvType(mat.type()));
  return ImageView{mat.data, mat.cols, mat.rows, mat.step[0], format};
}

Image::Image(int width, int height, PixelFormat format) : format_(format) {
  if (width < 0 || height < 0) {
    throw std::invalid_argument("soi::image::Image: negative size " + std::to_string(width) + "x" +
                                std::to_string(height));
  }
  if (width > 0 && height > 0) mat_ = cv::Mat::zeros(height, width, CvType(format));
}

Image::Image(const Image& other) : mat_(other.mat_.clone()), format_(other.format_) {}

Image& Image::operator=(const Image& other) {
  if (this == &other) return *this;
  // copyTo reuses the destination buffer when shape and type already match.
  format_ = other.format_;
  if (other.mat_.empty()) {
    mat_.release();
  } else {
    other.mat_.copyTo(mat_);
  }
  return *this;
}

Image::Image(Image&& other) noexcept : mat_(std::move(other.mat_)), format_(other.format_) {
  other.mat_ = cv::Mat();
  other.format_ = PixelFormat::kGray8;
}

Image& Image::operator=(Image&& other) noexcept {
  if (this == &other) return *this;
  mat_ = std::move(other.mat_);
  format_ = other.format_;
  other.mat_ = cv::Mat();
  other.format_ = PixelFormat::kGray8;
  return *this;
}

Result<Image> Image::FromMat(const cv::Mat& mat) {
  SOI_ASSIGN_OR_RETURN(const ConstImageView view, ViewOfMat(mat));
  return FromView(view);
}

Result<Image> Image::FromView(ConstImageView view) {
  if (view.empty()) return Image();
  SOI_RETURN_IF_ERROR(view.Validate("Image::FromView"));
  Image out;
  out.format_ = view.format;
  view.AsMat().copyTo(out.mat_);
  return out;
}

Result<Image> Image::Adopt(cv::Mat&& mat) {
  SOI_RETURN_IF_ERROR(CheckMatShape(mat));
  SOI_ASSIGN_OR_RETURN(const PixelFormat format, FormatOfCvType(mat.type()));
  if (!mat.empty() && mat.u == nullptr) {
    return InvalidArgument(
        "Image::Adopt: the cv::Mat does not own its data (a header on foreign memory); copy it "
        "with Image::FromMat instead");
  }
  Image out;
  out.format_ = format;
  out.mat_ = std::move(mat);
  mat = cv::Mat();
  return out;
}

Status Image::Reset(int width, int height, PixelFormat format) {
  if (width < 0 || height < 0) {
    return InvalidArgument("Image::Reset: negative size " + std::to_string(width) + "x" +
                           std::to_string(height));
  }
  format_ = format;
  if (width == 0 || height == 0) {
    mat_.release();
    return Status::Ok();
  }
  // create() is a no-op when shape and type match; a sub-matrix or a buffer another header
  // shares is then written in place, as documented.
  mat_.create(height, width, CvType(format));
  return Status::Ok();
}

void Image::Fill(double value) {
  if (!mat_.empty()) mat_.setTo(cv::Scalar::all(value));
}

bool SameContent(ConstImageView a, ConstImageView b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  if (a.width != b.width || a.height != b.height || a.format != b.format) return false;
  const std::size_t row_bytes = static_cast<std::size_t>(a.width) * BytesPerPixel(a.format);
  const bool is_float = a.format == PixelFormat::kGray32F || a.format == PixelFormat::kRgb32F;
  for (int y = 0; y < a.height; ++y) {
    if (!is_float) {
      if (std::memcmp(a.row(y), b.row(y), row_bytes) != 0) return false;
      continue;
    }
    const float* pa = a.row_as<float>(y);
    const float* pb = b.row_as<float>(y);
    for (std::size_t i = 0; i < row_bytes / sizeof(float); ++i) {
      if (!(pa[i] == pb[i])) return false;
    }
  }
  return true;
}

}  // namespace soi::image
