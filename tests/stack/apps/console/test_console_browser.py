"""The console in a real headless browser (Debian's Chromium, DevTools protocol) on a simulated stack.

The page loads and draws the map; clicking "Vision Lab" and "Go here" sends the goal and the robot's
marker moves; STOP stops the robot through the supervisor's e-stop. No deadline is asserted (a loaded
machine may take its time): the test checks the causal chain (the click, the console's e-stop request,
the supervisor's `estop` state naming the operator, only zero commands after it, the simulated robot
standing still once its last command's end time has passed; the same STOP with the page's JavaScript
disabled) and records the click-to-zero latency
(`record_property`, and the log); the 0.5 s figure is `decision-nav bench console`'s
(results/bench/console.json). Without Chromium it skips, except in CI (`CI` set), where it fails.
"""

from __future__ import annotations

import logging
import math
import os
import time

import pytest

from stack.apps.console.browser import Chromium, find_chromium
from stack.runtime.bus import Bus

log = logging.getLogger(__name__)
LIMIT_S = 180.0
"""Hang guard of each wait (a loaded 2-core machine runs the simulator, the stack and a browser)."""


@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        msg = "no Chromium (apt-get install chromium; .ci/system-deps installs it)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return path


def test_console_in_chromium_goto_moves_the_robot_and_stop_stops_it(chromium, wait_until, record_property):
    from stack.apps.console.bench import BusWatch, ConsoleDrive, sim_stack
    from stack.apps.console.config import ConsoleConfig
    from stack.apps.console.server import ConsoleServer

    with sim_stack(robot="browserbot", start="COM1 Lobby") as st, \
            Bus.open(st.client_config("operator"), "browserbot", "watch") as watch_bus, \
            Bus.open(st.client_config("operator"), "browserbot", "console") as console_bus, \
            ConsoleServer(ConsoleConfig(port=0, robot="browserbot"), console_bus, st.comps.campus_map) as console, \
            Chromium(binary=chromium, timeout_s=LIMIT_S) as page:
        watch = BusWatch().attach(watch_bus)
        drive = ConsoleDrive(st, page, console)

        # the page loads and shows the map
        shown = drive.open(LIMIT_S)
        assert shown["features"] > 50 and shown["levels"] == 2 and shown["robot"] == "robot browserbot", shown
        assert shown["inked"] > 0.05 * shown["sampled"], f"the map canvas is nearly blank: {shown}"

        # clicking a place sends goto, and the robot's marker moves
        wait_until(drive.robot_xy, LIMIT_S, "the robot's pose on the page")
        x0, y0 = drive.robot_xy()
        reply = drive.click_place("Vision Lab")
        assert reply["popup"] == "Vision Lab (COM1-02-15)" and reply["ok"] and reply["destination"] == "Vision Lab"
        status = st.bus.query(st.bus.keys.status, timeout_s=30)
        assert status["route"]["destination"] == "Vision Lab" and status["route"]["planned"]
        wait_until(lambda: page.evaluate("decisionConsole.route && decisionConsole.route.destination === 'Vision Lab' "
                                         "&& decisionConsole.route.path.length > 1"), LIMIT_S, "the route on the page")

        def moved() -> bool:
            xy = drive.robot_xy()
            return xy is not None and math.hypot(xy[0] - x0, xy[1] - y0) > 0.5
        wait_until(moved, LIMIT_S, lambda: f"the robot's marker to move 0.5 m from {x0:.1f}, {y0:.1f} ({drive.robot_xy()})")
        wait_until(watch.moving, LIMIT_S, "a moving command at the robot")

        # the place labels drawn overlap none other, the destination's among them; "follow robot" shows the
        # robot's level again (picking the place on the map had shown the destination's, L2)
        labels = page.evaluate("decisionConsole.labels")
        assert any(b["text"].startswith("Vision Lab") for b in labels) and len(labels) > 3, labels
        overlaps = [(a["text"], b["text"]) for i, a in enumerate(labels) for b in labels[i + 1:]
                    if a["l"] < b["r"] and b["l"] < a["r"] and a["t"] < b["b"] and b["t"] < a["b"]]
        assert not overlaps, overlaps
        assert page.evaluate("decisionConsole.level") == 2 and not page.evaluate("document.getElementById('follow').checked")
        drive.click("#follow")
        wait_until(lambda: page.evaluate("decisionConsole.level") == page.evaluate("decisionConsole.state.pose.level"),
                   LIMIT_S, "the robot's level on view once following it")

        # STOP: the supervisor's e-stop, asked by the operator's console, zero commands from then on
        t_click = drive.click_stop()
        stop = wait_until(lambda: watch.stop_after(t_click), LIMIT_S, "the e-stop after the click")
        request = wait_until(lambda: next((r for t, what, r in console.link.requests if what == "estop" and t >= t_click),
                                          None), LIMIT_S, "the console's e-stop request to be answered")
        assert request["ok"] and request["state"] == "estop", request
        assert "operator" in stop["reason"], stop
        wait_until(lambda: page.evaluate("decisionConsole.lastStop && decisionConsole.lastStop.ok"), LIMIT_S,
                   "the page's STOP reply")
        settle = stop["state_stamp"] + 0.6  # the robot's last motion command ends by then (its end time)
        wait_until(lambda: watch.truth_between(settle + 1.0, math.inf), LIMIT_S, "true poses after the stop")
        after = watch.safe_between(stop["state_stamp"], math.inf)
        assert after and all(c.velocity == 0.0 and c.yaw_rate == 0.0 for c in after), after[:5]
        still = watch.truth_between(settle, math.inf)
        drift = max(math.hypot(p.x - still[0].x, p.y - still[0].y) for p in still)
        assert drift < 0.01, f"the robot moved {drift:.3f} m after its last command ended"  # (the sim's lag: mm)
        assert watch.state() == "estop"
        latency = stop["zero_latency_s"]
        record_property("stop_click_to_zero_cmd_s", round(latency, 4))
        log.warning("console STOP: click -> zero cmd/safe %.3f s (estop state %.3f s); 0.5 s target: bench console",
                    latency, stop["state_latency_s"])

        # the operator releases the e-stop from the page; the robot drives again
        drive.click("#release")
        wait_until(lambda: watch.state() not in (None, "estop"), LIMIT_S, "the release")
        wait_until(watch.moving, LIMIT_S, "the robot to drive after the release")

        # STOP without the page's JavaScript: the plain form posts to the supervisor's e-stop all the same
        x, y = page.center_of("#stop")
        page.send("Emulation.setScriptExecutionDisabled", value=True)
        page.navigate(console.url)
        page.wait_for("document.readyState === 'complete' && !!document.getElementById('stop') && "
                      "document.getElementById('robot').textContent === 'robot -'", LIMIT_S,
                      what="the page loaded without its script (the robot's name never filled in)")
        t_click = time.time()
        page.click(x, y)
        stop = wait_until(lambda: watch.stop_after(t_click), LIMIT_S, "the e-stop of the form posted without JavaScript")
        assert "operator" in stop["reason"] and watch.state() == "estop", stop
        page.wait_for("document.body.innerText.includes('STOP sent: supervisor estop')", LIMIT_S,
                      what="the server's answer to the form")
