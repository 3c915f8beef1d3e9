// Time offsets of unsynchronised cameras from their audio tracks (spacetime-tetrahedra, Section
// 4.3): a clap recorded by every camera's microphone at 48 kHz places each camera's clock against
// the reference camera's to a small fraction of a 25 Hz frame. Eq. 4.1: t_g = t_c + dt_c, with
// the reference camera's dt = 0.
//
// Method: each track high-passed (the mains hum and rumble out), the clap found in the reference
// track as its loudest 5 ms, that stretch cross-correlated (normalised) with every other track,
// the peak refined to a fraction of a sample by a parabola through its three samples. The
// uncertainty is the Cramer-Rao bound of a delay estimate, 1 / (2 pi B sqrt(SNR)), from the
// clap's measured rms bandwidth B and the two tracks' measured signal-to-noise ratio, combined
// with the travel-time correction's own uncertainty (rig.json position_sigma_m). The sound
// reaches cameras at different times (343 m/s: 3 ms a metre); with the clap's position known
// (rig.json sound_source) that travel time is taken out, otherwise the result is flagged with
// the largest error the rig's geometry allows.
//
// Not implemented: the trajectory-correspondence method ([MSMP08]) for cameras without audio.
#pragma once

#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/media/video_file.hpp"
#include "soi/host/spacetime/rig.hpp"

namespace soi::spacetime {

struct SyncOptions {
  double highpass_hz = 300;
  double speed_of_sound = 343;  // m/s
  // A second correlation peak within this fraction of the first makes the match ambiguous.
  double ambiguity_limit = 0.8;
};

struct TimeOffset {
  std::string camera;
  double offset_s = 0;  // dt_c - dt_reference: add to the camera's own time for the global one
  double sigma_s = 0;   // 1 sigma: the Cramer-Rao bound and the travel time's uncertainty
  double travel_correction_s = 0;  // the sound's travel-time difference taken out
  double peak_ncc = 0;             // normalised correlation at the peak
  double second_peak_ratio = 0;    // highest other peak (beyond 3 ms) over the peak
  bool ambiguous = false;
};

struct SyncResult {
  std::vector<TimeOffset> offsets;  // one per rig camera, the reference first (0)
  bool travel_time_corrected = false;
  // Without the clap's position: the largest travel-time error the camera positions allow.
  double travel_time_bound_s = 0;
  double clap_reference_s = 0;  // where the clap is in the reference track (its own time)
  std::string ToString() const;
};

// `tracks[i]` belongs to rig.cameras[i]; all at one rate. Errors name the camera whose track is
// too short, silent or holds no clap.
Result<SyncResult> EstimateTimeOffsets(const std::vector<media::AudioTrack>& tracks, const Rig& rig,
                                       const SyncOptions& options = {});

}  // namespace soi::spacetime
