// The image noise in use: estimator/pixel_noise_std_px, raised after each start of the filter when
// the first features' residuals show that the tracks as a whole are worse than that, then held (an
// adaptive R that only ever distrusts more, and only while the filter starts).
//
// Why: pixel_noise_std_px says how far an image coordinate of a track is from the true projection,
// and that depends on the camera, texture, blur and the front-end, none of which the config knows.
// The default (0.5 px) suits sharp, textured images tracked with the anchor refinement. A camera
// whose tracks are worse would make a filter that trusts 0.5 px over-confident: its updates
// overfit, its gate refuses good features and the divergence monitor resets it (feature-level
// simulation, 1 px noise, configured 0.3 px: position NEES 23, RMS 3x). This raises the noise for
// such a camera from its own first features.
//
// Rule (NIS matching): the noise in use is the smallest sigma >= pixel_noise_std_px at which the
// gate-tested systems (MSCKF features and SLAM-feature observations) seen since the start have a
// mean NIS r' S^-1 r of at most 1 per row, each counted at most at its gate threshold. The cap makes
// it follow the bulk of the tracks: a noise too small for all of them puts every feature at the cap
// (1.4 per row for a 35-row feature) and is raised; a few wrong matches or a tail of bad tracks
// (renders: the median track good to 0.03 px, the 99th percentile 0.5 px; 2 % wrong observations
// put one in a third of the 20-frame tracks) are left to the gate. gamma scales as 1 / sigma^2
// where the noise dominates S = H P H' + sigma^2 I (less where the state's uncertainty does); each
// sample keeps the sigma^2 its S was formed with, the NIS at another sigma is taken as
// gamma sigma_used^2 / sigma^2, and the matching sigma is found by bisection. Where H P H' matters
// this predicts too little change; later samples, formed at the new sigma, finish the correction.
//
// Only a clear excess moves it: the noise stays at the config while the mean NIS there is at most
// kRaiseAboveNisPerRow. Right at the truth the mean NIS scatters a few percent around 1, and
// following that scatter changed nothing but the chaos of weakly observable runs (the slow-motion
// run of test_health_monitor: a 2 % raise took its peak position-std growth from 0.025 to 0.096 m/s,
// against a 0.1 m/s threshold).
//
// Held after window_features: an adaptation that kept going would absorb a fault. A camera knocked
// on its mount or a gyro scale error raises the NIS too, and the noise then rose with it until the
// monitor no longer saw the fault (test_health_monitor: the gyroscope scale and the 5 deg camera
// turn were not detected). The camera's noise is a property of the camera; a fault is a change.
//
// It never goes below the configured value: on the renders, residuals that look better than the
// config ask for far less noise than the filter can stand (the median track error is ~0.03 px; a
// fixed 0.15 px was better than 0.3 px on most runs and lost track on others).
// Units: sigma2 in normalized image coordinates squared, as filter/update.h's UpdateOptions;
// *_px through the focal length the caller gives.
#pragma once

#include <algorithm>
#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

#include "mono_msckf/core/config/option_list.h"

namespace mono_msckf {

// The mean NIS per row at the configured noise above which the noise is raised (to a mean of 1).
constexpr double kRaiseAboveNisPerRow = 1.2;

struct PixelNoiseOptions {
  bool adaptive = true;              // false: pixel_noise_std_px throughout
  double max_px = 1.5;               // the noise is never raised beyond this (the monitor still sees
                                     //   a divergence that needs more)
  int window_features = 400;         // features measured after each start (~1-2 s), then held
  int min_features = 50;             // features seen before the noise is first raised

  std::string validate() const;      // every bad value, one per line; empty when valid
  void print(std::ostream& os) const;
};
// Keys under estimator/pixel_noise_ (config/option_list.h).
const OptionList<PixelNoiseOptions>& pixelNoiseOptionList();

class PixelNoiseAdapter {
 public:
  // configured_sigma2: pixel_noise_std_px in normalized units squared (the floor); focal_px converts max_px.
  PixelNoiseAdapter(const PixelNoiseOptions& options, double configured_sigma2, double focal_px);

  // One feature: its NIS gamma = r' S^-1 r over `rows` rows, S formed with sigma2_used, and the most
  // it may count (nis_cap, at any sigma). Ignored when not finite or rows < 1, and once
  // window_features have been taken (the noise is held).
  void addFeature(double gamma, int rows, double sigma2_used, double nis_cap);
  // Recomputes the noise from the samples (once per frame; nothing once held).
  void update();

  double sigma2() const { return sigma2_; }          // the noise to use now
  double sigmaPx() const;                            // the same, in pixels
  std::size_t samples() const { return samples_.size(); }  // features taken since reset()
  bool held() const { return held_; }                // measured: the noise stays as it is
  // Mean NIS per row of the samples at sigma2 (capped per feature): what update() matches to 1.
  double nisPerRowAt(double sigma2) const;
  void reset();                                      // back to the configured value, no samples

 private:
  struct Sample {
    double gamma_sigma2;  // gamma x the sigma2 it was computed with
    double rows;
    double cap;
  };
  PixelNoiseOptions options_;
  double configured_sigma2_;
  double focal_px_;
  double sigma2_;
  std::size_t capacity() const { return static_cast<std::size_t>(std::max(1, options_.window_features)); }
  std::vector<Sample> samples_;  // since reset(), at most capacity()
  bool held_ = false;
};

}  // namespace mono_msckf
