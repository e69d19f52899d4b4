#pragma once
// The one start-up layer every executable of the stack starts through (docs/architecture.md,
// "One start-up path"; docs/config.md, "Command line"): the command line (CLI11) with one
// option vocabulary, --version and --log-level on every binary, one exit-code table (printed
// in every --help), a mistyped option or subcommand answered with exit 2 and "did you mean",
// deprecated spellings that still work for one version with one warning each, config errors
// as exit 2 naming the field, other errors as exit 1, and the one summary writer.
// The DDS options (--domain, --profile, --stream-qos, CDHD_DOMAIN / CDHD_PROFILE) are added on
// top by common/dds_cli.hpp, the remote nodes' run loop by remote/node_app.hpp; the model tool
// and the drive simulator (no DDS) use this layer alone.
// Header-only over CLI11 and spdlog (the includer links CLI11 and nlohmann_json).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <exception>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cdhd/common/cli_checks.hpp"
#include "cdhd/common/config_error.hpp"
#include "cdhd/common/nearest_name.hpp"
#include "cdhd/common/summary_file.hpp"
#include "cdhd/common/version.hpp"

namespace cdhd::common {

/// The exit codes of every executable (docs/config.md, "Exit codes").
enum class Exit : int {
  kOk = 0,           // the run ended as asked (duration, signal, or the command's answer)
  kRuntime = 1,      // a runtime error (a device fault, a failed write, a lost bus, ...)
  kUsage = 2,        // a config or command-line error (the field or option is named)
  kPeerTimeout = 3,  // timed out waiting for peers (sources, a state answer, a topic)
  kBudget = 4,       // a budget (timing, loss) was missed, each named in the summary
  kRefused = 5,      // refused by a peer (e.g. a second master on the device)
};

[[nodiscard]] constexpr int code(Exit e) noexcept {
  return static_cast<int>(e);
}

/// The exit-code table, as every --help ends.
inline std::string exit_code_table() {
  return "Exit codes (every cdhd executable; docs/config.md):\n"
         "  0  ok: the run ended as asked (duration, SIGINT/SIGTERM, the command answered)\n"
         "  1  runtime error (a device FAULT, a failed write, an unexpected error)\n"
         "  2  config or command-line error (the field or option is named)\n"
         "  3  timed out waiting for peers\n"
         "  4  a budget was missed (named in the summary)\n"
         "  5  refused by a peer (e.g. another master on the device)\n";
}

/// --duration's one range for every executable: (0, kMaxDurationS] seconds of wall time.
inline constexpr double kMaxDurationS = 86400.0;

/// The name in `names` nearest to `word` by edit distance, when near enough to be what was
/// meant (at most 1 edit per 3 characters, at least 2, and fewer than `word` has; or `word`
/// a prefix of one name);
/// "" otherwise. Ties go to the first in `names`.
inline std::string nearest_name(std::string_view word, const std::vector<std::string>& names) {
  if (!word.empty()) {
    const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
    std::string near = nearest_within(word, names, std::min(limit, word.size() - 1));
    if (!near.empty()) return near;
  }
  std::string prefixed;
  for (const std::string& n : names) {
    if (word.size() >= 3 && n.starts_with(word)) {
      if (!prefixed.empty()) return {};  // ambiguous
      prefixed = n;
    }
  }
  return prefixed;
}

namespace detail {

/// The visible option names ("--duration", "-c") of `app` and of every subcommand that was
/// parsed under it; the names of the subcommands one can give there.
inline void collect_names(const CLI::App& app, std::vector<std::string>& options,
                          std::vector<std::string>& subcommands) {
  for (const CLI::Option* o : app.get_options()) {
    if (o->get_group().empty()) continue;  // hidden: the deprecated spellings
    for (const std::string& n : o->get_lnames()) options.push_back("--" + n);
    for (const std::string& n : o->get_snames()) options.push_back("-" + n);
  }
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (!s->get_name().empty()) subcommands.push_back(s->get_name());
  }
  for (const CLI::App* s : app.get_subcommands()) collect_names(*s, options, subcommands);
}

}  // namespace detail

/// "did you mean '--duration'?" for the first argument of `app`'s last parse that was not
/// expected, or "" when none is near a valid option or subcommand name.
inline std::string did_you_mean(const CLI::App& app, const std::vector<std::string>& unexpected) {
  std::vector<std::string> options, subcommands;
  detail::collect_names(app, options, subcommands);
  for (std::string word : unexpected) {
    const bool option = word.starts_with("-");
    if (const auto eq = word.find('='); option && eq != std::string::npos) word.resize(eq);
    // A valid name in the wrong place is not a typo: no suggestion of the same word.
    if (const std::string n = nearest_name(word, option ? options : subcommands);
        !n.empty() && n != word) {
      return "did you mean '" + n + "'?";
    }
  }
  return {};
}

/// One executable's start-up: construct it first in main, add the options, parse(), then
/// run() the body. Every executable gets --version and --log-level; the exit-code table ends
/// every --help.
class App {
 public:
  /// What a summary file that cannot be written does: an error line, the run's exit code
  /// unchanged (kLog), or an exception, hence "<name>: error: ..." and exit 1 (kFail).
  enum class OnWriteError { kLog, kFail };

  App(std::string name, std::string description) : name_(std::move(name)), cli_(description) {
    add_version_flag(cli_, name_);
    cli_.add_option("--log-level", log_level_, "log level: trace, debug, info, warn, error, off")
        ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
        ->capture_default_str();
    // The executable's own options (--log-level, ...) are accepted after a subcommand too
    // (`cdhd-topic topic hz T --log-level warn`): subcommands added later inherit this.
    cli_.fallthrough();
    // After the parse, before any subcommand's callback runs (cdhd-topic's commands run there).
    cli_.parse_complete_callback([this] {
      spdlog::set_level(spdlog::level::from_str(log_level_));
      for (const auto& hook : after_parse_) hook();
    });
  }
  App(const App&) = delete;
  App& operator=(const App&) = delete;
  virtual ~App() = default;

  [[nodiscard]] CLI::App& cli() noexcept { return cli_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] const std::string& summary_file() const noexcept { return summary_file_; }

  /// --duration S: seconds of wall time in (0, 86400]; without it, until SIGINT / SIGTERM.
  CLI::Option* add_duration(std::string_view what =
                                "stop after this many seconds of wall time "
                                "(default: until SIGINT/SIGTERM)") {
    return add_duration_to(cli_, duration_s_, what);
  }
  /// --duration on a subcommand (or with a variable of its own).
  static CLI::Option* add_duration_to(CLI::App& app, double& seconds, std::string_view what) {
    return app.add_option("--duration", seconds, std::string(what))
        ->check(finite_number("a finite number of seconds in (0, 86400]",
                              [](double v) { return v > 0.0 && v <= kMaxDurationS; }));
  }

  /// --summary-file PATH: the final summary as JSON (write_summary()).
  CLI::Option* add_summary_file(std::string_view what = "write the final summary as JSON here") {
    return cli_.add_option("--summary-file", summary_file_, std::string(what));
  }

  /// --duration and --summary-file.
  void add_run_options() {
    add_duration();
    add_summary_file();
  }

  /// A deprecated spelling `old_name` of the option `new_name`, storing into `target` (on the
  /// subcommand `where`, default the executable's command line): hidden from --help, and
  /// "<name>: <old> is deprecated: use <new>" once when given.
  template <typename T>
  CLI::Option* add_deprecated(const std::string& old_name, const std::string& new_name, T& target,
                              CLI::App* where = nullptr) {
    return (where != nullptr ? *where : cli_)
        .add_option(old_name, target, "deprecated: " + new_name)
        ->group("")
        ->each([this, old_name, new_name](const std::string&) { deprecated(old_name, new_name); });
  }
  /// A deprecated flag `old_name` that runs `set()` (e.g. --light-qos: --stream-qos light).
  CLI::Option* add_deprecated_flag(const std::string& old_name, const std::string& new_spelling,
                                   std::function<void()> set) {
    return cli_
        .add_flag_callback(
            old_name,
            [this, old_name, new_spelling, set = std::move(set)] {
              deprecated(old_name, new_spelling);
              set();
            },
            "deprecated: " + new_spelling)
        ->group("");
  }

  /// Says once "<name>: <old> is deprecated (removed in the next version): use <new>".
  void deprecated(const std::string& old_spelling, const std::string& new_spelling) {
    if (warned_.insert(old_spelling).second) {
      spdlog::warn("{}: {} is deprecated (removed in the next version): use {}", name_,
                   old_spelling, new_spelling);
    }
  }

  /// A check run after a successful parse, before the subcommands' callbacks (e.g. the
  /// environment's defaults); a ConfigError from it is exit 2.
  void after_parse(std::function<void()> hook) { after_parse_.push_back(std::move(hook)); }

  /// Parses the command line (and runs the subcommands' callbacks, CLI11's way). Returns -1
  /// to go on, or the exit code to return from main: 0 after --help / --version, 2 for a
  /// command-line error (CLI11's message, "did you mean" for a mistyped option or
  /// subcommand) or a ConfigError (an after_parse check, a subcommand's callback). Other
  /// exceptions of the callbacks propagate (run(): exit 1).
  int parse(int argc, const char* const* argv) {
    add_exit_codes_to_help(cli_);
    try {
      cli_.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      if (e.get_exit_code() == 0) return cli_.exit(e);  // --help, --version
      std::cerr << name_ << ": " << e.what() << "\n";
      if (const std::string hint = did_you_mean(cli_, cli_.remaining(true)); !hint.empty()) {
        std::cerr << name_ << ": " << hint << "\n";
      }
      std::cerr << "Run with --help for more information.\n";
      return code(Exit::kUsage);
    } catch (const ConfigError& e) {
      std::cerr << name_ << ": config error: " << e.what() << "\n";
      return code(Exit::kUsage);
    }
    return -1;
  }

  /// main's body after the parse: its exit code. A ConfigError is "<name>: config error:
  /// <field>: <reason>" on stderr and exit 2, any other exception "<name>: error: <what>" and
  /// exit 1.
  template <typename Body>
  int run(Body&& body) const {
    try {
      return std::forward<Body>(body)();
    } catch (const ConfigError& e) {
      std::cerr << name_ << ": config error: " << e.what() << "\n";
      return code(Exit::kUsage);
    } catch (const std::exception& e) {
      std::cerr << name_ << ": error: " << e.what() << "\n";
      return code(Exit::kRuntime);
    }
  }

  /// Writes `summary` to --summary-file when one was given (the version added). A file that
  /// cannot be written: kLog logs "<name>: cannot write the summary to <path>" and returns
  /// false; kFail throws.
  template <class JsonT>
  bool write_summary(const JsonT& summary, OnWriteError on_error = OnWriteError::kLog) const {
    if (summary_file_.empty() || write_summary_file(summary_file_, summary)) return true;
    if (on_error == OnWriteError::kFail) {
      throw Error(summary_file_, "cannot write the summary file");
    }
    spdlog::error("{}: cannot write the summary to {}", name_, summary_file_);
    return false;
  }

 private:
  static void add_exit_codes_to_help(CLI::App& app) {
    const std::string footer = app.get_footer();
    app.footer(footer + (footer.empty() ? "" : "\n") + "\n" + exit_code_table());
    for (CLI::App* s : app.get_subcommands([](CLI::App*) { return true; })) {
      add_exit_codes_to_help(*s);
    }
  }

  std::string name_;
  CLI::App cli_;
  std::string log_level_ = "info";
  double duration_s_ = 0.0;  // 0: --duration not given
  std::string summary_file_;
  std::set<std::string> warned_;
  std::vector<std::function<void()>> after_parse_;
};

}  // namespace cdhd::common
