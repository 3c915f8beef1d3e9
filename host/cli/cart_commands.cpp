// `soi cart status|drive|enable|disable|estop|rearm|run|events`: the cart daemon's control API
// (proto/soi/v1/cart.proto) from the command line, for scripts, tests and the demo.
#include <google/protobuf/util/json_util.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "soi/cart/api/api_client.hpp"

namespace soi::cli {
namespace {

namespace pb = ::soi::v1::cart;
using Clock = std::chrono::steady_clock;

constexpr const char* kCommand = "cart";  // Fail's prefix: "soi cart: ..."

struct CartOptions {
  std::string socket = "/run/soi-cartd/api.sock";
  bool json = false;
};

std::unique_ptr<cart::api::ApiClient> ConnectOrFail(const CartOptions& o) {
  auto c = cart::api::ApiClient::Connect(o.socket, "soi-cli");
  if (!c.ok()) Fail(kCommand, kExitCannotOpen, c.status().ToString());
  return std::move(*c);
}

pb::Reply CallOrFail(cart::api::ApiClient& c, pb::Request req) {
  auto r = c.Call(std::move(req));
  if (!r.ok()) Fail(kCommand, kExitOutputError, r.status().message());
  return *r;
}

void AcquireOrFail(cart::api::ApiClient& c, bool force) {
  pb::Request req;
  req.mutable_acquire_control()->set_force(force);
  CallOrFail(c, req);
}

std::string Json(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

void PrintStatus(const pb::Status& s, bool json) {
  if (json) {
    std::printf("%s", Json(s).c_str());
    return;
  }
  std::printf("time        %.3f s\n", static_cast<double>(s.time_ns()) * 1e-9);
  std::printf("pose        x %.3f m  y %.3f m  heading %.1f deg  (%s, sigma %.3f m)\n",
              s.pose().x(), s.pose().y(), s.pose().theta() * 180 / M_PI,
              pb::PoseSource_Name(s.pose_source()).c_str(),
              s.pose().covariance_size() == 9
                  ? std::sqrt(std::max(0.0, s.pose().covariance(0) + s.pose().covariance(4)))
                  : 0.0);
  std::printf("fiducials   %d seen, %u predicted, tracking %.1f ms\n", s.visible_fiducials_size(),
              s.predicted_fiducials(), s.tracking_ms());
  if (!s.no_fix_reason().empty()) std::printf("no fix      %s\n", s.no_fix_reason().c_str());
  std::printf("safety      %s (%s)\n", pb::SafetyState_Name(s.safety()).c_str(),
              s.stop_reason().c_str());
  std::printf("run         %s %s: %u/%u rows%s%s\n", pb::RunState_Name(s.run()).c_str(),
              s.run_name().c_str(), s.rows_done(), s.rows_total(),
              s.run_end_reason().empty() ? "" : ", ", s.run_end_reason().c_str());
  std::printf("capture     %lu captured, %lu written\n",
              static_cast<unsigned long>(s.capture().captured()),
              static_cast<unsigned long>(s.capture().written()));
  std::printf("drive       battery %.1f V, faults L 0x%x R 0x%x %s\n", s.battery_volts(),
              s.drive_faults_left(), s.drive_faults_right(), s.drive_fault().c_str());
  std::printf("control     %s\n",
              s.control_holder().empty() ? "(nobody)" : s.control_holder().c_str());
}

// Prints progress until the run ends: exit 0 when done, kExitOutputError when it stopped or
// paused (the reason is printed).
void WaitForRun(cart::api::ApiClient& c) {
  for (;;) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    auto st = c.GetStatus();
    if (!st.ok()) Fail(kCommand, kExitOutputError, st.status().message());
    std::printf("\r%s: %u/%u rows, %lu frames   ", pb::RunState_Name(st->run()).c_str(),
                st->rows_done(), st->rows_total(),
                static_cast<unsigned long>(st->capture().written()));
    std::fflush(stdout);
    if (st->run() == pb::RUN_STATE_DONE) {
      std::printf("\n%s\n", st->run_end_reason().c_str());
      return;
    }
    if (st->run() == pb::RUN_STATE_STOPPED || st->run() == pb::RUN_STATE_PAUSED) {
      std::printf(
          "\n%s: %s\n", st->run() == pb::RUN_STATE_PAUSED ? "paused" : "stopped",
          (st->run() == pb::RUN_STATE_PAUSED ? st->stop_reason() : st->run_end_reason()).c_str());
      throw CLI::RuntimeError(kExitOutputError);
    }
  }
}

}  // namespace

void RegisterCartCommands(CLI::App& app) {
  auto o = std::make_shared<CartOptions>();
  CLI::App* cart = app.add_subcommand("cart", "talk to a running soi-cartd (status, teleop, runs)");
  cart->require_subcommand(1);
  cart->add_option("--socket", o->socket, "the daemon's API socket (api.socket in its config)");
  cart->add_flag("--json", o->json, "print replies as protobuf JSON");

  cart->add_subcommand("status", "print the cart's status")->callback([o] {
    auto c = ConnectOrFail(*o);
    auto s = c->GetStatus();
    if (!s.ok()) Fail(kCommand, kExitOutputError, s.status().message());
    PrintStatus(*s, o->json);
  });

  auto simple = [&](const char* name, const char* help, auto fill, bool needs_control) {
    cart->add_subcommand(name, help)->callback([o, fill, needs_control] {
      auto c = ConnectOrFail(*o);
      if (needs_control) AcquireOrFail(*c, false);
      pb::Request req;
      fill(req);
      CallOrFail(*c, req);
    });
  };
  simple(
      "enable", "enable the drive (after a re-arm, too)",
      [](pb::Request& r) { r.mutable_enable(); }, true);
  simple(
      "disable", "disable the drive", [](pb::Request& r) { r.mutable_disable(); }, false);
  simple(
      "rearm", "clear a latched e-stop or fault", [](pb::Request& r) { r.mutable_rearm(); }, true);
  auto estop_reason = std::make_shared<std::string>();
  CLI::App* estop = cart->add_subcommand("estop", "emergency stop (any client may)");
  estop->add_option("reason", *estop_reason, "why, for the log");
  estop->callback([o, estop_reason] {
    auto c = ConnectOrFail(*o);
    pb::Request req;
    req.mutable_estop()->set_reason(*estop_reason);
    CallOrFail(*c, req);
  });

  struct DriveArgs {
    double v = 0, w = 0, seconds = 1, hz = 20;
  };
  auto d = std::make_shared<DriveArgs>();
  CLI::App* drive =
      cart->add_subcommand("drive", "teleop: drive for a while with the deadman held");
  drive->add_option("--linear", d->v, "m/s")->default_val(0.0);
  drive->add_option("--angular", d->w, "rad/s")->default_val(0.0);
  drive->add_option("--for", d->seconds, "seconds")->default_val(1.0);
  drive->add_option("--rate", d->hz, "commands per second")->default_val(20.0);
  drive->callback([o, d] {
    auto c = ConnectOrFail(*o);
    AcquireOrFail(*c, false);
    const auto end = Clock::now() + std::chrono::duration<double>(d->seconds);
    std::uint64_t seq = 1;
    for (auto next = Clock::now(); next < end; next += std::chrono::duration_cast<Clock::duration>(
                                                   std::chrono::duration<double>(1.0 / d->hz))) {
      pb::Request req;
      pb::Drive* dr = req.mutable_drive();
      dr->set_sequence(seq++);
      dr->set_linear_m_s(d->v);
      dr->set_angular_rad_s(d->w);
      dr->set_deadman(true);
      CallOrFail(*c, req);
      std::this_thread::sleep_until(next);
    }
    // Letting go of the deadman stops the cart at once.
    pb::Request stop;
    stop.mutable_drive()->set_sequence(seq);
    stop.mutable_drive()->set_deadman(false);
    CallOrFail(*c, stop);
  });

  struct RunArgs {
    std::string name;
    double spacing = 0, speed = 0;
    bool resume = false, wait = false;
    std::vector<std::vector<double>> dense_boxes;
    double dense_spacing = 0.05;
  };
  auto r = std::make_shared<RunArgs>();
  CLI::App* run = cart->add_subcommand("run", "automated zigzag capture runs");
  run->require_subcommand(1);
  CLI::App* start = run->add_subcommand("start", "plan and start a run (enables the drive)");
  start->add_option("--name", r->name, "the run's folder under the daemon's data_dir");
  start->add_option("--spacing", r->spacing, "row spacing, metres (default: the config's)");
  start->add_option("--speed", r->speed, "m/s (default: the config's)");
  start->add_flag("--resume", r->resume, "continue the named run from its last covered row");
  start->add_flag("--wait", r->wait, "wait until the run ends, printing progress");
  start
      ->add_option("--dense-box", r->dense_boxes,
                   "X0,Y0,X1,Y1: a box covered again at --dense-spacing after the whole region "
                   "(repeatable)")
      ->delimiter(',')
      ->expected(4)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  start->add_option("--dense-spacing", r->dense_spacing, "row spacing in the dense boxes, metres")
      ->check(CLI::Range(0.005, 5.0));
  start->callback([o, r] {
    auto c = ConnectOrFail(*o);
    AcquireOrFail(*c, false);
    pb::Request en;
    en.mutable_enable();
    CallOrFail(*c, en);
    pb::Request req;
    pb::StartRun* s = req.mutable_start_run();
    s->set_run_name(r->name);
    s->set_resume(r->resume);
    s->mutable_zigzag()->set_row_spacing_m(r->spacing);
    s->mutable_zigzag()->set_speed_m_s(r->speed);
    for (std::size_t i = 0; i < r->dense_boxes.size(); ++i) {
      const std::vector<double>& b = r->dense_boxes[i];
      pb::DenseArea* a = s->mutable_zigzag()->add_dense_areas();
      a->set_name("box " + std::to_string(i));
      a->set_row_spacing_m(r->dense_spacing);
      for (double v : {b[0], b[1], b[2], b[1], b[2], b[3], b[0], b[3]}) a->add_xy(v);
    }
    CallOrFail(*c, req);
    if (r->wait) WaitForRun(*c);
  });
  run->add_subcommand("wait", "wait until the run is done, stopped or paused")->callback([o] {
    auto c = ConnectOrFail(*o);
    WaitForRun(*c);
  });
  auto run_cmd = [&](const char* name, const char* help, auto fill) {
    run->add_subcommand(name, help)->callback([o, fill] {
      auto c = ConnectOrFail(*o);
      AcquireOrFail(*c, false);
      pb::Request req;
      fill(req);
      CallOrFail(*c, req);
    });
  };
  run_cmd("stop", "end the run (progress is kept for --resume)",
          [](pb::Request& q) { q.mutable_stop_run(); });
  run_cmd("pause", "pause the run", [](pb::Request& q) { q.mutable_pause_run(); });
  run_cmd("resume", "resume a paused run", [](pb::Request& q) { q.mutable_resume_run(); });

  cart->add_subcommand("events", "print the daemon's recent events")->callback([o] {
    auto c = ConnectOrFail(*o);
    pb::Request req;
    req.mutable_get_events();
    const pb::Reply rep = CallOrFail(*c, req);
    for (const pb::Event& e : rep.events().events()) {
      std::printf("%8.3f  %-8s %-20s %s\n", static_cast<double>(e.time_ns()) * 1e-9,
                  pb::EventKind_Name(e.kind()).c_str() + 11, e.what().c_str(), e.detail().c_str());
    }
  });
}

}  // namespace soi::cli
