#pragma once
// Device geometry as data: the eight frame points, the six independent passive cable
// lengths, the finger radius, the tension bounds and the frame box. Loaded from YAML and
// validated once (may allocate and throw); immutable afterwards.

#include <Eigen/Core>
#include <array>
#include <numbers>
#include <stdexcept>
#include <string>

#include "cdhd/common/errors.hpp"

namespace cdhd::device {

using Vec3 = Eigen::Vector3d;
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Vec8 = Eigen::Matrix<double, 8, 1>;
using Vec17 = Eigen::Matrix<double, 17, 1>;
using Vec18 = Eigen::Matrix<double, 18, 1>;
using Mat3 = Eigen::Matrix3d;

/// A configuration error: names the field and the reason.
// The stack's typed errors (cdhd/common/errors.hpp): ConfigError names the config field,
// DeviceError the device or backend object, BusError the CAN bus (and node).
using common::BusError;
using common::ConfigError;
using common::DeviceError;

/// Axis-aligned frame box (mm).
struct FrameBox {
  Vec3 min{-350.0, -350.0, -320.0};
  Vec3 max{350.0, 350.0, 320.0};
};

/// Independent passive lengths (mm): l10 = l9, l12 = l11, l15 = l14, l18 = l17.
struct PassiveLengths {
  double l9 = 0, l11 = 0, l13 = 0, l14 = 0, l16 = 0, l17 = 0;
};

/// Raw design data, as written in a config file.
struct GeometrySpec {
  std::string name = "unnamed";
  std::array<Vec3, 8> anchors{};  // Q1..Q8, frame points (mm)
  PassiveLengths passive{};
  double finger_radius = 70.0;  // m (mm)
  double t_min = 0.5;           // N
  double t_max = 50.0;          // N
  FrameBox frame{};
  double rho_min =
      20.0 * std::numbers::pi / 180.0;  // grasp range the platform must close over (rad)
  double rho_max = 35.0 * std::numbers::pi / 180.0;
  Vec3 centre{0.0, -40.0, -10.0};  // workspace centre (mm)
};

/// Validated geometry with derived constants. Construct through `Geometry::make` or
/// `load_geometry`.
class Geometry {
 public:
  /// Validates `spec` (throws ConfigError naming the field) and derives h and gz.
  static Geometry make(const GeometrySpec& spec);

  [[nodiscard]] const GeometrySpec& spec() const noexcept { return spec_; }
  [[nodiscard]] const Vec3& anchor(int j) const noexcept { return spec_.anchors[j]; }
  [[nodiscard]] double m() const noexcept { return spec_.finger_radius; }
  [[nodiscard]] double h() const noexcept { return h_; }    // handle half-length
  [[nodiscard]] double gz() const noexcept { return gz_; }  // axial offset of a finger from C2
  [[nodiscard]] double t_min() const noexcept { return spec_.t_min; }
  [[nodiscard]] double t_max() const noexcept { return spec_.t_max; }
  /// The 18 cable lengths of the passive cables 9..18 (index 0 = cable 9).
  [[nodiscard]] const std::array<double, 10>& passive_lengths() const noexcept { return passive_; }

 private:
  GeometrySpec spec_;
  double h_ = 0, gz_ = 0;
  std::array<double, 10> passive_{};
};

/// Loads and validates a YAML device config (throws ConfigError; the field is prefixed with
/// the path). Every key has a stated range (geometry_config_keys()); unknown, duplicate and
/// missing keys, non-finite numbers and an empty file are errors.
Geometry load_geometry(const std::string& path);
/// Parses and validates YAML text (throws ConfigError); `origin` names the source in errors.
Geometry parse_geometry(const std::string& yaml_text, const std::string& origin = "<string>");
/// The device config keys with type, range, unit and default (a Markdown table, docs/config.md).
std::string geometry_config_keys();
/// Writes a geometry as YAML text that `parse_geometry` reads back.
std::string geometry_to_yaml(const GeometrySpec& spec);

/// The spec in the paper's 14-parameter reading (docs/model.md §7), frame 700 x 700 x 640 mm.
GeometrySpec spec_from_parameters(const std::array<double, 14>& p, const std::string& name);

/// Path of a config shipped under deploy/configs (e.g. "default.yaml").
std::string shipped_config(const std::string& file_name);

}  // namespace cdhd::device
