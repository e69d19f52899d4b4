// CAN bus backends (SocketCAN, CAN over UDP, in-process), the datagram codec and the
// candump-format bus log.
#include "cdhd/device/can_bus.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/errors.hpp"

namespace cdhd::device::can {

namespace {

void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

int poll_fd(int fd, std::int64_t timeout_ns) noexcept {
  pollfd p{fd, POLLIN, 0};
  const int ms = static_cast<int>((timeout_ns + 999'999) / 1'000'000);
  return ::poll(&p, 1, ms < 0 ? 0 : ms);
}

/// ppoll until data or deadline_ns (CLOCK_MONOTONIC), to the nanosecond.
void poll_fd_until(int fd, std::int64_t deadline_ns) noexcept {
  const std::int64_t left = deadline_ns - common::monotonic_ns();
  if (left <= 0) return;
  pollfd p{fd, POLLIN, 0};
  const timespec ts = common::to_timespec(left);
  (void)::ppoll(&p, 1, &ts, nullptr);
}

std::string errno_text() {
  return std::strerror(errno);
}

// --- UDP ---

class UdpCanBus final : public CanBus {
 public:
  UdpCanBus(const std::string& host, const std::string& port, bool listen, const std::string& uri) {
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    const int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &res);
    if (rc != 0 || res == nullptr) {
      throw common::BusError(uri,
                             "cannot resolve '" + host + ":" + port + "': " + ::gai_strerror(rc));
    }
    sockaddr_in addr{};
    std::memcpy(&addr, res->ai_addr, sizeof(addr));
    ::freeaddrinfo(res);
    listen_ = listen;
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw common::BusError(uri, "socket(AF_INET, SOCK_DGRAM): " + errno_text());
    const int buf = 1 << 20;
    (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buf, sizeof(buf));
    if (listen) {
      const int one = 1;
      (void)::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
      if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
        const std::string e = errno_text();
        ::close(fd_);
        throw common::BusError(uri, "bind: " + e);
      }
    } else {
      peer_ = addr;
      has_peer_ = true;
      sockaddr_in local{};
      local.sin_family = AF_INET;
      local.sin_addr.s_addr = addr.sin_addr.s_addr == htonl(INADDR_LOOPBACK)
                                  ? htonl(INADDR_LOOPBACK)
                                  : htonl(INADDR_ANY);
      if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
        const std::string e = errno_text();
        ::close(fd_);
        throw common::BusError(uri, "bind: " + e);
      }
    }
  }
  ~UdpCanBus() override {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] const char* kind() const noexcept override { return "udp"; }

  bool send(const CanFrame& f) noexcept override {
    if (!frame_valid(f)) {
      ++counters_.tx_dropped;
      return false;
    }
    if (tx_n_ == kMaxFramesPerDatagram) flush();
    tx_[tx_n_++] = f;
    record(f);
    ++counters_.tx_frames;
    return true;
  }

  void flush() noexcept override {
    if (tx_n_ == 0) return;
    const std::size_t n =
        encode_datagram(tx_, tx_n_, tx_seq_++, common::monotonic_ns(), buf_, sizeof(buf_));
    const std::size_t frames = tx_n_;
    tx_n_ = 0;
    if (!has_peer_) {  // a listener that has heard nobody yet: nobody to tell
      counters_.tx_dropped += frames;
      return;
    }
    const ssize_t s = ::sendto(fd_, buf_, n, MSG_DONTWAIT,
                               reinterpret_cast<const sockaddr*>(&peer_), sizeof(peer_));
    if (s != static_cast<ssize_t>(n)) {
      counters_.tx_dropped += frames;
    } else {
      ++counters_.tx_datagrams;
    }
  }

  bool receive(CanFrame& f) noexcept override {
    for (;;) {
      if (rx_pos_ < rx_n_) {
        f = rx_[rx_pos_++];
        record(f);
        return true;
      }
      sockaddr_in from{};
      socklen_t from_len = sizeof(from);
      const ssize_t n = ::recvfrom(fd_, rbuf_, sizeof(rbuf_), MSG_DONTWAIT,
                                   reinterpret_cast<sockaddr*>(&from), &from_len);
      if (n < 0) return false;
      const std::int64_t stamp = common::monotonic_ns();
      DatagramHeader h;
      std::size_t valid = 0;
      std::size_t bad = 0;
      const DatagramError e =
          decode_datagram(rbuf_, static_cast<std::size_t>(n), h, rx_, valid, bad);
      if (e != DatagramError::kOk) {
        ++counters_.rx_bad_datagrams;
        continue;
      }
      ++counters_.rx_datagrams;
      if (rx_seq_known_ && h.seq != rx_seq_ + 1) ++counters_.rx_seq_gaps;
      rx_seq_ = h.seq;
      rx_seq_known_ = true;
      if (listen_) {  // a listener answers the last valid sender; a client keeps its peer
        peer_ = from;
        has_peer_ = true;
      }
      counters_.rx_bad_frames += bad;
      counters_.rx_frames += valid;
      for (std::size_t i = 0; i < valid; ++i) {
        rx_[i].stamp_ns = stamp;
        if (rx_[i].error()) ++counters_.error_frames;
      }
      rx_n_ = valid;
      rx_pos_ = 0;
    }
  }

  void wait(std::int64_t timeout_ns) noexcept override {
    if (rx_pos_ < rx_n_) return;
    (void)poll_fd(fd_, timeout_ns);
  }
  void wait_until(std::int64_t deadline_ns) noexcept override {
    if (rx_pos_ < rx_n_) return;
    poll_fd_until(fd_, deadline_ns);
  }
  [[nodiscard]] std::uint16_t local_port() const noexcept override {
    sockaddr_in a{};
    socklen_t len = sizeof(a);
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return 0;
    return ntohs(a.sin_port);
  }

 private:
  int fd_ = -1;
  bool listen_ = false;
  bool has_peer_ = false;
  sockaddr_in peer_{};
  CanFrame tx_[kMaxFramesPerDatagram];
  std::size_t tx_n_ = 0;
  std::uint32_t tx_seq_ = 0;
  std::uint8_t buf_[kMaxDatagramBytes];
  std::uint8_t rbuf_[kMaxDatagramBytes + 64];
  CanFrame rx_[kMaxFramesPerDatagram];
  std::size_t rx_n_ = 0;
  std::size_t rx_pos_ = 0;
  std::uint32_t rx_seq_ = 0;
  bool rx_seq_known_ = false;
};

// --- SocketCAN ---

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus(const std::string& iface, const std::string& uri) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) {
      throw common::BusError(
          uri,
          "socket(AF_CAN, SOCK_RAW, CAN_RAW) failed: " + errno_text() +
              ". This kernel has no AF_CAN (SocketCAN) support loaded: load it with "
              "`modprobe can can_raw vcan` (and for a virtual bus `ip link add dev vcan0 type vcan "
              "&& ip link set up vcan0`), or use the CAN-over-UDP bus (udp://host:port)");
    }
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, iface.c_str(), IFNAMSIZ - 1);
    if (::ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) {
      const std::string e = errno_text();
      ::close(fd_);
      throw common::BusError(
          uri, "no CAN interface '" + iface + "': " + e + " (`ip link show " + iface + "`)");
    }
    const can_err_mask_t err_mask = CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_CRTL;
    (void)::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask));
    const int one = 1;
    (void)::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof(one));
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
      const std::string e = errno_text();
      ::close(fd_);
      throw common::BusError(uri, "bind: " + e);
    }
    // Offset between the kernel's wall-clock receive stamps and CLOCK_MONOTONIC.
    timespec rt{};
    ::clock_gettime(CLOCK_REALTIME, &rt);
    rt_minus_mono_ = static_cast<std::int64_t>(rt.tv_sec) * common::kNsPerS + rt.tv_nsec -
                     common::monotonic_ns();
  }
  ~SocketCanBus() override {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] const char* kind() const noexcept override { return "socketcan"; }

  bool send(const CanFrame& f) noexcept override {
    if (!frame_valid(f)) {
      ++counters_.tx_dropped;
      return false;
    }
    can_frame k{};
    k.can_id = f.id;
    k.can_dlc = f.len;
    std::memcpy(k.data, f.data, 8);
    if (::write(fd_, &k, sizeof(k)) != static_cast<ssize_t>(sizeof(k))) {
      ++counters_.tx_dropped;
      return false;
    }
    record(f);
    ++counters_.tx_frames;
    return true;
  }

  bool receive(CanFrame& f) noexcept override {
    can_frame k{};
    iovec iov{&k, sizeof(k)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) return false;
    if (n != static_cast<ssize_t>(sizeof(k)) || k.can_dlc > 8) {
      ++counters_.rx_bad_frames;
      return receive(f);
    }
    f.id = k.can_id;
    f.len = k.can_dlc;
    std::memcpy(f.data, k.data, 8);
    f.stamp_ns = common::monotonic_ns();
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMP) {
        timeval tv{};
        std::memcpy(&tv, CMSG_DATA(c), sizeof(tv));
        f.stamp_ns = static_cast<std::int64_t>(tv.tv_sec) * common::kNsPerS +
                     static_cast<std::int64_t>(tv.tv_usec) * 1000 - rt_minus_mono_;
      }
    }
    ++counters_.rx_frames;
    if (f.error()) ++counters_.error_frames;
    record(f);
    return true;
  }

  void wait(std::int64_t timeout_ns) noexcept override { (void)poll_fd(fd_, timeout_ns); }
  void wait_until(std::int64_t deadline_ns) noexcept override { poll_fd_until(fd_, deadline_ns); }

 private:
  int fd_ = -1;
  std::int64_t rt_minus_mono_ = 0;
};

}  // namespace

CanFrame make_frame(std::uint32_t id, const std::uint8_t* bytes, std::size_t len) noexcept {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(len > 8 ? 8 : len);
  for (std::size_t i = 0; i < f.len; ++i) f.data[i] = bytes[i];
  return f;
}

bool frame_valid(const CanFrame& f) noexcept {
  if (f.len > 8) return false;
  if (f.error()) return true;
  if (!f.extended() && (f.id & ~(kRtrFlag | kSffMask)) != 0) return false;
  return true;
}

void CanBus::record(const CanFrame& f) noexcept {
  CanLog* log = log_.load(std::memory_order_acquire);
  if (log != nullptr) log->record(f);
}

// --- In-process ---

InProcessBus::InProcessBus(std::size_t capacity) : rx_(capacity) {}

bool InProcessBus::send(const CanFrame& f) noexcept {
  if (!frame_valid(f) || peer_ == nullptr) {
    ++counters_.tx_dropped;
    return false;
  }
  const CanFrame& g = f;  // the sender's stamp (0: none) is the receive stamp: one time line
  if (!peer_->rx_.push(g)) {
    ++counters_.tx_dropped;
    return false;
  }
  record(g);
  ++counters_.tx_frames;
  if (peer_->on_delivery_) peer_->on_delivery_();
  return true;
}

bool InProcessBus::receive(CanFrame& f) noexcept {
  if (!rx_.pop(f)) return false;
  ++counters_.rx_frames;
  if (f.error()) ++counters_.error_frames;
  record(f);
  return true;
}

void InProcessBus::wait(std::int64_t timeout_ns) noexcept {
  // No notification across the queue: a short sleep (tests and simulator threads only).
  std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns < 50'000 ? timeout_ns : 50'000));
}

InProcessPair make_in_process_pair(std::size_t capacity) {
  InProcessPair p{std::make_unique<InProcessBus>(capacity),
                  std::make_unique<InProcessBus>(capacity)};
  p.a->peer_ = p.b.get();
  p.b->peer_ = p.a.get();
  return p;
}

// --- URI ---

std::unique_ptr<CanBus> open_can_bus(const std::string& uri) {
  const auto split_host_port = [&](const std::string& rest, std::string& host, std::string& port,
                                   bool listen) {
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == rest.size()) {
      throw common::BusError(uri, "expected host:port after the scheme");
    }
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
    for (char c : port) {
      if (c < '0' || c > '9') throw common::BusError(uri, "bad port '" + port + "'");
    }
    const long p = std::stol(port);
    if (p < (listen ? 0 : 1) || p > 65535) {
      throw common::BusError(uri, std::string("port out of ") + (listen ? "0" : "1") + "..65535");
    }
  };
  std::string host;
  std::string port;
  if (uri.rfind("udp://", 0) == 0) {
    split_host_port(uri.substr(6), host, port, false);
    return std::make_unique<UdpCanBus>(host, port, false, uri);
  }
  if (uri.rfind("udp-listen://", 0) == 0) {
    split_host_port(uri.substr(13), host, port, true);
    return std::make_unique<UdpCanBus>(host, port, true, uri);
  }
  if (uri.rfind("socketcan:", 0) == 0) {
    const std::string iface = uri.substr(10);
    if (iface.empty() || iface.size() >= IFNAMSIZ) {
      throw common::BusError(uri, "expected an interface name (socketcan:can0)");
    }
    return std::make_unique<SocketCanBus>(iface, uri);
  }
  throw common::BusError(
      uri, "unknown scheme (socketcan:IFACE, udp://HOST:PORT, udp-listen://HOST:PORT)");
}

// --- Datagram codec ---

const char* to_string(DatagramError e) noexcept {
  switch (e) {
    case DatagramError::kOk:
      return "ok";
    case DatagramError::kTruncated:
      return "truncated";
    case DatagramError::kTooLong:
      return "longer than its frame count";
    case DatagramError::kBadMagic:
      return "bad magic";
    case DatagramError::kBadVersion:
      return "unsupported version";
    case DatagramError::kBadCount:
      return "bad frame count";
  }
  return "unknown";
}

std::size_t encode_datagram(const CanFrame* frames, std::size_t n, std::uint32_t seq,
                            std::int64_t sender_stamp_ns, std::uint8_t* out,
                            std::size_t cap) noexcept {
  if (n == 0 || n > kMaxFramesPerDatagram) return 0;
  const std::size_t size = kDatagramHeaderBytes + kDatagramFrameBytes * n;
  if (cap < size) return 0;
  std::memcpy(out, kDatagramMagic, 4);
  out[4] = kDatagramVersion;
  out[5] = static_cast<std::uint8_t>(n);
  out[6] = out[7] = 0;
  put_u32(out + 8, seq);
  put_u64(out + 12, static_cast<std::uint64_t>(sender_stamp_ns));
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* p = out + kDatagramHeaderBytes + kDatagramFrameBytes * i;
    put_u32(p, frames[i].id);
    p[4] = frames[i].len;
    p[5] = p[6] = p[7] = 0;
    std::memcpy(p + 8, frames[i].data, 8);
  }
  return size;
}

DatagramError decode_datagram(const std::uint8_t* in, std::size_t len, DatagramHeader& header,
                              CanFrame* out, std::size_t& n_valid, std::size_t& n_bad) noexcept {
  n_valid = 0;
  n_bad = 0;
  if (in == nullptr || len < kDatagramHeaderBytes) return DatagramError::kTruncated;
  if (std::memcmp(in, kDatagramMagic, 4) != 0) return DatagramError::kBadMagic;
  if (in[4] != kDatagramVersion) return DatagramError::kBadVersion;
  const std::size_t n = in[5];
  if (n == 0 || n > kMaxFramesPerDatagram) return DatagramError::kBadCount;
  const std::size_t size = kDatagramHeaderBytes + kDatagramFrameBytes * n;
  if (len < size) return DatagramError::kTruncated;
  if (len > size) return DatagramError::kTooLong;
  header.version = in[4];
  header.count = static_cast<std::uint8_t>(n);
  header.seq = get_u32(in + 8);
  header.sender_stamp_ns = static_cast<std::int64_t>(get_u64(in + 12));
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = in + kDatagramHeaderBytes + kDatagramFrameBytes * i;
    CanFrame f;
    f.id = get_u32(p);
    f.len = p[4];
    std::memcpy(f.data, p + 8, 8);
    if ((p[5] | p[6] | p[7]) != 0 || !frame_valid(f)) {
      ++n_bad;
      continue;
    }
    out[n_valid++] = f;
  }
  return DatagramError::kOk;
}

// --- Bus log ---

CanLog::CanLog(const std::string& path, std::string iface, bool enabled, std::size_t capacity)
    : iface_(std::move(iface)), queue_(capacity), enabled_(enabled) {
  file_ = std::fopen(path.c_str(), "a");
  if (file_ == nullptr) {
    throw common::Error(path, "cannot open the CAN bus log: " + errno_text());
  }
  timespec rt{};
  ::clock_gettime(CLOCK_REALTIME, &rt);
  realtime_minus_monotonic_ns_ =
      static_cast<std::int64_t>(rt.tv_sec) * common::kNsPerS + rt.tv_nsec - common::monotonic_ns();
  writer_ = std::thread([this] { run(); });
}

CanLog::~CanLog() {
  stop_.store(true);
  if (writer_.joinable()) writer_.join();
  if (file_ != nullptr) std::fclose(file_);
}

void CanLog::record(const CanFrame& f) noexcept {
  if (!enabled()) return;
  CanFrame g = f;
  if (g.stamp_ns == 0) g.stamp_ns = common::monotonic_ns();
  if (queue_.push(g)) {
    pushed_.fetch_add(1, std::memory_order_release);
  } else {
    dropped_.fetch_add(1, std::memory_order_relaxed);
  }
}

void CanLog::drain() {
  const std::uint64_t target = pushed_.load(std::memory_order_acquire);
  while (written_.load(std::memory_order_acquire) < target && !stop_.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

std::string CanLog::format_line(const CanFrame& f, std::int64_t realtime_ns,
                                const std::string& iface) {
  char buf[96];
  const long long sec = realtime_ns / common::kNsPerS;
  const long long usec = (realtime_ns % common::kNsPerS) / 1000;
  int n = std::snprintf(buf, sizeof(buf), "(%lld.%06lld) %s ", sec, usec, iface.c_str());
  std::string line(buf, static_cast<std::size_t>(n));
  if (f.error() || f.extended()) {
    n = std::snprintf(buf, sizeof(buf), "%08X#",
                      f.error() ? (f.id & (kErrFlag | kEffMask)) : (f.id & kEffMask));
  } else {
    n = std::snprintf(buf, sizeof(buf), "%03X#", f.id & kSffMask);
  }
  line.append(buf, static_cast<std::size_t>(n));
  if (f.remote()) {
    line += 'R';
    return line;
  }
  for (std::size_t i = 0; i < f.len && i < 8; ++i) {
    n = std::snprintf(buf, sizeof(buf), "%02X", f.data[i]);
    line.append(buf, static_cast<std::size_t>(n));
  }
  return line;
}

void CanLog::run() {
  CanFrame f;
  for (;;) {
    bool any = false;
    while (queue_.pop(f)) {
      const std::string line = format_line(f, f.stamp_ns + realtime_minus_monotonic_ns_, iface_);
      std::fputs(line.c_str(), file_);
      std::fputc('\n', file_);
      written_.fetch_add(1, std::memory_order_release);
      any = true;
    }
    if (any) std::fflush(file_);
    if (stop_.load()) {
      if (!queue_.pop(f)) break;
      const std::string line = format_line(f, f.stamp_ns + realtime_minus_monotonic_ns_, iface_);
      std::fputs(line.c_str(), file_);
      std::fputc('\n', file_);
      written_.fetch_add(1);
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::fflush(file_);
}

}  // namespace cdhd::device::can
