// PreviewEncoder: the operator's live view. Frames offered by the capture side are rate
// limited, unwrapped into a cylindrical panorama (camera::CylindricalPanorama) at a reduced
// size and JPEG-encoded on the encoder's own thread; each JPEG goes to a sink (the console's
// MJPEG stream, ConsoleServer::PublishPreview).
//
//   Offer (caller's thread)  --one-slot mailbox (newest wins)-->  preview thread
//                                                                  unwrap, TurboJPEG, sink
//
// Rate: a frame is taken when its stamp is at least 1/hz after the previous taken frame's due
// time (camera stamps, so the rate follows the camera's clock, simulated or not); others are
// counted as skipped_rate and cost the caller nothing but a comparison. A taken frame is copied
// into the mailbox (one memcpy, on the caller's thread: the pipeline calls from its analyzer
// thread, never from the capture thread); one still waiting there is replaced by it and counted
// as replaced. The caller never waits on the preview thread.
//
// The YAML form (the daemon's `preview:` section; every field optional):
//
//   preview:
//     enabled: true           # false: no preview encoder at all
//     hz: 5                   # (0, 60] frames per second at most
//     width: 1024             # panorama size, 8 .. 8192
//     height: 256             # 8 .. 4096
//     jpeg_quality: 70        # 1 .. 100
//     elevation_min_deg: -30  # both or neither; default: what the mirror sees, clipped to
//     elevation_max_deg: 60   #   [-30, 60] (camera/panorama.hpp)
//
// Thread-safety: every public member is thread-safe. The sink runs on the preview thread, one
// call at a time, and must not call Stop() or the destructor.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "soi/common/camera/camera_model.hpp"
#include "soi/common/config/yaml.hpp"
#include "soi/common/core/status.hpp"
#include "soi/common/image/image.hpp"

namespace soi::cart::capture {

struct PreviewOptions {
  bool enabled = true;
  double hz = 5.0;
  int width = 1024;
  int height = 256;
  int jpeg_quality = 70;
  std::optional<double> elevation_min_deg;
  std::optional<double> elevation_max_deg;

  // Ok, or InvalidArgument naming the field and its accepted range.
  Status Validate() const;
};

// Reads the map `node` (ExpectMap; every field optional; an absent or null node gives the
// defaults). The errors land in the node's Document, naming the field and its line: check its
// status() afterwards.
PreviewOptions ParsePreviewOptions(const config::Node& node);

using PreviewSink = std::function<void(std::shared_ptr<const std::string> jpeg)>;

struct PreviewCounters {
  std::uint64_t offered = 0;       // Offer calls
  std::uint64_t skipped_rate = 0;  // not due yet (rate limit)
  std::uint64_t replaced = 0;      // taken, then replaced in the mailbox by a newer frame
  std::uint64_t encoded = 0;       // JPEGs made (and handed to the sink, if one is set)
  std::uint64_t errors = 0;        // frames of the wrong size or format, failed encodes
  std::uint64_t bytes = 0;         // JPEG bytes made
  double encode_ms_last = 0;       // unwrap + encode of the last frame
  double encode_ms_p50 = 0;        // over the last 256 frames
  double encode_ms_p99 = 0;
  std::int64_t cpu_ns = 0;  // the preview thread's CPU time

  std::uint64_t skipped() const { return skipped_rate + replaced; }
};

class PreviewEncoder {
 public:
  // Builds the panorama table for `camera` (whose image size the offered frames must have) and
  // starts the thread. InvalidArgument on invalid options (or enabled false) naming the field.
  static Result<std::unique_ptr<PreviewEncoder>> Create(const camera::CameraModel& camera,
                                                        const PreviewOptions& options,
                                                        PreviewSink sink = {});
  ~PreviewEncoder();  // Stop()s
  PreviewEncoder(const PreviewEncoder&) = delete;
  PreviewEncoder& operator=(const PreviewEncoder&) = delete;

  // Offers a kGray8 or kRgb8 frame stamped `stamp_ns`; returns whether it was taken (due).
  // The pixels are read only during the call. Never blocks on the preview thread.
  bool Offer(image::ConstImageView frame, std::int64_t stamp_ns);

  // Replaces the sink (an empty one drops the JPEGs; they still count and stay in latest()).
  // Takes effect from the next frame; a call in progress finishes on the old sink.
  void SetSink(PreviewSink sink);

  // The newest JPEG made, or null before the first.
  std::shared_ptr<const std::string> latest() const;
  PreviewCounters counters() const;
  const PreviewOptions& options() const;
  int width() const;  // the panorama's size
  int height() const;
  double elevation_min_deg() const;
  double elevation_max_deg() const;

  // Blocks until the mailbox is empty and no frame is being encoded (tests, benchmarks).
  void WaitIdle();
  // Ends the thread; a frame waiting in the mailbox is dropped (counted as replaced).
  // Idempotent; Offer after Stop returns false.
  void Stop();

  struct Impl;

 private:
  explicit PreviewEncoder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace soi::cart::capture
