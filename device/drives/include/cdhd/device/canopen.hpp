#pragma once
// A small CANopen stack (CiA 301 communication, CiA 402 drive profile), written for the
// device's eight motor drives: NMT, SYNC, heartbeat, EMCY, the fixed PDO mapping, an SDO client
// (expedited and segmented, timeouts, abort codes by name) and the SDO server the drive
// simulator answers with. Everything here is real-time safe (no heap, no locks, no blocking):
// transfers advance from frames and from poll(now) calls of the 1 kHz cycle.

#include <cstddef>
#include <cstdint>

#include "cdhd/device/can_bus.hpp"

namespace cdhd::device::canopen {

using can::CanBus;
using can::CanFrame;

// --- CiA 301 function codes (COB-ID = code + node id) ---
inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;
inline constexpr std::uint32_t kCobTpdo1 = 0x180;
inline constexpr std::uint32_t kCobRpdo1 = 0x200;
inline constexpr std::uint32_t kCobSdoTx = 0x580;  // server -> client
inline constexpr std::uint32_t kCobSdoRx = 0x600;  // client -> server
inline constexpr std::uint32_t kCobHeartbeat = 0x700;

// --- Object dictionary entries this stack uses ---
namespace od {
inline constexpr std::uint16_t kErrorRegister = 0x1001;
inline constexpr std::uint16_t kDeviceName = 0x1008;
inline constexpr std::uint16_t kConsumerHeartbeat = 0x1016;  // sub 1: (node << 16) | ms
inline constexpr std::uint16_t kProducerHeartbeat = 0x1017;  // ms
inline constexpr std::uint16_t kRpdo1Comm = 0x1400;
inline constexpr std::uint16_t kRpdo1Map = 0x1600;
inline constexpr std::uint16_t kTpdo1Comm = 0x1800;
inline constexpr std::uint16_t kTpdo1Map = 0x1A00;
inline constexpr std::uint16_t kFaultReaction = 0x2000;  // vendor: 1 mode, 2 hold ms, 3 hold torque
inline constexpr std::uint16_t kUserTag = 0x2010;        // vendor: a writable text (<= 64 bytes)
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kTargetTorque = 0x6071;
inline constexpr std::uint16_t kMaxTorque = 0x6072;
inline constexpr std::uint16_t kRatedTorque = 0x6076;  // mN·m; torques are in per mille of it
inline constexpr std::uint16_t kTorqueActual = 0x6077;
}  // namespace od

/// A drive's reaction to a lost master heartbeat (od::kFaultReaction sub 1).
enum class DriveReaction : std::uint8_t { kPowerOff = 0, kQuickStopHold = 1 };

/// A PDO mapping entry: index << 16 | sub << 8 | bits.
[[nodiscard]] constexpr std::uint32_t map_entry(std::uint16_t index, std::uint8_t sub,
                                                std::uint8_t bits) noexcept {
  return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
}
/// The fixed mapping: TPDO1 = position actual (i32), torque actual (i16), statusword (u16);
/// RPDO1 = target torque (i16), controlword (u16).
inline constexpr std::uint32_t kTpdo1Mapping[3] = {map_entry(od::kPositionActual, 0, 32),
                                                   map_entry(od::kTorqueActual, 0, 16),
                                                   map_entry(od::kStatusword, 0, 16)};
inline constexpr std::uint32_t kRpdo1Mapping[2] = {map_entry(od::kTargetTorque, 0, 16),
                                                   map_entry(od::kControlword, 0, 16)};
inline constexpr std::uint32_t kPdoInvalid = 0x80000000u;  // COB-ID bit 31: PDO disabled

struct Tpdo1 {
  std::int32_t position = 0;  // encoder counts
  std::int16_t torque = 0;    // per mille of rated torque
  std::uint16_t statusword = 0;
};
struct Rpdo1 {
  std::int16_t target_torque = 0;  // per mille of rated torque
  std::uint16_t controlword = 0;
};
[[nodiscard]] CanFrame encode_tpdo1(std::uint32_t cob, const Tpdo1& t) noexcept;
/// False when the frame has not exactly 8 bytes.
[[nodiscard]] bool decode_tpdo1(const CanFrame& f, Tpdo1& out) noexcept;
[[nodiscard]] CanFrame encode_rpdo1(std::uint32_t cob, const Rpdo1& r) noexcept;
/// False when the frame has not exactly 4 bytes.
[[nodiscard]] bool decode_rpdo1(const CanFrame& f, Rpdo1& out) noexcept;

// --- NMT, SYNC, heartbeat ---
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
  kUnknown = 0xFF,
};
[[nodiscard]] const char* to_string(NmtState s) noexcept;
/// NMT command to `node` (0: all nodes).
[[nodiscard]] CanFrame nmt_frame(NmtCommand c, std::uint8_t node) noexcept;
[[nodiscard]] CanFrame sync_frame() noexcept;
[[nodiscard]] CanFrame heartbeat_frame(std::uint8_t node, NmtState s) noexcept;
/// The state a heartbeat frame reports (kUnknown for a malformed one).
[[nodiscard]] NmtState decode_heartbeat(const CanFrame& f) noexcept;

// --- EMCY ---
struct Emcy {
  std::uint16_t code = 0;
  std::uint8_t error_register = 0;
  std::uint8_t vendor[5] = {0, 0, 0, 0, 0};
};
[[nodiscard]] CanFrame emcy_frame(std::uint8_t node, const Emcy& e) noexcept;
/// False when the frame has not exactly 8 bytes.
[[nodiscard]] bool decode_emcy(const CanFrame& f, Emcy& out) noexcept;
/// CiA 301 / 402 name of an emergency error code ("heartbeat / life guard error", ...).
[[nodiscard]] const char* emcy_code_name(std::uint16_t code) noexcept;
inline constexpr std::uint16_t kEmcyNoError = 0x0000;
inline constexpr std::uint16_t kEmcyHeartbeat = 0x8130;
inline constexpr std::uint16_t kEmcyOverCurrent = 0x2310;
inline constexpr std::uint16_t kEmcyEncoder = 0x7305;
inline constexpr std::uint16_t kEmcyGeneric = 0x1000;

// --- SDO ---
inline constexpr std::uint32_t kAbortToggle = 0x05030000;
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortCommand = 0x05040001;
inline constexpr std::uint32_t kAbortOutOfMemory = 0x05040005;
inline constexpr std::uint32_t kAbortUnsupported = 0x06010000;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041;
inline constexpr std::uint32_t kAbortPdoLength = 0x06040042;
inline constexpr std::uint32_t kAbortLength = 0x06070010;
inline constexpr std::uint32_t kAbortSubIndex = 0x06090011;
inline constexpr std::uint32_t kAbortValueRange = 0x06090030;
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;
/// CiA 301 name of an SDO abort code ("object does not exist in the object dictionary"...).
[[nodiscard]] const char* sdo_abort_name(std::uint32_t code) noexcept;

inline constexpr std::size_t kSdoMaxBytes = 64;

/// One SDO client channel to one server node: one transfer at a time. Start a transfer, feed
/// it the frames from the server (on_frame) and call poll(now) every cycle for its timeout.
class SdoClient {
 public:
  enum class State : std::uint8_t { kIdle, kBusy, kDone, kFailed };
  enum class Error : std::uint8_t { kNone, kAbort, kTimeout, kProtocol, kTooLong };

  void set_node(std::uint8_t node) noexcept { node_ = node; }
  [[nodiscard]] std::uint8_t node() const noexcept { return node_; }

  /// Writes `len` bytes (expedited up to 4, segmented up to kSdoMaxBytes). False when busy
  /// or too long (nothing sent).
  bool download(CanBus& bus, std::uint16_t index, std::uint8_t sub, const std::uint8_t* data,
                std::size_t len, std::int64_t now_ns, std::int64_t timeout_ns) noexcept;
  bool download_u32(CanBus& bus, std::uint16_t index, std::uint8_t sub, std::uint32_t v,
                    std::size_t bytes, std::int64_t now_ns, std::int64_t timeout_ns) noexcept;
  /// Reads an object (expedited or segmented up to kSdoMaxBytes).
  bool upload(CanBus& bus, std::uint16_t index, std::uint8_t sub, std::int64_t now_ns,
              std::int64_t timeout_ns) noexcept;
  /// Feeds a received frame; true when it was this channel's (COB 0x580 + node).
  bool on_frame(CanBus& bus, const CanFrame& f, std::int64_t now_ns) noexcept;
  /// Applies the timeout (a timed-out transfer is aborted towards the server with 0x05040000).
  void poll(CanBus& bus, std::int64_t now_ns) noexcept;
  /// Back to idle (a running transfer is abandoned without an abort frame).
  void reset() noexcept { state_ = State::kIdle; }

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] bool busy() const noexcept { return state_ == State::kBusy; }
  [[nodiscard]] Error error() const noexcept { return error_; }
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_; }
  [[nodiscard]] std::uint16_t index() const noexcept { return index_; }
  [[nodiscard]] std::uint8_t sub() const noexcept { return sub_; }
  [[nodiscard]] bool uploading() const noexcept { return upload_; }
  /// The uploaded bytes (after kDone of an upload).
  [[nodiscard]] const std::uint8_t* data() const noexcept { return buf_; }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// The first up to 4 uploaded bytes as a little-endian number.
  [[nodiscard]] std::uint32_t value_u32() const noexcept;
  /// "abort 0x06020000 (object does not exist ...)", "timeout", ... Static text for kAbort
  /// is the abort name; see abort_code() for the number.
  [[nodiscard]] const char* error_text() const noexcept;

 private:
  void send_abort(CanBus& bus, std::uint32_t code) noexcept;
  void fail(Error e, std::uint32_t code) noexcept;
  void send_segment(CanBus& bus) noexcept;
  bool send(CanBus& bus, const std::uint8_t* d) noexcept;

  std::uint8_t node_ = 1;
  State state_ = State::kIdle;
  Error error_ = Error::kNone;
  std::uint32_t abort_ = 0;
  bool upload_ = false;
  bool segmented_ = false;
  bool toggle_ = false;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  std::uint8_t buf_[kSdoMaxBytes] = {};
  std::size_t size_ = 0;
  std::size_t pos_ = 0;
  std::int64_t timeout_ns_ = 0;
  std::int64_t deadline_ns_ = 0;
};

/// What an SDO server reads and writes: returns 0 or an abort code.
class ObjectDictionary {
 public:
  virtual ~ObjectDictionary() = default;
  virtual std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out,
                             std::size_t cap, std::size_t& len) noexcept = 0;
  virtual std::uint32_t write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data,
                              std::size_t len) noexcept = 0;
};

/// The server side of one node's SDO channel (the drive simulator): one request frame in,
/// at most one response frame out.
class SdoServer {
 public:
  void set_node(std::uint8_t node) noexcept { node_ = node; }
  /// Handles a request on COB 0x600 + node; true when `response` is to be sent.
  bool on_request(const CanFrame& req, ObjectDictionary& od, CanFrame& response) noexcept;

 private:
  CanFrame abort_frame(std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept;
  // The answer to each client command (CiA 301 7.2.4.3).
  CanFrame initiate_download(const CanFrame& req, ObjectDictionary& od) noexcept;
  CanFrame download_segment(const CanFrame& req, ObjectDictionary& od) noexcept;
  CanFrame initiate_upload(const CanFrame& req, ObjectDictionary& od) noexcept;
  CanFrame upload_segment(const CanFrame& req) noexcept;
  std::uint8_t node_ = 1;
  enum class Mode : std::uint8_t { kIdle, kUpload, kDownload } mode_ = Mode::kIdle;
  bool toggle_ = false;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  std::uint8_t buf_[kSdoMaxBytes] = {};
  std::size_t size_ = 0;
  std::size_t pos_ = 0;
};

// --- CiA 402 ---
namespace cia402 {
enum class State : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};
[[nodiscard]] const char* to_string(State s) noexcept;
/// The power state a statusword reports (CiA 402 table of bits 0-3, 5, 6).
[[nodiscard]] State decode(std::uint16_t statusword) noexcept;
/// The statusword of a state (bits 0-6; bit 4 voltage enabled, bit 9 remote).
[[nodiscard]] std::uint16_t statusword(State s) noexcept;

inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;  // acts on the rising edge
inline constexpr std::int8_t kModeCyclicSyncTorque = 10;

/// The controlword that moves a drive in `s` one step towards Operation Enabled (the fault
/// state needs a fault reset first: returns kCwDisableVoltage then).
[[nodiscard]] std::uint16_t step_to_enabled(State s) noexcept;
/// The drive side: the state a controlword moves `s` to (`prev_cw` for the fault-reset edge).
[[nodiscard]] State apply_controlword(State s, std::uint16_t cw, std::uint16_t prev_cw) noexcept;
}  // namespace cia402

}  // namespace cdhd::device::canopen
