#pragma once
// The stack's typed errors and the one family of value checks (docs/config.md, "Errors and exit
// codes"). Every error names what it is about: ConfigError the config field or option
// ("loop.rate_hz", "sources[1].gain", "--duration"), DeviceError the device or backend object
// ("can:can0", "sim.joint[3]"), BusError the CAN bus and, where one is involved, the node id,
// DdsError the topic or DDS entity. All derive from cdhd::common::Error and so from
// std::runtime_error: code that catches those keeps working. The start-up layer (common/app.hpp)
// maps a ConfigError to exit 2 and every other error to exit 1.
//
// A precondition broken by the stack's own code (not by input, a peer, a device or a bus) may
// stay a std::logic_error, with a comment saying why.
//
// The checks take the field first, the value second: require_positive("loop.rate_hz", v).
// Each throws ConfigError naming the field, and each rejects NaN and +-inf. Configure time
// only (they build strings); never call them in the 1 kHz loop.

#include <optional>
#include <stdexcept>
#include <string>

namespace cdhd::common {

/// Base of the family: "<subject>: <reason>" (or just the reason when there is no subject).
class Error : public std::runtime_error {
 public:
  Error(const std::string& subject, const std::string& reason)
      : std::runtime_error(subject.empty() ? reason : subject + ": " + reason),
        subject_(subject),
        reason_(reason) {}
  /// The field, object, bus or entity the error is about.
  [[nodiscard]] const std::string& subject() const { return subject_; }
  [[nodiscard]] const std::string& reason() const { return reason_; }

 private:
  std::string subject_;
  std::string reason_;
};

/// A config value or command-line option that is missing, malformed or out of range
/// (exit 2). "<field>: <reason>".
class ConfigError : public Error {
 public:
  ConfigError(const std::string& field, const std::string& reason) : Error(field, reason) {}
  [[nodiscard]] const std::string& field() const { return subject(); }
};

/// A device or backend that faulted, refused or cannot be reached (exit 1). "<object>: <reason>"
/// with the object as the user knows it (the device URI, "sim", "joint[3]", ...).
class DeviceError : public Error {
 public:
  DeviceError(const std::string& object, const std::string& reason) : Error(object, reason) {}
  [[nodiscard]] const std::string& object() const { return subject(); }
};

/// A CAN bus error (exit 1): the interface cannot be opened, a frame cannot be sent, a node
/// does not answer. "<bus>: <reason>" or "<bus> node <id>: <reason>".
class BusError : public Error {
 public:
  BusError(const std::string& bus, const std::string& reason) : Error(bus, reason), bus_(bus) {}
  BusError(const std::string& bus, int node_id, const std::string& reason)
      : Error(bus + " node " + std::to_string(node_id), reason), bus_(bus), node_id_(node_id) {}
  [[nodiscard]] const std::string& bus() const { return bus_; }
  /// The CANopen node id, if the error is about one node.
  [[nodiscard]] std::optional<int> node_id() const { return node_id_; }

 private:
  std::string bus_;
  std::optional<int> node_id_;
};

/// A DDS set-up error (exit 1): a profile not found, an entity that cannot be created, a
/// profiles or security file that cannot be read. "<entity>: <reason>" with the topic, the
/// profile or the file named.
class DdsError : public Error {
 public:
  DdsError(const std::string& entity, const std::string& reason) : Error(entity, reason) {}
  /// A message that already names the entity (detail::describe in common/dds.hpp).
  explicit DdsError(const std::string& message) : Error("", message) {}
  [[nodiscard]] const std::string& entity() const { return subject(); }
};

// The checks: field first, value second. Each throws ConfigError naming `field`.

/// Finite (not NaN, not +-inf).
void require_finite(const std::string& field, double v);
/// Finite and > 0.
void require_positive(const std::string& field, double v);
/// Finite and >= 0.
void require_non_negative(const std::string& field, double v);
/// Finite and in the closed interval [lo, hi] (both ends allowed).
void require_range(const std::string& field, double v, double lo, double hi);

}  // namespace cdhd::common
