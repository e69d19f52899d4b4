#pragma once
// The per-second line ("[ 12 s] ENABLED  poses 1000/s | echo 1000/s w1.0 rtt 310/650 us
// miss 0 | ... | F 2.10 N | T 0.50..4.20 N") and its JSON twin in the report's "lines", and
// the per-stream accounting behind the stream budgets: each second's accepted samples,
// deadline misses and losses per source (from the master's status) and per node's inputs
// (from its NodeStatus), charged to the stream unless a fault's window excuses it.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdhd/system/monitor.hpp"
#include "cdhd/system/supervision.hpp"

namespace cdhd::system {

struct StreamBudget {
  std::string stream;  // "master <- mapper servo_cf", "psm1 inputs"...
  std::uint64_t samples = 0, missed = 0, lost = 0;
  std::uint64_t excused_missed = 0;  // during a planned fault's window
  bool counted = false;              // at least one second charged
  /// A node's NodeStatus sums the gaps of all its inputs but counts the samples of one
  /// (the mapper: three streams), so its loss is reported, not budgeted; the master's
  /// per-source counters are exact.
  bool check_lost = true;
};

/// The names the line gives: a source id's node, a status prefix's node.
struct NodeNames {
  std::map<std::uint32_t, std::string> of_source;
  std::map<std::string, std::string> of_prefix;

  static NodeNames of(const std::vector<std::unique_ptr<SupervisedNode>>& nodes);
  [[nodiscard]] std::string source(std::uint32_t id) const;
  [[nodiscard]] std::string prefix(const std::string& p) const;
};

class StatusLine {
 public:
  /// `excused(node)`: a fault's window covers that node's streams now.
  StatusLine(NodeNames names, std::function<bool(const std::string&)> excused);

  /// One second's line at `session_s`, from the monitor (locked by the caller) and the
  /// processes' memory; resets the monitor's per-second values. Returns the text line and
  /// keeps the JSON one.
  std::string tick(double session_s, Monitor& mon,
                   const std::vector<std::unique_ptr<SupervisedNode>>& nodes);

  [[nodiscard]] const std::map<std::string, StreamBudget>& streams() const { return streams_; }
  [[nodiscard]] const std::vector<nlohmann::json>& lines() const { return lines_; }

 private:
  std::string sources_part(Monitor& mon, nlohmann::json& jl, std::uint64_t& lost_total);
  std::string nodes_part(Monitor& mon, nlohmann::json& jl, std::uint64_t& lost_total);

  NodeNames names_;
  std::function<bool(const std::string&)> excused_;
  std::map<std::string, StreamBudget> streams_;
  std::map<std::uint32_t, common::msg::SourceState> prev_sources_;
  std::map<std::string, common::msg::NodeStatus> prev_nodes_;
  std::uint64_t prev_poses_ = 0;
  std::vector<nlohmann::json> lines_;
};

}  // namespace cdhd::system
