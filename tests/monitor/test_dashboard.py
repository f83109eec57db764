#!/usr/bin/env python3
"""The dashboard in a real headless Chromium (Debian's chromium, chromium-driver,
python3-selenium), against tank-monitor beside tankd on the sim plant:
  - the page and dygraphs come from tank-monitor only (no other origin), with no
    console errors and nothing to click that writes;
  - the plotted level follows telemetry: the graph's last row is the level of
    the telemetry line of that cycle, within 1 mm, and it moves;
  - the state badge turns to sensor_timeout after an injected sensor silence,
    in that state's badge colour (config/names.json), and back to running; the
    legend lists every safety state;
  - the page survives a tankd restart: "tankd not running" while it is down,
    live again after;
  - a screenshot for the docs (docs/monitoring.md shows a copy of it).
Usage: test_dashboard.py BUILD_DIR SCREENSHOT.png
"""
import json
import re
import sys
import time
from pathlib import Path

from selenium import webdriver
from selenium.common.exceptions import WebDriverException
from selenium.webdriver.chrome.service import Service

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy.monitor import Monitor  # noqa: E402
from tankpy.paths import write_config  # noqa: E402
from tankpy.runner import check, log, main, workdir  # noqa: E402
from tankpy.tankd import Tankd  # noqa: E402
from tankpy.telemetry import Recorder  # noqa: E402
from tankpy.wait import wait_until  # noqa: E402

BUILD = Path(sys.argv[1]).resolve()
NAMES = json.loads((Path(__file__).resolve().parents[2] / "config" / "names.json").read_text(encoding="utf-8"))
BADGE = {s["name"]: s["badge_colour"] for s in NAMES["safety_states"]}


def same_colour(computed, hex_colour):
    """A computed style ('rgba(224, 123, 0, 1)' or 'rgb(224, 123, 0)') is '#e07b00'."""
    channels = [int(c) for c in re.findall(r"\d+", computed)[:3]]
    return channels == [int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)]
SHOT = Path(sys.argv[2]).resolve()
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage", "--window-size=1400,1050", "--hide-scrollbars"]


def browser(wd):
    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for f in CHROMIUM_FLAGS + [f"--user-data-dir={wd / 'chromium-profile'}"]:
        opts.add_argument(f)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service(executable_path="/usr/bin/chromedriver", log_path=str(wd / "chromedriver.log"))
    d = webdriver.Chrome(service=service, options=opts)
    d.set_page_load_timeout(30)
    d.set_script_timeout(10)
    return d


def test():
    wd = workdir("tank-mon-dash.")
    log(f"workdir {wd}")
    cfg = write_config(wd / "tankd.json", {"sim": {"sensor_noise_m": 0.0005}, "loop": {"lock_memory": False},
                                           "monitor": {"window_s": 90}})
    tankd = Tankd(BUILD / "daemon" / "tankd", cfg, wd / "run").start()
    rec = Recorder(tankd.telemetry_socket)
    rec.start()
    mon = Monitor(BUILD / "daemon" / "tank-monitor", cfg, wd / "run", wd / "monitor.log").start()
    d = browser(wd)
    js = d.execute_script
    try:
        d.get(mon.url + "/")
        wait_until(lambda: js("return window.tankDashboard && window.tankDashboard.samples > 20"), 20,
                   "the page receiving samples")
        check(js("return typeof Dygraph") == "function", "Dygraph not loaded from /dygraph.min.js")
        origins = js("return performance.getEntriesByType('resource').map(e => e.name)")
        check(origins and all(o.startswith(mon.url + "/") for o in origins), f"resources from elsewhere: {origins}")
        # Dygraphs makes a hidden roller <input> inside each plot (showRoller is off); nothing else may exist.
        controls = js("return [...document.querySelectorAll('form, button, input, select, textarea')]"
                      ".filter(e => !(e.closest('.plot') && e.offsetParent === null)).map(e => e.outerHTML)")
        check(not controls, f"the page has controls: {controls}")
        log(f"page live; resources all from {mon.url}: {sorted({o[len(mon.url):] for o in origins})}")

        # The plotted level follows telemetry (the graph's last row, matched by cycle time).
        lines = None
        levels = []
        for _ in range(4):
            p = wait_until(lambda: js("return window.tankDashboard.plottedLevel()"), 5, "the level graph drawn")
            t_ms, level_mm = p
            walls = sorted(rec.by_wall().items(), key=lambda kv: abs(kv[0] - t_ms / 1000))
            # A Date holds milliseconds; the lines are 10 ms apart at 100 Hz.
            check(walls and abs(walls[0][0] - t_ms / 1000) < 1.5e-3,
                  f"no telemetry line at the graph's last time {t_ms / 1000}")
            line = walls[0][1]
            check(abs(level_mm - line["level_m"] * 1000) <= 1.0,
                  f"plotted {level_mm} mm vs telemetry {line['level_m']} m")
            check(time.time() - t_ms / 1000 < 3.0, f"plotted sample {time.time() - t_ms / 1000:.1f} s old")
            levels.append(level_mm)
            time.sleep(2)
        check(max(levels) - min(levels) > 2.0, f"the plotted level did not move: {levels}")
        log(f"plotted level matches telemetry of the same cycle, within 1 mm, live: {[round(v, 1) for v in levels]}")

        # A leak under the config's law (active_ftc by default), then a sensor silence: the badge turns.
        tankd.command({"cmd": "inject_fault", "fault": {"type": "leak", "area_m2": 6e-6, "start_s": 0}})
        time.sleep(6)
        tankd.command({"cmd": "inject_fault", "fault": {"type": "sensor_silence", "start_s": 0, "end_s": 3}})
        wait_until(lambda: js("return window.tankDashboard.badge()") == "sensor_timeout", 10,
                   "the badge showing sensor_timeout")
        badge = d.find_element("id", "state")
        check("state-sensor_timeout" in badge.get_attribute("class"), "badge class")
        colour = badge.value_of_css_property("background-color")
        check(same_colour(colour, BADGE["sensor_timeout"]), f"badge colour {colour}, expected {BADGE['sensor_timeout']}")
        legend = d.find_element("id", "timeline-legend").text
        check(all(n in legend for n in BADGE), f"the legend lists every safety state: {legend!r}")
        log("badge: sensor_timeout")
        wait_until(lambda: js("return window.tankDashboard.badge()") == "running", 20, "the badge back to running")
        log("badge: running again")
        time.sleep(6)

        # tankd restarts: the page says so, and comes back by itself.
        tankd.stop()
        wait_until(lambda: js("return window.tankDashboard.badge()") == "tankd not running", 10,
                   "the badge showing 'tankd not running'")
        log(f"tankd stopped: badge 'tankd not running' ({js('return window.tankDashboard.reason')})")
        time.sleep(5)
        before = js("return window.tankDashboard.samples")
        restart = time.time()
        tankd.start()
        wait_until(lambda: js("return window.tankDashboard.badge()") == "running", 20,
                   "the badge back to running after the restart")
        wait_until(lambda: js("return window.tankDashboard.samples") > before + 20, 10, "new samples after the restart")
        check(js("return window.tankDashboard.latest.wall_s") > restart, "no sample of the new tankd")
        check(js("return window.tankDashboard.opens") == 1, "the event stream was reopened (it should not need to)")
        log("tankd restarted: the page is live again without a reload")
        time.sleep(12)

        errors = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
        check(not errors, f"browser console errors: {errors}")
        SHOT.parent.mkdir(parents=True, exist_ok=True)
        check(d.save_screenshot(str(SHOT)), "screenshot failed")
        check(SHOT.stat().st_size > 20000 and SHOT.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG")
        log(f"screenshot {SHOT} ({SHOT.stat().st_size} bytes)")
    except WebDriverException as e:
        raise SystemExit(f"test_dashboard: FAIL: WebDriver: {e}")
    finally:
        d.quit()
        rec.close()
    mon.stop()
    tankd.stop()


if __name__ == "__main__":
    main(test)
