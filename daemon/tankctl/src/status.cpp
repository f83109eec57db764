// tankctl status: tankd's status object, as a summary for an operator or as
// JSON (--json).
#include <cmath>
#include <cstdio>
#include <memory>

#include "format.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

namespace {

// The controller's fault detection and estimate (status's `fault` object and
// `delta_hat_m_s`), in an operator's units; "-" when this tankd reports none.
std::string fault_estimate_text(const json& st) {
  const bool has_fault = st.contains("fault") && st["fault"].is_object();
  const bool has_delta = st.contains("delta_hat_m_s") && st["delta_hat_m_s"].is_number();
  if (!has_fault && !has_delta) return "- (this tankd reports none)";
  std::string out;
  if (has_fault) {
    const json& f = st["fault"];
    if (f.value("detected", false)) {
      out = "DETECTED since t = " + format_number("%.1f", number_or_nan(f, "since_s")) + " s: lost " +
            l_min_text(number_or_nan(f, "lost_flow_m3_s")) + ", apparent alpha " +
            format_number("%.2f", number_or_nan(f, "alpha_apparent"));
    } else {
      out = "none detected";
    }
  }
  if (has_delta) {
    // Rounded first, so that an estimate of -1e-9 m/s reads +0.000, not -0.000.
    double mm_s = std::round(st["delta_hat_m_s"].get<double>() * 1e6) / 1e3;
    if (mm_s == 0.0) mm_s = 0.0;
    out += (out.empty() ? "" : "; ") + std::string("estimate ") + format_number("%+.3f", mm_s) + " mm/s";
  }
  return out;
}

// `tankctl status` without --json: what an operator looks at first.
std::string status_summary(const json& st) {
  std::string o;
  auto row = [&o](const char* name, const std::string& value) {
    char head[16];
    std::snprintf(head, sizeof head, "%-10s", name);
    o += head;
    o += value;
    o += '\n';
  };
  auto str = [&st](const char* key) { return string_or_unknown(st, key); };
  auto count = [](const json& j, const char* key) { return format_number("%.0f", number_or_nan(j, key)); };
  row("state", state_text(st));
  row("mode", str("mode"));
  row("level", mm_text(number_or_nan(st, "level_m")) + "   setpoint " + mm_text(number_or_nan(st, "setpoint_m")));
  row("flow", l_min_text(number_or_nan(st, "flow_m3_s")));
  row("fault", fault_estimate_text(st));
  row("diagnosis", diagnosis_text(st));
  row("residuals", residuals_text(st));
  row("pump", pump_text(st));
  const json lat = st.value("latency_us", json::object());
  row("latency", "p50 " + count(lat, "p50") + " us, p99 " + count(lat, "p99") + " us, max " + count(lat, "max") +
                     " us (period " + count(st, "period_ms") + " ms)");
  row("overruns", count(st, "overruns") + " in " + count(st, "cycles") + " cycles");
  row("uptime", duration_text(number_or_nan(st, "uptime_s")));
  const bool rt = st.value("rt", false);
  row("rt", std::string(rt ? "yes" : "NO") + " (" + str("rt_detail") + ")");
  row("driver", str("driver"));
  if (st.contains("telemetry") && st["telemetry"].is_object()) {
    const json& t = st["telemetry"];
    row("telemetry", count(t, "clients") + " client(s), " + count(t, "lines_lost") + " line(s) lost");
  }
  row("config", str("config"));
  return o;
}

int run_status(const std::string& path, bool as_json) {
  const json resp = ipc::command(path, json{{"cmd", "status"}});
  const json st = resp.value("status", json::object());
  if (as_json) {
    std::printf("%s\n", st.dump(2).c_str());
  } else {
    std::fputs(status_summary(st).c_str(), stdout);
  }
  return sys::kExitOk;
}

}  // namespace

void add_status(CLI::App& app, Commands& out) {
  auto* status = app.add_subcommand("status", "Print tankd's status: state, mode, level, flow, diagnosis, pump, latency, uptime");
  auto as_json = std::make_shared<bool>(false);
  status->add_flag("--json", *as_json, "Print the status object as JSON instead");
  out.push_back({status, [as_json](const Sockets& s) { return run_status(s.control, *as_json); }});
}

}  // namespace tank::tankctl
