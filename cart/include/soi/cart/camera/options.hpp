// Options of the cart's real camera backends (V4L2 and libcamera), read from the daemon's YAML
// config section `camera: {type: v4l2 | libcamera, ...}` with common's located-error YAML API,
// and the factories that build the backends from them.
//
//   camera: {type: v4l2, device: /dev/video0, width: 1024, height: 1024, pixel_format: mjpeg,
//            fps: 15}
//
// Parse*Options record every problem on the node's Document (unknown keys with "did you mean",
// out-of-range numbers, unknown pixel formats) and return the defaults for fields in error; the
// caller checks Document::status(). Plain values: thread-compatible.
#pragma once

#include <memory>
#include <string>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/clock.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/hal/camera_source.hpp"

namespace soi::cart::cameras {

// What both backends take: the stream's size, format and rate, its buffers and the exposure.
struct StreamOptions {
  int width = 1024;
  int height = 1024;
  hal::PixelFormat pixel_format = hal::PixelFormat::kMjpeg;  // mjpeg | yuyv
  double fps = 15.0;
  int buffers = 4;  // 2 .. 32: mmap buffers (V4L2 REQBUFS), or frame buffers and requests
  bool auto_exposure = true;
  double exposure_us = 10000;  // used when auto_exposure is false
  // A factor: 1 is the device's default gain (V4L2, see v4l2_camera.hpp), or libcamera's
  // AnalogueGain.
  double gain = 1.0;
};

struct V4l2Options : StreamOptions {
  std::string device = "/dev/video0";
};

struct LibcameraOptions : StreamOptions {
  std::string camera_id;  // empty: the first camera libcamera lists
};

V4l2Options ParseV4l2Options(const config::Node& node);
LibcameraOptions ParseLibcameraOptions(const config::Node& node);

// Whether each backend was compiled in (SOI_WITH_V4L2, SOI_WITH_LIBCAMERA).
bool V4l2Available();
bool LibcameraAvailable();

// The backends, unconfigured. kUnsupported naming the CMake option when a backend was not
// built. `clock` stamps every frame and must outlive the camera.
Result<std::unique_ptr<hal::CameraSource>> MakeV4l2Camera(const V4l2Options& options, Clock& clock);
Result<std::unique_ptr<hal::CameraSource>> MakeLibcameraCamera(const LibcameraOptions& options,
                                                               Clock& clock);

}  // namespace soi::cart::cameras
