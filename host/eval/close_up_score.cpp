#include "soi/host/eval/close_up_score.hpp"

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include "soi/common/image/metrics.hpp"

namespace soi::eval {

Result<CloseUpScore> ScoreCloseUp(const image::Image& ar, const std::vector<float>& alpha,
                                  const image::Image& truth_ar,
                                  const std::vector<std::uint8_t>& truth_mask) {
  const int w = ar.width(), h = ar.height();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (truth_ar.width() != w || truth_ar.height() != h || alpha.size() != n ||
      truth_mask.size() != n)
    return InvalidArgument(
        fmt::format("score: AR image {}x{}, truth {}x{}, alpha {}, mask {} values", w, h,
                    truth_ar.width(), truth_ar.height(), alpha.size(), truth_mask.size()));
  cv::Mat mask(h, w, CV_8UC1, const_cast<std::uint8_t*>(truth_mask.data()));
  cv::Mat bin = mask > 0, region, inner, edge;
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {17, 17});
  cv::dilate(bin, region, k);
  cv::erode(bin, inner, k);
  cv::erode(bin, edge, cv::Mat::ones(3, 3, CV_8UC1));
  edge = bin - edge;
  CloseUpScore s;
  s.silhouette_px = cv::countNonZero(edge);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!region.at<std::uint8_t>(y, x) || inner.at<std::uint8_t>(y, x)) continue;
      const bool fg = alpha[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                            static_cast<std::size_t>(x)] >= 0.5f;
      s.boundary_errors += fg != (bin.at<std::uint8_t>(y, x) != 0);
    }
  }
  if (cv::countNonZero(region) == 0) return InvalidArgument("score: the object is not in the view");
  auto as_image = [&](const cv::Mat& m) {
    image::Image img(w, h, image::PixelFormat::kGray8);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) img.view().row(y)[x] = m.at<std::uint8_t>(y, x);
    return img;
  };
  const image::Image rmask = as_image(region);
  image::PsnrOptions po;
  po.mask = rmask.view();
  SOI_ASSIGN_OR_RETURN(image::PsnrResult p, image::ComputePsnr(ar.view(), truth_ar.view(), po));
  s.psnr_db = p.psnr;
  // SSIM counts a window only when it lies wholly in the mask: the region widened by the window.
  cv::Mat wide;
  cv::dilate(region, wide, cv::getStructuringElement(cv::MORPH_ELLIPSE, {11, 11}));
  const image::Image smask = as_image(wide);
  image::SsimOptions so;
  so.mask = smask.view();
  SOI_ASSIGN_OR_RETURN(image::SsimResult ss, image::ComputeSsim(ar.view(), truth_ar.view(), so));
  s.ssim = ss.ssim;
  return s;
}

}  // namespace soi::eval
