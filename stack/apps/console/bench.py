"""`decision-nav bench console`: the console in a real browser on a simulated stack, and how fast STOP stops.

`SimStack` runs the stack of `decision-nav run --robot sim` in this process (camera, localization,
planner and supervisor on the campus world in real time, on an authenticated hub) with a policy that
drives straight ahead (`ForwardPolicy`: what is measured is the console and the supervisor, not the
controller). `ConsoleDrive` serves the console on it (an operator's login) and opens it in headless
Chromium (`stack.apps.console.browser`): it clicks a place and "Go here", waits for the robot's marker to
move, and clicks STOP the way a person does. `BusWatch` records the supervisor's state and `cmd/safe`
with their stamps, which gives the STOP latency: from the click (wall clock, this process) to the stamp
of the first zero `cmd/safe` of the e-stop. The browser test (tests/stack/apps/console/test_console_browser.py)
asserts the causal chain with these pieces; the benchmark repeats STOP, release, drive and reports the
latencies against the 0.5 s target, and can write the screenshot of the README.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from stack.runtime import messages as m
from stack.runtime.bus import Bus, BusConfig, free_endpoint

log = logging.getLogger(__name__)
STOP_TARGET_S = 0.5
DEFAULT_START = "COM1 Lobby"
DEFAULT_GOAL = "Vision Lab"


class ForwardPolicy:
    """A stand-in controller: straight ahead at `velocity` m/s in every mode (the console is under test)."""

    def __init__(self, velocity: float = 0.4) -> None:
        self.velocity = velocity

    def reset(self) -> None:
        pass

    def step(self, image, mode):
        return SimpleNamespace(velocity=self.velocity, yaw_rate=0.0)


@dataclass
class SimStack:
    """A running sim stack: the hub's `bus`, its `endpoint`, `comps` (map, backend...) and `nodes`."""

    bus: Bus
    endpoint: str
    comps: Any
    nodes: dict
    credentials: Any

    def client_config(self, role: str = "operator") -> BusConfig:
        """A client login of `role` to this stack's hub (as `decision-nav goto` / `console` log in)."""
        from stack.runtime.busauth import BusAuth

        return BusConfig(mode="client", connect=(self.endpoint,),
                         auth=BusAuth(self.credentials, self.credentials.choose(None, role)))


@contextlib.contextmanager
def sim_stack(robot: str = "console", start: str = DEFAULT_START, policy: Any = None, rate_hz: float = 10.0,
              map_path: str | None = None) -> Iterator[SimStack]:
    """The stack of `decision-nav run --robot sim` in this process, authenticated (the credentials of
    `$DECISION_NAV_CREDENTIALS` or the default file), with `policy` (default `ForwardPolicy`) as its controller."""
    from stack.runtime.busauth import BusAuth
    from stack.runtime.compose import controller_config
    from stack.runtime.credentials import load_credentials
    from stack.runtime.launch import RunConfig, build, check_logins, close_nodes, start_nodes
    from stack.runtime.nodes.controller import ControllerCore, ControllerNode

    creds = load_credentials()
    ep = free_endpoint()
    cfg = RunConfig(robot="sim", name=robot, start=start, map_path=map_path, rate_hz=rate_hz,
                    bus=BusConfig(listen=(ep,), auth=BusAuth(creds, creds.choose(None, "robot"), serve=True)))
    check_logins(cfg)
    nodes = ("supervisor", "camera", "localization", "planner")
    comps = build(cfg, nodes)
    try:
        with Bus.open(cfg.bus, robot, "launcher") as bus:
            started = start_nodes(bus, comps, nodes, cfg)
            try:
                core = ControllerCore(policy or ForwardPolicy(), controller_config(cfg))
                started["controller"] = ControllerNode(bus, core).start()
                yield SimStack(bus, ep, comps, started, creds)
            finally:
                close_nodes(started)
    finally:
        comps.close()


@dataclass
class BusWatch:
    """The supervisor's states and gated commands as they arrive: (receipt wall time, message)."""

    states: list = field(default_factory=list)
    safe: list = field(default_factory=list)
    truth: list = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def attach(self, bus: Bus) -> BusWatch:
        def keep(where):
            def add(msg) -> None:
                with self.lock:
                    where.append((time.time(), msg))
            return add
        bus.subscribe(bus.keys.supervisor_state, m.SupervisorState, keep(self.states), max_age_s=None)
        bus.subscribe(bus.keys.cmd_safe, m.SafeCommand, keep(self.safe), max_age_s=None)
        bus.subscribe(bus.keys.sim_truth, m.PoseEstimate, keep(self.truth), max_age_s=None)
        return self

    def moving(self) -> bool:
        """The latest gated command is a motion."""
        with self.lock:
            return bool(self.safe) and (self.safe[-1][1].velocity != 0.0 or self.safe[-1][1].yaw_rate != 0.0)

    def state(self) -> str | None:
        with self.lock:
            return self.states[-1][1].state if self.states else None

    def stop_after(self, t_click: float) -> dict | None:
        """The e-stop that followed a click at `t_click`: the first `estop` state stamped after it and the
        first zero `cmd/safe` stamped at or after that state (None until both have arrived):
        `{"state", "reason", "state_latency_s", "zero_latency_s", "zero_stamp"}`."""
        with self.lock:
            state = next((s for _, s in self.states if s.stamp >= t_click and s.state == "estop"), None)
            if state is None:
                return None
            zero = next((c for _, c in self.safe if c.stamp >= state.stamp and c.velocity == 0.0 and c.yaw_rate == 0.0),
                        None)
        if zero is None:
            return None
        return {"state": state.state, "reason": state.reason, "state_stamp": state.stamp,
                "state_latency_s": state.stamp - t_click, "zero_latency_s": zero.stamp - t_click,
                "zero_stamp": zero.stamp}

    def safe_between(self, t0: float, t1: float) -> list[m.SafeCommand]:
        with self.lock:
            return [c for _, c in self.safe if t0 <= c.stamp <= t1]

    def truth_between(self, t0: float, t1: float) -> list[m.PoseEstimate]:
        with self.lock:
            return [p for _, p in self.truth if t0 <= p.stamp <= t1]


class ConsoleDrive:
    """The console on a `SimStack`, opened in headless Chromium: the clicks a person makes."""

    def __init__(self, stack: SimStack, page, console) -> None:
        self.stack, self.page, self.console = stack, page, console

    def open(self, limit_s: float = 120.0) -> dict:
        """Load the page; wait until the map is drawn and the first live state arrived; what the page shows."""
        self.page.navigate(self.console.url)
        self.page.wait_for("window.decisionConsole && decisionConsole.ready && decisionConsole.state !== null "
                           "&& decisionConsole.state.supervisor !== null", limit_s, what="the page's map and state")
        return self.page.evaluate("""(() => {
            const c = document.getElementById('map'), g = c.getContext('2d');
            const px = g.getImageData(0, 0, c.width, c.height).data;
            let inked = 0;
            for (let i = 0; i < px.length; i += 4 * 7) if (px[i + 3] > 0) inked++;
            return {features: decisionConsole.features.length, inked: inked, sampled: px.length / 28,
                    levels: document.querySelectorAll('#levels button').length,
                    robot: document.getElementById('robot').textContent};
        })()""")

    def click_place(self, label: str) -> dict:
        """Click a place on the map and then the popup's "Go here"; the goto reply the page got."""
        where = self.page.evaluate(f"decisionConsole.placeScreen({_js(label)})")
        if where is None:
            raise AssertionError(f"the page has no place {label!r}")
        self.page.click(where["x"], where["y"])
        self.page.wait_for("!document.getElementById('popup').hidden", 30, what="the place's popup")
        name = self.page.evaluate("document.getElementById('popup-name').textContent")
        self.page.evaluate("decisionConsole.lastGoto = null")
        self.page.click(*self.page.center_of("#popup-go"))
        reply = self.page.wait_for("decisionConsole.lastGoto", 60, what="the goto reply")
        return {"popup": name, **reply}

    def robot_xy(self) -> tuple[float, float] | None:
        """The robot's marker (the pose estimate) as the page has it, in map metres."""
        p = self.page.evaluate("decisionConsole.state && decisionConsole.state.pose")
        return None if not p else (p["x"], p["y"])

    def click_stop(self) -> float:
        """Click STOP; the wall-clock time of the click (taken just before the mouse press)."""
        x, y = self.page.center_of("#stop")
        self.page.send("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
        t = time.time()
        self.page.send("Input.dispatchMouseEvent", type="mousePressed", x=x, y=y, button="left", clickCount=1)
        self.page.send("Input.dispatchMouseEvent", type="mouseReleased", x=x, y=y, button="left", clickCount=1)
        return t

    def click(self, selector: str) -> None:
        self.page.click(*self.page.center_of(selector))


def _js(value: str) -> str:
    import json

    return json.dumps(value)


def _wait(cond, limit_s: float, what: str, period_s: float = 0.05):
    deadline = time.monotonic() + limit_s
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"still waiting after {limit_s:g} s for {what}")
        time.sleep(period_s)


def run_bench(stops: int = 5, goal: str = DEFAULT_GOAL, start: str = DEFAULT_START,
              screenshot: str | Path | None = None) -> dict:
    """STOP `stops` times through the browser while the simulated robot drives; the latencies (s)."""
    from stack.apps.console.browser import Chromium
    from stack.apps.console.config import ConsoleConfig
    from stack.apps.console.server import ConsoleServer

    t_start = time.monotonic()
    with sim_stack(start=start) as st, Bus.open(st.client_config("operator"), st.bus.keys.robot, "bench") as watch_bus:
        watch = BusWatch().attach(watch_bus)
        with Bus.open(st.client_config("operator"), st.bus.keys.robot, "console") as cbus, \
                ConsoleServer(ConsoleConfig(port=0, robot=st.bus.keys.robot), cbus, st.comps.campus_map) as console, \
                Chromium() as page:
            drive = ConsoleDrive(st, page, console)
            shown = drive.open()
            reply = drive.click_place(goal)
            if not reply.get("ok"):
                raise RuntimeError(f"goto {goal} refused: {reply.get('error')}")
            latencies, states, browser, bus = [], [], [], []
            for i in range(stops):
                _wait(watch.moving, 120, "the robot to drive")
                time.sleep(1.0)
                if i == 0 and screenshot is not None:
                    if not page.evaluate("document.getElementById('follow').checked"):
                        drive.click("#follow")  # the search left the destination's level on view: show the robot's
                    time.sleep(1.0)
                    page.screenshot(screenshot)
                t_click = drive.click_stop()
                stop = _wait(lambda t=t_click: watch.stop_after(t), 60, "the e-stop's zero command")
                latencies.append(stop["zero_latency_s"])
                states.append(stop["state_latency_s"])
                sent = _wait(lambda t=t_click: next((s for s, what, _ in console.link.requests  # (once answered)
                                                     if what == "estop" and s >= t), None), 60, "the console's request")
                browser.append(sent - t_click)  # the click's way to the console's request, and from there to the zero
                bus.append(stop["zero_stamp"] - sent)
                drive.click("#release")
                _wait(lambda: watch.state() not in (None, "estop"), 60, "the release")
    lat = sorted(latencies)

    def p50(xs: list) -> float | None:
        return sorted(xs)[len(xs) // 2] if xs else None
    return {"stops": stops, "goal": goal, "start": start, "target_s": STOP_TARGET_S,
            "stop_to_zero_cmd_s": latencies, "stop_to_estop_state_s": states,
            "click_to_console_request_s": browser, "console_request_to_zero_cmd_s": bus,
            "p50_s": p50(lat), "max_s": lat[-1], "p50_click_to_console_request_s": p50(browser),
            "p50_console_request_to_zero_cmd_s": p50(bus), "within_target": sum(x < STOP_TARGET_S for x in lat),
            "page": shown, "load_avg_1m": os.getloadavg()[0], "cpus": os.cpu_count(),
            "cpu_limit_cores": cpu_limit_cores(),
            "wall_s": time.monotonic() - t_start}


def cpu_limit_cores() -> float | None:
    """The CPU quota of this process's cgroup in cores (cgroup v1 `cpu.cfs_quota_us` or v2 `cpu.max`), None
    when there is none: a benchmark run under a cap says so in its result."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        _, controllers, path = line.split(":", 2)
        try:
            if "cpu" in controllers.split(","):
                base = Path("/sys/fs/cgroup") / controllers / path.lstrip("/")
                if not base.is_dir():
                    base = Path("/sys/fs/cgroup/cpu") / path.lstrip("/")
                quota = int((base / "cpu.cfs_quota_us").read_text())
                period = int((base / "cpu.cfs_period_us").read_text())
                return quota / period if quota > 0 and period > 0 else None
            if controllers == "":
                quota, period = (Path("/sys/fs/cgroup") / path.lstrip("/") / "cpu.max").read_text().split()
                return None if quota == "max" else int(quota) / int(period)
        except (OSError, ValueError):
            continue
    return None


def format_result(r: dict) -> str:
    split = ""
    if r.get("p50_click_to_console_request_s") is not None:
        split = (f" (p50 {r['p50_click_to_console_request_s'] * 1000:.0f} ms click -> the console's request, "
                 f"{r['p50_console_request_to_zero_cmd_s'] * 1000:.0f} ms request -> zero)")
    return (f"console STOP, {r['stops']} clicks in headless Chromium while the simulated robot drove: click -> zero "
            f"cmd/safe p50 {r['p50_s'] * 1000:.0f} ms, max {r['max_s'] * 1000:.0f} ms{split}; {r['within_target']} of "
            f"{r['stops']} within {r['target_s']:g} s (load average {r['load_avg_1m']:.1f}, {r['cpus']} CPUs"
            + (f", capped at {r['cpu_limit_cores']:.2f} of a core)" if r.get("cpu_limit_cores") else ")"))
