// Display-rate decimation of the monitor (pure: no DDS, no clock).
#include "cdhd/remote/monitor_decimator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cdhd::remote {

void Extremes::add(double value) noexcept {
  if (!std::isfinite(value)) {
    ++rejected;
    return;
  }
  if (count == 0) {
    min = max = value;
  } else {
    min = std::min(min, value);
    max = std::max(max, value);
  }
  last = value;
  ++count;
}

Extremes Extremes::merge(const Extremes& a, const Extremes& b) noexcept {
  if (a.count == 0) {
    Extremes r = b;
    r.rejected += a.rejected;
    return r;
  }
  Extremes r = a;
  r.rejected += b.rejected;
  if (b.count == 0) return r;
  r.min = std::min(a.min, b.min);
  r.max = std::max(a.max, b.max);
  r.last = b.last;
  r.count = a.count + b.count;
  return r;
}

// The std::invalid_argument (a logic_error) throws below reject sizes that are the monitor's own
// constants (monitor_state.hpp), never a user's or a peer's input.
Decimator::Decimator(std::size_t channels) : window_(channels) {
  if (channels == 0) throw std::invalid_argument("Decimator: at least one channel");
}

void Decimator::add(std::size_t channel, double value) noexcept {
  if (channel >= window_.size()) {
    ++out_of_range_;
    return;
  }
  window_[channel].add(value);
}

void Decimator::add(std::span<const double> values) noexcept {
  const std::size_t n = std::min(values.size(), window_.size());
  for (std::size_t i = 0; i < n; ++i) window_[i].add(values[i]);
  out_of_range_ += values.size() - n;
}

void Decimator::take(std::vector<Extremes>& out) {
  out.assign(window_.begin(), window_.end());
  std::fill(window_.begin(), window_.end(), Extremes{});
  ++windows_;
}

std::vector<Extremes> Decimator::take() {
  std::vector<Extremes> out;
  take(out);
  return out;
}

WindowPercentiles::WindowPercentiles(std::int64_t window_ns, std::size_t max_samples)
    : window_ns_(window_ns), max_samples_(max_samples) {
  if (window_ns <= 0) throw std::invalid_argument("WindowPercentiles: window must be > 0");
  if (max_samples == 0) throw std::invalid_argument("WindowPercentiles: max_samples must be > 0");
}

void WindowPercentiles::add(std::int64_t t_ns, double value) {
  if (!std::isfinite(value)) return;
  samples_.emplace_back(t_ns, value);
  while (samples_.size() > max_samples_) samples_.pop_front();
  expire(t_ns);
}

void WindowPercentiles::expire(std::int64_t now_ns) {
  while (!samples_.empty() && samples_.front().first <= now_ns - window_ns_) samples_.pop_front();
}

double WindowPercentiles::percentile(std::int64_t now_ns, double q) {
  const double qs[] = {q};
  return percentiles(now_ns, qs)[0];
}

std::vector<double> WindowPercentiles::percentiles(std::int64_t now_ns,
                                                   std::span<const double> qs) {
  expire(now_ns);
  std::vector<double> out(qs.size(), std::numeric_limits<double>::quiet_NaN());
  if (samples_.empty()) return out;
  sorted_.clear();
  for (const auto& s : samples_) sorted_.push_back(s.second);
  std::sort(sorted_.begin(), sorted_.end());
  const double n = static_cast<double>(sorted_.size());
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const double q = std::clamp(qs[i], 0.0, 1.0);
    const double rank = std::ceil(q * n);  // 1-based nearest rank
    const std::size_t index = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
    out[i] = sorted_[std::min(index, sorted_.size() - 1)];
  }
  return out;
}

}  // namespace cdhd::remote
