#include "mono_msckf/core/filter/pixel_noise.h"

#include <algorithm>
#include <cmath>

namespace mono_msckf {

const OptionList<PixelNoiseOptions>& pixelNoiseOptionList() {
  using O = PixelNoiseOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("adaptive", &O::adaptive, checks::any<bool>(), "",
          "after each start, raise the image noise above pixel_noise_std_px until the first features' mean NIS "
          "per row is 1, then hold it (never below pixel_noise_std_px); false: pixel_noise_std_px throughout")
        .add("max_px", &O::max_px, checks::positive<double>(), "px", "the noise is never raised beyond this")
        .add("window_features", &O::window_features, checks::atLeast(10), "count",
             "features measured after each start; then the noise is held (a later change is a fault to see)")
        .add("min_features", &O::min_features, checks::atLeast(1), "count",
             "features seen before the noise is first raised");
    l.rule("min_features <= window_features", [](const O& o) {
      return o.min_features <= o.window_features ? std::string() : "min_features must be <= window_features";
    });
    return l;
  }();
  return list;
}

std::string PixelNoiseOptions::validate() const { return pixelNoiseOptionList().errorText(*this); }

void PixelNoiseOptions::print(std::ostream& os) const {
  os << "pixel_noise:\n";
  pixelNoiseOptionList().print(os, *this);
}

PixelNoiseAdapter::PixelNoiseAdapter(const PixelNoiseOptions& options, double configured_sigma2, double focal_px)
    : options_(options), configured_sigma2_(configured_sigma2), focal_px_(focal_px), sigma2_(configured_sigma2) {
  samples_.reserve(capacity());
}

void PixelNoiseAdapter::addFeature(double gamma, int rows, double sigma2_used, double nis_cap) {
  if (rows < 1 || !std::isfinite(gamma) || gamma < 0.0 || !(sigma2_used > 0.0) || !std::isfinite(sigma2_used) ||
      !(nis_cap > 0.0) || !std::isfinite(nis_cap))
    return;
  if (samples_.size() >= capacity()) return;
  samples_.push_back(Sample{gamma * sigma2_used, static_cast<double>(rows), nis_cap});
}

double PixelNoiseAdapter::nisPerRowAt(double sigma2) const {
  double nis = 0.0, rows = 0.0;
  for (const Sample& s : samples_) {
    nis += std::min(s.gamma_sigma2 / sigma2, s.cap);
    rows += s.rows;
  }
  return rows > 0.0 ? nis / rows : 0.0;
}

void PixelNoiseAdapter::update() {
  if (!options_.adaptive || held_ || samples_.size() < static_cast<std::size_t>(options_.min_features)) return;
  // The last update over the full set of samples fixes the noise.
  held_ = samples_.size() >= capacity();
  const double hi_px = std::max(options_.max_px / focal_px_, std::sqrt(configured_sigma2_));
  double lo = configured_sigma2_, hi = hi_px * hi_px;
  if (nisPerRowAt(lo) <= kRaiseAboveNisPerRow) {
    sigma2_ = lo;
    return;
  }
  if (nisPerRowAt(hi) > 1.0) {
    sigma2_ = hi;
    return;
  }
  // The NIS falls as sigma grows: bisection in log sigma2, to ~0.1 % of sigma.
  for (int it = 0; it < 40 && hi / lo > 1.002; ++it) {
    const double mid = std::sqrt(lo * hi);
    (nisPerRowAt(mid) > 1.0 ? lo : hi) = mid;
  }
  sigma2_ = hi;
}

double PixelNoiseAdapter::sigmaPx() const { return std::sqrt(sigma2_) * focal_px_; }

void PixelNoiseAdapter::reset() {
  sigma2_ = configured_sigma2_;
  samples_.clear();
  held_ = false;
}

}  // namespace mono_msckf
