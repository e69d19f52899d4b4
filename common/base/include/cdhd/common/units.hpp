#pragma once
// The one unit convention: SI at every boundary (the wire and its JSON, the nodes' configs
// and command lines: m, rad, N, N*m, s), while the device model (device/) computes in mm, rad,
// N and N*mm (its geometry is drawn in mm, docs/model.md). Every conversion between the two
// goes through this header, at the edge of the model: a force command entering the master's
// loop, the pose and the status leaving it, the monitor drawing the model's points. Inside
// the loop nothing is converted back and forth. Real-time safe, constexpr.

#include <Eigen/Core>

namespace cdhd::common::units {

inline constexpr double kMmPerM = 1000.0;

/// m -> mm (a length or a speed: m/s -> mm/s).
constexpr double m_to_mm(double m) noexcept {
  return m * kMmPerM;
}
/// mm -> m (mm/s -> m/s).
constexpr double mm_to_m(double mm) noexcept {
  return mm / kMmPerM;
}
/// N*m -> N*mm (a moment).
constexpr double nm_to_nmm(double nm) noexcept {
  return nm * kMmPerM;
}
/// N*mm -> N*m.
constexpr double nmm_to_nm(double nmm) noexcept {
  return nmm / kMmPerM;
}
/// mm^3 -> m^3 (a volume).
constexpr double mm3_to_m3(double mm3) noexcept {
  return mm3 / (kMmPerM * kMmPerM * kMmPerM);
}
/// A point or vector of the model (mm) in m.
inline Eigen::Vector3d mm_to_m(const Eigen::Vector3d& mm) noexcept {
  return mm / kMmPerM;
}

}  // namespace cdhd::common::units
