// `cdhd model`: IPK, statics and tension distribution for one pose (and wrench), or DPK for
// one set of cable lengths, printed as JSON. `cdhd demo`: a pose sweep.
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdhd/device/model.hpp"
#include "commands.hpp"
#include "parse.hpp"

namespace cdhd::tool {
namespace {

using namespace cdhd::device;
constexpr double kDeg = std::numbers::pi / 180.0;
int g_exit_code = 0;

class Json {
 public:
  explicit Json(std::ostream& os) : os_(os) { os_ << std::setprecision(12); }
  Json& key(const std::string& k) {
    sep();
    os_ << '"' << k << "\": ";
    fresh_ = true;
    return *this;
  }
  Json& num(double v) {
    sep();
    if (std::isfinite(v)) os_ << v;
    else os_ << "null";
    return *this;
  }
  Json& str(const std::string& v) {
    sep();
    os_ << '"' << v << '"';
    return *this;
  }
  Json& boolean(bool v) {
    sep();
    os_ << (v ? "true" : "false");
    return *this;
  }
  template <typename V>
  Json& vec(const V& v) {
    open('[');
    for (Eigen::Index i = 0; i < v.size(); ++i) num(v[i]);
    return close(']');
  }
  Json& open(char c) {
    sep();
    os_ << c;
    fresh_ = true;
    return *this;
  }
  Json& close(char c) {
    os_ << c;
    fresh_ = false;
    return *this;
  }

 private:
  void sep() {
    if (!fresh_) os_ << ", ";
    fresh_ = false;
  }
  std::ostream& os_;
  bool fresh_ = true;
};

void write_geometry(Json& j, const Geometry& g) {
  j.key("geometry").open('{');
  j.key("name").str(g.spec().name);
  j.key("frame_points_mm").open('[');
  for (int i = 0; i < 8; ++i) j.vec(g.anchor(i));
  j.close(']');
  const auto& p = g.spec().passive;
  j.key("passive_mm").open('{');
  j.key("l9").num(p.l9).key("l11").num(p.l11).key("l13").num(p.l13);
  j.key("l14").num(p.l14).key("l16").num(p.l16).key("l17").num(p.l17);
  j.close('}');
  j.key("finger_radius_mm").num(g.m()).key("half_handle_h_mm").num(g.h());
  j.key("t_min_N").num(g.t_min()).key("t_max_N").num(g.t_max());
  j.close('}');
}

Vec7 pose_from_user(const std::vector<double>& v) {
  Vec7 p;
  for (int i = 0; i < 7; ++i) p[i] = i < 3 ? v[i] : v[i] * kDeg;
  return p;
}

Vec7 pose_to_user(const Vec7& p) {
  Vec7 v = p;
  v.tail<4>() /= kDeg;
  return v;
}

struct ModelArgs {
  std::string config = shipped_config("default.yaml");
  std::string pose, wrench = "0,0,0,0,0,0,0", lengths, guess, definition = "whole-hand";
};

int run_model(const ModelArgs& a) {
  const Geometry g = load_geometry(a.config);
  const WrenchDefinition def =
      a.definition == "paper" ? WrenchDefinition::kPaper : WrenchDefinition::kWholeHand;
  std::ostringstream os;
  Json j(os);
  j.open('{');
  write_geometry(j, g);
  j.key("wrench_definition").str(a.definition);
  int code = 0;
  if (!a.lengths.empty()) {
    const auto v = parse_numbers(a.lengths, 8, "--lengths");
    const Vec8 q = Eigen::Map<const Vec8>(v.data());
    DpkResult r;
    DpkOptions opt;
    opt.wrench = def;
    const Status s = a.guess.empty()
                         ? dpk_cold(g, q, opt, r)
                         : dpk(g, q, pose_from_user(parse_numbers(a.guess, 7, "--guess")), opt, r);
    j.key("lengths_mm").vec(q);
    j.key("dpk").open('{');
    j.key("status").str(to_string(s)).key("start").str(a.guess.empty() ? "cold" : "warm");
    j.key("pose_mm_deg").vec(pose_to_user(r.p));
    j.key("converged").boolean(r.converged).key("iterations").num(r.iterations);
    j.key("residual_mm").num(r.residual);
    j.close('}');
    code = s == Status::kOk ? 0 : 2;
  } else {
    const Vec7 p = pose_from_user(parse_numbers(a.pose, 7, "--pose"));
    const auto fv = parse_numbers(a.wrench, 7, "--wrench");
    const Vec7 f = Eigen::Map<const Vec7>(fv.data());
    StaticsData d;
    const Status s = statics(g, p, def, d);
    j.key("pose_mm_deg").vec(pose_to_user(p));
    j.key("status").str(to_string(s));
    if (s == Status::kOk || s == Status::kSingular) {
      j.key("lengths_mm").vec(d.kin.q);
      j.key("points_mm").open('{');
      for (int i = 0; i < 6; ++i) j.key("C" + std::to_string(i + 1)).vec(d.kin.world.col(i));
      j.close('}');
      j.key("t0").vec(d.ns.t0).key("margin").num(d.ns.margin);
      j.key("inside_full_workspace").boolean(d.ns.inside);
      j.key("wrench_N_Nmm").vec(f);
      Tensions t;
      const Status st = distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t);
      j.key("tension_status").str(to_string(st));
      if (st == Status::kOk) {
        j.key("tensions_N").vec(t.t).key("force_scale").num(t.scale);
        Vec17 target = Vec17::Zero();
        target.head<7>() = f;
        j.key("residual_unscaled").num((d.at * t.t - target).norm());
        j.key("residual_scaled").num(t.residual);
        j.key("rendered_wrench").vec((d.at * t.t).head<7>());
        // What the hand actually feels (force and moment on handle + fingers together).
        Mat17x18 whole;
        wrench_matrix(g, d.kin, d.a_so, WrenchDefinition::kWholeHand, whole);
        j.key("rendered_whole_hand_wrench").vec((whole * t.t).head<7>());
      } else {
        code = 2;
      }
    } else {
      code = 2;
    }
  }
  j.close('}');
  std::cout << os.str() << "\n";
  return code;
}

int run_demo(const std::string& config, int steps) {
  const Geometry g = load_geometry(config);
  std::cout << "design " << g.spec().name << ": sweep along x and the roll about the handle\n";
  std::cout << std::fixed << std::setprecision(2);
  Vec7 f;
  f << 2.0, 0.0, -1.0, 0.0, 0.0, 50.0, 100.0;  // N, N*mm: a light push and a pinch
  for (int i = 0; i <= steps; ++i) {
    const double u = -1.0 + 2.0 * i / steps;
    Vec7 p = centre_pose(g);
    p[0] += 80.0 * u;
    p[5] = 10.0 * kDeg * u;
    StaticsData d;
    Tensions t;
    const Status s = statics(g, p, WrenchDefinition::kWholeHand, d);
    const Status st = s == Status::kOk ? distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t) : s;
    std::cout << "x=" << std::setw(7) << p[0] << " thz=" << std::setw(6) << p[5] / kDeg
              << " q=[";
    for (int k = 0; k < 8; ++k) std::cout << (k ? " " : "") << d.kin.q[k];
    std::cout << "] margin=" << std::setprecision(3) << d.ns.margin << std::setprecision(2);
    if (st == Status::kOk) {
      const Vec7 rendered = (d.at * t.t).head<7>();
      std::cout << " t=[" << t.t.minCoeff() << ".." << t.t.maxCoeff() << "] N scale=" << t.scale
                << " rendered=[";
      for (int k = 0; k < 7; ++k) std::cout << (k ? " " : "") << rendered[k];
      std::cout << "]\n";
    } else {
      std::cout << " tensions: " << to_string(st) << "\n";
    }
  }
  return 0;
}

}  // namespace

int exit_code() { return g_exit_code; }
void set_exit_code(int code) { g_exit_code = code; }

void add_model_command(CLI::App& app) {
  auto args = std::make_shared<ModelArgs>();
  auto* cmd = app.add_subcommand("model", "IPK/statics/tensions for a pose, or DPK for lengths (JSON)");
  cmd->add_option("-c,--config", args->config, "device config (YAML)")->check(CLI::ExistingFile);
  auto* pose = cmd->add_option("-p,--pose", args->pose, "pose x,y,z (mm), θx,θy,θz (deg, rotation vector), ρ (deg)");
  cmd->add_option("-w,--wrench", args->wrench, "wrench Fx,Fy,Fz (N), Mx,My,Mz (N*mm), τρ (N*mm)");
  auto* lengths = cmd->add_option("-q,--lengths", args->lengths, "eight cable lengths (mm): solve the DPK");
  cmd->add_option("-g,--guess", args->guess, "DPK warm start pose (as --pose); cold start without it");
  cmd->add_option("--wrench-def", args->definition, "wrench definition")
      ->check(CLI::IsMember({"whole-hand", "paper"}));
  pose->excludes(lengths);
  cmd->callback([args] {
    if (args->pose.empty() && args->lengths.empty())
      throw CLI::ValidationError("model", "give --pose or --lengths");
    set_exit_code(run_model(*args));
  });

  auto demo = std::make_shared<std::pair<std::string, int>>(shipped_config("default.yaml"), 8);
  auto* d = app.add_subcommand("demo", "model demo: a pose sweep printing lengths, tensions and the rendered wrench");
  d->add_option("-c,--config", demo->first, "device config (YAML)")->check(CLI::ExistingFile);
  d->add_option("-n,--steps", demo->second, "sweep steps")->check(CLI::Range(1, 10000));
  d->callback([demo] { set_exit_code(run_demo(demo->first, demo->second)); });
}

}  // namespace cdhd::tool
