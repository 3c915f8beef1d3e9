#include "soi/cart/camera/options.hpp"

#include <array>
#include <string_view>

#if SOI_CART_CAMERA_V4L2
#include "soi/cart/camera/v4l2_camera.hpp"
#endif
#if SOI_CART_CAMERA_LIBCAMERA
#include "soi/cart/camera/libcamera_camera.hpp"
#endif

namespace soi::cart::cameras {
namespace {

// The keys of a camera section: `type` and `model` (the daemon's: the backend and the calibrated
// intrinsics), the backend's own key (device or camera), then those of StreamOptions.
std::array<std::string_view, 12> SectionKeys(std::string_view own) {
  return {"type",          own,           "width", "height", "pixel_format",  "fps", "buffers",
          "auto_exposure", "exposure_us", "gain",  "model",  "model_sigma_px"};
}

// Reads the StreamOptions keys of a section into `o` (its values are the defaults).
void ReadStreamOptions(const config::Node& node, StreamOptions* o) {
  o->width = static_cast<int>(node.Integer("width", 16, 8192, o->width));
  o->height = static_cast<int>(node.Integer("height", 16, 8192, o->height));
  o->pixel_format = node.Enum<hal::PixelFormat>(
      "pixel_format", {{"mjpeg", hal::PixelFormat::kMjpeg}, {"yuyv", hal::PixelFormat::kYuyv}},
      o->pixel_format);
  o->fps = node.Number("fps", config::NumberSpec{"Hz", 0.0, 240.0, true, false}, o->fps);
  o->buffers = static_cast<int>(node.Integer("buffers", 2, 32, o->buffers));
  o->auto_exposure = node.Bool("auto_exposure", o->auto_exposure);
  o->exposure_us = node.Number(
      "exposure_us", config::NumberSpec{"microseconds", 0.0, 1e7, true, false}, o->exposure_us);
  o->gain = node.Number("gain", config::NumberSpec{"", 0.0, 1000.0, true, false}, o->gain);
}

}  // namespace

V4l2Options ParseV4l2Options(const config::Node& node) {
  V4l2Options o;
  if (!node.ExpectMap(SectionKeys("device"))) return o;
  o.device = node.String("device", o.device);
  if (o.device.empty()) node["device"].ErrorExpected("a device path such as /dev/video0");
  ReadStreamOptions(node, &o);
  return o;
}

LibcameraOptions ParseLibcameraOptions(const config::Node& node) {
  LibcameraOptions o;
  if (!node.ExpectMap(SectionKeys("camera"))) return o;
  o.camera_id = node.String("camera", o.camera_id);
  ReadStreamOptions(node, &o);
  return o;
}

bool V4l2Available() {
  return SOI_CART_CAMERA_V4L2 != 0;
}
bool LibcameraAvailable() {
  return SOI_CART_CAMERA_LIBCAMERA != 0;
}

Result<std::unique_ptr<hal::CameraSource>> MakeV4l2Camera(const V4l2Options& options,
                                                          Clock& clock) {
#if SOI_CART_CAMERA_V4L2
  return std::unique_ptr<hal::CameraSource>(std::make_unique<V4l2Camera>(options, clock));
#else
  (void)options;
  (void)clock;
  return Unsupported("camera type v4l2: this build has no V4L2 backend (SOI_WITH_V4L2=OFF)");
#endif
}

Result<std::unique_ptr<hal::CameraSource>> MakeLibcameraCamera(const LibcameraOptions& options,
                                                               Clock& clock) {
#if SOI_CART_CAMERA_LIBCAMERA
  return std::unique_ptr<hal::CameraSource>(std::make_unique<LibcameraCamera>(options, clock));
#else
  (void)options;
  (void)clock;
  return Unsupported(
      "camera type libcamera: this build has no libcamera backend (SOI_WITH_LIBCAMERA=OFF)");
#endif
}

}  // namespace soi::cart::cameras
