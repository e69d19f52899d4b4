// CANopen CiA 301 / CiA 402: frame codecs, SDO client and server, the 402 power state machine.
#include "cdhd/device/canopen.hpp"

#include <cstring>

namespace cdhd::device::canopen {

namespace {
void put16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
CanFrame frame8(std::uint32_t cob, const std::uint8_t* d) noexcept {
  return can::make_frame(cob, d, 8);
}
}  // namespace

// --- PDOs ---

CanFrame encode_tpdo1(std::uint32_t cob, const Tpdo1& t) noexcept {
  std::uint8_t d[8];
  put32(d, static_cast<std::uint32_t>(t.position));
  put16(d + 4, static_cast<std::uint16_t>(t.torque));
  put16(d + 6, t.statusword);
  return frame8(cob, d);
}
bool decode_tpdo1(const CanFrame& f, Tpdo1& out) noexcept {
  if (f.len != 8 || f.remote()) return false;
  out.position = static_cast<std::int32_t>(get32(f.data));
  out.torque = static_cast<std::int16_t>(get16(f.data + 4));
  out.statusword = get16(f.data + 6);
  return true;
}
CanFrame encode_rpdo1(std::uint32_t cob, const Rpdo1& r) noexcept {
  std::uint8_t d[4];
  put16(d, static_cast<std::uint16_t>(r.target_torque));
  put16(d + 2, r.controlword);
  return can::make_frame(cob, d, 4);
}
bool decode_rpdo1(const CanFrame& f, Rpdo1& out) noexcept {
  if (f.len != 4 || f.remote()) return false;
  out.target_torque = static_cast<std::int16_t>(get16(f.data));
  out.controlword = get16(f.data + 2);
  return true;
}

// --- NMT, SYNC, heartbeat ---

const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
    case NmtState::kUnknown:
      break;
  }
  return "unknown";
}
CanFrame nmt_frame(NmtCommand c, std::uint8_t node) noexcept {
  const std::uint8_t d[2] = {static_cast<std::uint8_t>(c), node};
  return can::make_frame(kCobNmt, d, 2);
}
CanFrame sync_frame() noexcept {
  return can::make_frame(kCobSync, nullptr, 0);
}
CanFrame heartbeat_frame(std::uint8_t node, NmtState s) noexcept {
  const std::uint8_t d[1] = {static_cast<std::uint8_t>(s)};
  return can::make_frame(kCobHeartbeat + node, d, 1);
}
NmtState decode_heartbeat(const CanFrame& f) noexcept {
  if (f.len != 1 || f.remote()) return NmtState::kUnknown;
  switch (f.data[0] & 0x7F) {
    case 0x00:
      return NmtState::kBootUp;
    case 0x04:
      return NmtState::kStopped;
    case 0x05:
      return NmtState::kOperational;
    case 0x7F:
      return NmtState::kPreOperational;
    default:
      return NmtState::kUnknown;
  }
}

// --- EMCY ---

CanFrame emcy_frame(std::uint8_t node, const Emcy& e) noexcept {
  std::uint8_t d[8];
  put16(d, e.code);
  d[2] = e.error_register;
  std::memcpy(d + 3, e.vendor, 5);
  return frame8(kCobEmcy + node, d);
}
bool decode_emcy(const CanFrame& f, Emcy& out) noexcept {
  if (f.len != 8 || f.remote()) return false;
  out.code = get16(f.data);
  out.error_register = f.data[2];
  std::memcpy(out.vendor, f.data + 3, 5);
  return true;
}
const char* emcy_code_name(std::uint16_t code) noexcept {
  if (code == 0x0000) return "error reset / no error";
  if (code == 0x8130) return "heartbeat / life guard error";
  if (code == 0x8110) return "CAN overrun (objects lost)";
  if (code == 0x8120) return "CAN in error passive mode";
  if (code == 0x8140) return "recovered from bus-off";
  if (code == 0x7305) return "incremental sensor 1 fault (encoder)";
  if (code == 0x2310) return "continuous over current";
  if (code == 0x4310) return "excess temperature drive";
  if (code == 0x3210) return "DC link over-voltage";
  if (code == 0x3220) return "DC link under-voltage";
  if (code == 0x8611) return "following error";
  switch (code & 0xFF00) {
    case 0x1000:
      return "generic error";
    case 0x2000:
    case 0x2100:
    case 0x2200:
    case 0x2300:
      return "current";
    case 0x3000:
    case 0x3100:
    case 0x3200:
    case 0x3300:
      return "voltage";
    case 0x4000:
    case 0x4100:
    case 0x4200:
    case 0x4300:
      return "temperature";
    case 0x5000:
    case 0x5100:
    case 0x5200:
    case 0x5300:
    case 0x5400:
    case 0x5500:
      return "device hardware";
    case 0x6000:
    case 0x6100:
    case 0x6200:
    case 0x6300:
      return "device software";
    case 0x7000:
    case 0x7100:
    case 0x7200:
    case 0x7300:
      return "additional modules / sensor";
    case 0x8000:
    case 0x8100:
    case 0x8200:
      return "monitoring / communication";
    case 0x9000:
      return "external error";
    case 0xFF00:
      return "device specific";
    default:
      return "unknown emergency code";
  }
}

// --- SDO ---

const char* sdo_abort_name(std::uint32_t code) noexcept {
  switch (code) {
    case 0x05030000:
      return "toggle bit not alternated";
    case 0x05040000:
      return "SDO protocol timed out";
    case 0x05040001:
      return "client/server command specifier not valid or unknown";
    case 0x05040005:
      return "out of memory";
    case 0x06010000:
      return "unsupported access to an object";
    case 0x06010001:
      return "attempt to read a write only object";
    case 0x06010002:
      return "attempt to write a read only object";
    case 0x06020000:
      return "object does not exist in the object dictionary";
    case 0x06040041:
      return "object cannot be mapped to the PDO";
    case 0x06040042:
      return "the number and length of the objects to be mapped would exceed PDO length";
    case 0x06040043:
      return "general parameter incompatibility";
    case 0x06060000:
      return "access failed due to a hardware error";
    case 0x06070010:
      return "data type does not match, length of service parameter does not match";
    case 0x06070012:
      return "data type does not match, length of service parameter too high";
    case 0x06070013:
      return "data type does not match, length of service parameter too low";
    case 0x06090011:
      return "sub-index does not exist";
    case 0x06090030:
      return "invalid value for parameter";
    case 0x06090031:
      return "value of parameter written too high";
    case 0x06090032:
      return "value of parameter written too low";
    case 0x08000000:
      return "general error";
    case 0x08000020:
      return "data cannot be transferred or stored to the application";
    case 0x08000021:
      return "data cannot be transferred because of local control";
    case 0x08000022:
      return "data cannot be transferred because of the present device state";
    case 0x08000024:
      return "no data available";
    default:
      return "unknown abort code";
  }
}

bool SdoClient::send(CanBus& bus, const std::uint8_t* d) noexcept {
  return bus.send(frame8(kCobSdoRx + node_, d));
}

void SdoClient::fail(Error e, std::uint32_t code) noexcept {
  state_ = State::kFailed;
  error_ = e;
  abort_ = code;
}

void SdoClient::send_abort(CanBus& bus, std::uint32_t code) noexcept {
  std::uint8_t d[8] = {0x80};
  put16(d + 1, index_);
  d[3] = sub_;
  put32(d + 4, code);
  (void)send(bus, d);
}

bool SdoClient::download(CanBus& bus, std::uint16_t index, std::uint8_t sub,
                         const std::uint8_t* data, std::size_t len, std::int64_t now_ns,
                         std::int64_t timeout_ns) noexcept {
  if (busy() || len > kSdoMaxBytes || len == 0) return false;
  state_ = State::kBusy;
  error_ = Error::kNone;
  abort_ = 0;
  upload_ = false;
  index_ = index;
  sub_ = sub;
  std::memcpy(buf_, data, len);
  size_ = len;
  pos_ = 0;
  toggle_ = false;
  timeout_ns_ = timeout_ns;
  deadline_ns_ = now_ns + timeout_ns;
  std::uint8_t d[8] = {};
  put16(d + 1, index);
  d[3] = sub;
  segmented_ = len > 4;
  if (!segmented_) {
    d[0] = static_cast<std::uint8_t>(0x23 | ((4 - len) << 2));
    std::memcpy(d + 4, data, len);
  } else {
    d[0] = 0x21;
    put32(d + 4, static_cast<std::uint32_t>(len));
  }
  if (!send(bus, d)) fail(Error::kProtocol, 0);
  return true;
}

bool SdoClient::download_u32(CanBus& bus, std::uint16_t index, std::uint8_t sub, std::uint32_t v,
                             std::size_t bytes, std::int64_t now_ns,
                             std::int64_t timeout_ns) noexcept {
  std::uint8_t d[4];
  put32(d, v);
  return download(bus, index, sub, d, bytes > 4 ? 4 : bytes, now_ns, timeout_ns);
}

bool SdoClient::upload(CanBus& bus, std::uint16_t index, std::uint8_t sub, std::int64_t now_ns,
                       std::int64_t timeout_ns) noexcept {
  if (busy()) return false;
  state_ = State::kBusy;
  error_ = Error::kNone;
  abort_ = 0;
  upload_ = true;
  segmented_ = false;
  index_ = index;
  sub_ = sub;
  size_ = 0;
  pos_ = 0;
  toggle_ = false;
  timeout_ns_ = timeout_ns;
  deadline_ns_ = now_ns + timeout_ns;
  std::uint8_t d[8] = {0x40};
  put16(d + 1, index);
  d[3] = sub;
  if (!send(bus, d)) fail(Error::kProtocol, 0);
  return true;
}

void SdoClient::send_segment(CanBus& bus) noexcept {
  const std::size_t n = size_ - pos_ > 7 ? 7 : size_ - pos_;
  const bool last = pos_ + n == size_;
  std::uint8_t d[8] = {};
  d[0] = static_cast<std::uint8_t>((toggle_ ? 0x10 : 0) | ((7 - n) << 1) | (last ? 1 : 0));
  std::memcpy(d + 1, buf_ + pos_, n);
  pos_ += n;
  (void)send(bus, d);
}

bool SdoClient::on_frame(CanBus& bus, const CanFrame& f, std::int64_t now_ns) noexcept {
  if (f.error() || f.extended() || f.cob() != kCobSdoTx + node_) return false;
  if (!busy()) return true;  // a late answer to an abandoned transfer: ignored
  if (f.len != 8) {
    send_abort(bus, kAbortCommand);
    fail(Error::kProtocol, kAbortCommand);
    return true;
  }
  const std::uint8_t cmd = f.data[0];
  const std::uint8_t scs = cmd & 0xE0;
  if (scs == 0x80) {
    fail(Error::kAbort, get32(f.data + 4));
    return true;
  }
  deadline_ns_ = now_ns + timeout_ns_;  // every answer restarts the timer
  const bool initiate_matches = get16(f.data + 1) == index_ && f.data[3] == sub_;
  if (!upload_) {
    if (scs == 0x60 && pos_ == 0 && !(segmented_ && pos_ != 0)) {  // initiate response
      if (!initiate_matches) {
        send_abort(bus, kAbortCommand);
        fail(Error::kProtocol, kAbortCommand);
      } else if (!segmented_) {
        state_ = State::kDone;
      } else {
        send_segment(bus);
      }
      return true;
    }
    if (scs == 0x20 && segmented_ && pos_ > 0) {  // segment response
      if (((cmd & 0x10) != 0) != toggle_) {
        send_abort(bus, kAbortToggle);
        fail(Error::kProtocol, kAbortToggle);
        return true;
      }
      toggle_ = !toggle_;
      if (pos_ == size_) {
        state_ = State::kDone;
      } else {
        send_segment(bus);
      }
      return true;
    }
    send_abort(bus, kAbortCommand);
    fail(Error::kProtocol, kAbortCommand);
    return true;
  }
  // Upload.
  if (scs == 0x40 && !segmented_ && size_ == 0) {  // initiate response
    if (!initiate_matches) {
      send_abort(bus, kAbortCommand);
      fail(Error::kProtocol, kAbortCommand);
      return true;
    }
    const bool expedited = (cmd & 0x02) != 0;
    const bool sized = (cmd & 0x01) != 0;
    if (expedited) {
      const std::size_t n = sized ? 4 - ((cmd >> 2) & 0x03) : 4;
      std::memcpy(buf_, f.data + 4, n);
      size_ = n;
      state_ = State::kDone;
      return true;
    }
    const std::uint32_t total = sized ? get32(f.data + 4) : kSdoMaxBytes;
    if (total > kSdoMaxBytes) {
      send_abort(bus, kAbortOutOfMemory);
      fail(Error::kTooLong, kAbortOutOfMemory);
      return true;
    }
    segmented_ = true;
    pos_ = 0;
    std::uint8_t d[8] = {0x60};
    (void)send(bus, d);
    return true;
  }
  if (scs == 0x00 && segmented_) {  // upload segment
    if (((cmd & 0x10) != 0) != toggle_) {
      send_abort(bus, kAbortToggle);
      fail(Error::kProtocol, kAbortToggle);
      return true;
    }
    const std::size_t n = 7 - ((cmd >> 1) & 0x07);
    if (pos_ + n > kSdoMaxBytes) {
      send_abort(bus, kAbortOutOfMemory);
      fail(Error::kTooLong, kAbortOutOfMemory);
      return true;
    }
    std::memcpy(buf_ + pos_, f.data + 1, n);
    pos_ += n;
    toggle_ = !toggle_;
    if ((cmd & 0x01) != 0) {
      size_ = pos_;
      state_ = State::kDone;
    } else {
      std::uint8_t d[8] = {static_cast<std::uint8_t>(0x60 | (toggle_ ? 0x10 : 0))};
      (void)send(bus, d);
    }
    return true;
  }
  send_abort(bus, kAbortCommand);
  fail(Error::kProtocol, kAbortCommand);
  return true;
}

void SdoClient::poll(CanBus& bus, std::int64_t now_ns) noexcept {
  if (busy() && now_ns > deadline_ns_) {
    send_abort(bus, kAbortTimeout);
    fail(Error::kTimeout, kAbortTimeout);
  }
}

std::uint32_t SdoClient::value_u32() const noexcept {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < size_ && i < 4; ++i)
    v |= static_cast<std::uint32_t>(buf_[i]) << (8 * i);
  return v;
}

const char* SdoClient::error_text() const noexcept {
  switch (error_) {
    case Error::kNone:
      return "none";
    case Error::kAbort:
      return sdo_abort_name(abort_);
    case Error::kTimeout:
      return "SDO timeout (no answer from the drive)";
    case Error::kProtocol:
      return "SDO protocol error";
    case Error::kTooLong:
      return "SDO data too long";
  }
  return "unknown";
}

// --- SDO server ---

CanFrame SdoServer::abort_frame(std::uint16_t index, std::uint8_t sub,
                                std::uint32_t code) noexcept {
  mode_ = Mode::kIdle;
  std::uint8_t d[8] = {0x80};
  put16(d + 1, index);
  d[3] = sub;
  put32(d + 4, code);
  return frame8(kCobSdoTx + node_, d);
}

bool SdoServer::on_request(const CanFrame& req, ObjectDictionary& od, CanFrame& response) noexcept {
  if (req.error() || req.extended() || req.cob() != kCobSdoRx + node_) return false;
  if (req.len != 8) {
    response = abort_frame(index_, sub_, kAbortCommand);
    return true;
  }
  switch (req.data[0] & 0xE0) {  // the client command specifier
    case 0x80:                   // client abort
      mode_ = Mode::kIdle;
      return false;
    case 0x20:
      response = initiate_download(req, od);
      return true;
    case 0x00:
      response = download_segment(req, od);
      return true;
    case 0x40:
      response = initiate_upload(req, od);
      return true;
    case 0x60:
      response = upload_segment(req);
      return true;
    default:
      response = abort_frame(get16(req.data + 1), req.data[3], kAbortCommand);
      return true;
  }
}

CanFrame SdoServer::initiate_download(const CanFrame& req, ObjectDictionary& od) noexcept {
  const std::uint8_t cmd = req.data[0];
  std::uint8_t d[8] = {};
  const std::uint16_t index = get16(req.data + 1);
  const std::uint8_t sub = req.data[3];
  if ((cmd & 0x02) != 0) {  // expedited
    const std::size_t n = (cmd & 0x01) != 0 ? 4 - ((cmd >> 2) & 0x03) : 4;
    const std::uint32_t code = od.write(index, sub, req.data + 4, n);
    if (code != 0) {
      return abort_frame(index, sub, code);
    }
    mode_ = Mode::kIdle;
  } else {
    const std::uint32_t total = (cmd & 0x01) != 0 ? get32(req.data + 4) : 0;
    if (total == 0 || total > kSdoMaxBytes) {
      return abort_frame(index, sub, total == 0 ? kAbortLength : kAbortOutOfMemory);
    }
    mode_ = Mode::kDownload;
    index_ = index;
    sub_ = sub;
    size_ = total;
    pos_ = 0;
    toggle_ = false;
  }
  d[0] = 0x60;
  put16(d + 1, index);
  d[3] = sub;
  return frame8(kCobSdoTx + node_, d);
}

CanFrame SdoServer::download_segment(const CanFrame& req, ObjectDictionary& od) noexcept {
  const std::uint8_t cmd = req.data[0];
  std::uint8_t d[8] = {};
  if (mode_ != Mode::kDownload) {
    return abort_frame(index_, sub_, kAbortCommand);
  }
  if (((cmd & 0x10) != 0) != toggle_) {
    return abort_frame(index_, sub_, kAbortToggle);
  }
  const std::size_t n = 7 - ((cmd >> 1) & 0x07);
  if (pos_ + n > size_) {
    return abort_frame(index_, sub_, kAbortLength);
  }
  std::memcpy(buf_ + pos_, req.data + 1, n);
  pos_ += n;
  d[0] = static_cast<std::uint8_t>(0x20 | (toggle_ ? 0x10 : 0));
  toggle_ = !toggle_;
  if ((cmd & 0x01) != 0) {
    if (pos_ != size_) {
      return abort_frame(index_, sub_, kAbortLength);
    }
    const std::uint32_t code = od.write(index_, sub_, buf_, size_);
    if (code != 0) {
      return abort_frame(index_, sub_, code);
    }
    mode_ = Mode::kIdle;
  }
  return frame8(kCobSdoTx + node_, d);
}

CanFrame SdoServer::initiate_upload(const CanFrame& req, ObjectDictionary& od) noexcept {
  std::uint8_t d[8] = {};
  const std::uint16_t index = get16(req.data + 1);
  const std::uint8_t sub = req.data[3];
  std::size_t len = 0;
  const std::uint32_t code = od.read(index, sub, buf_, sizeof(buf_), len);
  if (code != 0) {
    return abort_frame(index, sub, code);
  }
  put16(d + 1, index);
  d[3] = sub;
  if (len <= 4) {
    d[0] = static_cast<std::uint8_t>(0x43 | ((4 - len) << 2));
    std::memcpy(d + 4, buf_, len);
    mode_ = Mode::kIdle;
  } else {
    d[0] = 0x41;
    put32(d + 4, static_cast<std::uint32_t>(len));
    mode_ = Mode::kUpload;
    index_ = index;
    sub_ = sub;
    size_ = len;
    pos_ = 0;
    toggle_ = false;
  }
  return frame8(kCobSdoTx + node_, d);
}

CanFrame SdoServer::upload_segment(const CanFrame& req) noexcept {
  const std::uint8_t cmd = req.data[0];
  std::uint8_t d[8] = {};
  if (mode_ != Mode::kUpload) {
    return abort_frame(index_, sub_, kAbortCommand);
  }
  if (((cmd & 0x10) != 0) != toggle_) {
    return abort_frame(index_, sub_, kAbortToggle);
  }
  const std::size_t n = size_ - pos_ > 7 ? 7 : size_ - pos_;
  const bool last = pos_ + n == size_;
  d[0] = static_cast<std::uint8_t>((toggle_ ? 0x10 : 0) | ((7 - n) << 1) | (last ? 1 : 0));
  std::memcpy(d + 1, buf_ + pos_, n);
  pos_ += n;
  toggle_ = !toggle_;
  if (last) mode_ = Mode::kIdle;
  return frame8(kCobSdoTx + node_, d);
}

// --- CiA 402 ---

namespace cia402 {

const char* to_string(State s) noexcept {
  switch (s) {
    case State::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case State::kSwitchOnDisabled:
      return "switch on disabled";
    case State::kReadyToSwitchOn:
      return "ready to switch on";
    case State::kSwitchedOn:
      return "switched on";
    case State::kOperationEnabled:
      return "operation enabled";
    case State::kQuickStopActive:
      return "quick stop active";
    case State::kFaultReactionActive:
      return "fault reaction active";
    case State::kFault:
      return "fault";
  }
  return "unknown";
}

State decode(std::uint16_t sw) noexcept {
  if ((sw & 0x4F) == 0x00) return State::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return State::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return State::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return State::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return State::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return State::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return State::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return State::kFault;
  return State::kNotReadyToSwitchOn;
}

std::uint16_t statusword(State s) noexcept {
  constexpr std::uint16_t kRemote = 0x0200;
  constexpr std::uint16_t kVoltage = 0x0010;
  switch (s) {
    case State::kNotReadyToSwitchOn:
      return kRemote;
    case State::kSwitchOnDisabled:
      return kRemote | 0x40;
    case State::kReadyToSwitchOn:
      return kRemote | kVoltage | 0x21;
    case State::kSwitchedOn:
      return kRemote | kVoltage | 0x23;
    case State::kOperationEnabled:
      return kRemote | kVoltage | 0x27;
    case State::kQuickStopActive:
      return kRemote | kVoltage | 0x07;
    case State::kFaultReactionActive:
      return kRemote | kVoltage | 0x0F;
    case State::kFault:
      return kRemote | 0x08;
  }
  return kRemote;
}

std::uint16_t step_to_enabled(State s) noexcept {
  switch (s) {
    case State::kNotReadyToSwitchOn:
    case State::kSwitchOnDisabled:
      return kCwShutdown;
    case State::kReadyToSwitchOn:
      return kCwSwitchOn;
    case State::kSwitchedOn:
    case State::kOperationEnabled:
      return kCwEnableOperation;
    case State::kQuickStopActive:
    case State::kFaultReactionActive:
    case State::kFault:
      return kCwDisableVoltage;
  }
  return kCwDisableVoltage;
}

State apply_controlword(State s, std::uint16_t cw, std::uint16_t prev_cw) noexcept {
  const bool reset_edge = (cw & 0x80) != 0 && (prev_cw & 0x80) == 0;
  const bool disable_voltage = (cw & 0x82) == 0x00;
  const bool quick_stop = (cw & 0x86) == 0x02;
  const bool shutdown = (cw & 0x87) == 0x06;
  const bool switch_on = (cw & 0x8F) == 0x07;
  const bool enable_op = (cw & 0x8F) == 0x0F;
  switch (s) {
    case State::kFault:
      return reset_edge ? State::kSwitchOnDisabled : State::kFault;
    case State::kFaultReactionActive:
    case State::kNotReadyToSwitchOn:
      return s;  // the drive leaves these by itself
    case State::kSwitchOnDisabled:
      return shutdown ? State::kReadyToSwitchOn : s;
    case State::kReadyToSwitchOn:
      if (disable_voltage || quick_stop) return State::kSwitchOnDisabled;
      if (switch_on || enable_op) return State::kSwitchedOn;
      return s;
    case State::kSwitchedOn:
      if (disable_voltage || quick_stop) return State::kSwitchOnDisabled;
      if (shutdown) return State::kReadyToSwitchOn;
      if (enable_op) return State::kOperationEnabled;
      return s;
    case State::kOperationEnabled:
      if (disable_voltage) return State::kSwitchOnDisabled;
      if (quick_stop) return State::kQuickStopActive;
      if (shutdown) return State::kReadyToSwitchOn;
      if (switch_on) return State::kSwitchedOn;
      return s;
    case State::kQuickStopActive:
      if (disable_voltage) return State::kSwitchOnDisabled;
      if (enable_op) return State::kOperationEnabled;
      return s;
  }
  return s;
}

}  // namespace cia402
}  // namespace cdhd::device::canopen
