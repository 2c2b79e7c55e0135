"""crane serve's page in a real browser: headless Chromium over the DevTools protocol.

    python tools/serve_check.py --crane target/release/crane --artefacts DIR

Starts `crane serve experiments/operator.toml` on a free loopback port and checks, with the
crane's state read back from the server (`/state`), not from the page:

- the drive page (the printed address with its #token) loads with no console error, no
  uncaught exception and no Content-Security-Policy violation, connects and drives; its 3D
  canvas is not blank;
- a jog key (ArrowRight held for 2 s) moves the simulated trolley along x, and its release
  brings it to rest;
- the sway-suppression switch changes the measured swing after a release: full stick along y
  (ArrowUp) for 2 s and released, the swing from 3 to 7 s after the release (the shaped brake
  takes v/a + T = 2.6 s on the lab rig), under 0.3 deg with the switch on and over 1 deg off
  (after the page's reset button);
- a gamepad (the Gamepad API, its `getGamepads` stood in for by the page's script) jogs too;
- a click in the top view sends the crane to that point (automatic mode) and it arrives;
- a second page (the watch address, no token) sees the same state and cannot move the crane;
- closing both pages ends their streams (the server reports each page left, closed by the
  page, and counts no watcher) while the server keeps running; SIGINT then stops it with
  exit 0.

Screenshots go to the artefacts directory. The DevTools client is tools/browser_check.py's
(websocket-client; why: see there). Exit status 0 when every check passes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from browser_check import Checks, Page, start_chromium, variance  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
KEYS = {"ArrowRight": 39, "ArrowLeft": 37, "ArrowUp": 38, "ArrowDown": 40}


class Server:
    """`crane serve` on a free port, its standard error collected."""

    def __init__(self, crane: str, file: Path):
        self.proc = subprocess.Popen(
            [crane, "serve", str(file), "--listen", "127.0.0.1:0"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        self.watch = self.drive = ""
        assert self.proc.stdout is not None and self.proc.stderr is not None
        for _ in range(6):
            line = self.proc.stdout.readline().strip()
            if line.startswith("watch: "):
                self.watch = line.split(" ", 1)[1]
            elif line.startswith("drive: "):
                self.drive = line.split(" ", 1)[1]
            elif line.startswith("Ctrl-C") or not line:
                break
        if not (self.watch and self.drive):
            raise RuntimeError(f"crane serve printed no addresses: {self.proc.stderr.read()}")
        self.stderr: list[str] = []
        threading.Thread(target=lambda: self.stderr.extend(iter(self.proc.stderr.readline, "")), daemon=True).start()
        threading.Thread(target=lambda: [None for _ in iter(self.proc.stdout.readline, "")], daemon=True).start()

    def state(self) -> dict:
        with urllib.request.urlopen(self.watch + "state", timeout=5) as r:
            return json.load(r)

    def wait(self, what, timeout: float = 20.0, every: float = 0.05) -> dict:
        end = time.time() + timeout
        while True:
            s = self.state()
            if what(s) or time.time() > end:
                return s
            time.sleep(every)

    def swing_over(self, seconds: float) -> float:
        """Largest |θ| [deg] in /state over the next `seconds`."""
        worst, end = 0.0, time.time() + seconds
        while time.time() < end:
            s = self.state()
            worst = max(worst, abs(s["swing"][0]), abs(s["swing"][1]))
            time.sleep(0.04)
        return worst * 180 / 3.141592653589793


def key(page: Page, kind: str, name: str) -> None:
    code = KEYS[name]
    page.call("Input.dispatchKeyEvent", type=kind, key=name, code=name, windowsVirtualKeyCode=code, nativeVirtualKeyCode=code)


def hold(page: Page, name: str, seconds: float) -> None:
    key(page, "keyDown", name)
    time.sleep(seconds)
    key(page, "keyUp", name)


def click(page: Page, x: float, y: float) -> None:
    for kind in ("mousePressed", "mouseReleased"):
        page.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)


def click_element(page: Page, selector: str) -> None:
    r = page.eval(f"(() => {{ const r = document.querySelector({selector!r}).getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; }})()")
    click(page, r[0], r[1])


def front(page: Page) -> None:
    """The page in front and focused, as the page an operator drives from is."""
    page.call("Page.bringToFront")
    page.call("Emulation.setFocusEmulationEnabled", enabled=True)


def open_live(page: Page, url: str, role: str, timeout: float = 30.0) -> None:
    front(page)
    page.call("Page.navigate", url=url)
    end = time.time() + timeout
    while time.time() < end:
        try:
            if page.eval(f"!!(window.craneServe && craneServe.connected && craneServe.role === {role!r} && craneServe.states > 5)"):
                return
        except RuntimeError:
            pass
        time.sleep(0.2)
    raise RuntimeError(f"{url}: the page never connected as {role}; errors: {page.errors}")


def at_rest(s: dict) -> bool:
    return s["zone"] in ("idle", "dwell") and max(abs(s["swing"][0]), abs(s["swing"][1])) < 0.002


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crane", default=str(ROOT / "target/release/crane"))
    ap.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    ap.add_argument("--artefacts", default=os.environ.get("CRANE_BROWSER_ARTEFACTS", str(ROOT / "target/browser-artefacts")))
    a = ap.parse_args()
    art = Path(a.artefacts)
    art.mkdir(parents=True, exist_ok=True)
    c = Checks()
    server = Server(a.crane, ROOT / "experiments/operator.toml")
    with tempfile.TemporaryDirectory(prefix="crane-serve-browser-") as tmp:
        proc, ws_url = start_chromium(a.chromium, Path(tmp) / "profile")
        devtools = "http://" + ws_url.split("/")[2]
        try:
            page = Page(ws_url)
            page.call("Emulation.setDeviceMetricsOverride", width=1400, height=900, deviceScaleFactor=1, mobile=False)
            open_live(page, server.drive, "drive")
            time.sleep(0.5)
            c.check(not page.errors, f"drive page: loads and connects with no console error {page.errors or ''}")
            rect = page.eval("(() => { const r = document.querySelector('#scene canvas').getBoundingClientRect(); return {x: r.x, y: r.y, width: r.width, height: r.height}; })()")
            var, levels = variance(page.screenshot(art / "serve-scene.png", rect))
            c.check(var > 20 and levels > 20, f"drive page: the 3D canvas is not blank (grey variance {var:.0f}, {levels} levels)")
            page.screenshot(art / "serve-start.png")
            print(f"     the 3D view renders in {page.eval('craneServe.frameMs'):.1f} ms a frame (SwiftShader)", flush=True)

            # A jog key moves the simulated trolley.
            x0 = server.state()["trolley"][0]
            hold(page, "ArrowRight", 2.0)
            s = server.wait(lambda s: s["stick"] == [0.0, 0.0, 0.0])
            moved = s["trolley"][0] - x0
            c.check(moved > 0.05, f"ArrowRight held 2 s moved the simulated trolley {moved * 1e3:.0f} mm along x (server's state)")
            page.screenshot(art / "serve-jog.png")
            s = server.wait(at_rest, timeout=15)
            c.check(at_rest(s) and abs(s["trolley"][0] - x0) > 0.05, f"released, it comes to rest at x = {s['trolley'][0]:.3f} m")

            # The sway-suppression switch, on then off: the swing after a release.
            residual = {}
            for on in (True, False):
                click_element(page, "#reset")
                server.wait(lambda s: s["t"] < 1.0, timeout=5)
                checked = page.eval("document.getElementById('suppression').checked")
                if checked != on:
                    click_element(page, "#suppression")
                s = server.wait(lambda s, on=on: s["suppression"] == on and s["t"] > 0.5, timeout=5)
                c.check(s["suppression"] == on, f"the switch turned sway suppression {'on' if on else 'off'} (server's state)")
                front(page)
                page.eval("document.activeElement && document.activeElement.blur()")
                hold(page, "ArrowUp", 2.0)
                server.wait(lambda s: s["stick"] == [0.0, 0.0, 0.0])
                time.sleep(3.0)
                residual[on] = server.swing_over(4.0)
                page.screenshot(art / f"serve-release-suppression-{'on' if on else 'off'}.png")
            c.check(
                residual[False] > 1.0 and residual[True] < 0.3,
                f"after a release at full stick, 3-7 s on: swing {residual[True]:.2f} deg with suppression, {residual[False]:.2f} deg without",
            )
            click_element(page, "#reset")
            server.wait(lambda s: s["t"] < 1.0, timeout=5)
            if not page.eval("document.getElementById('suppression').checked"):
                click_element(page, "#suppression")
            server.wait(lambda s: s["suppression"] and s["t"] > 1.0, timeout=5)

            # A gamepad's left stick up (the Gamepad API) drives y.
            y0 = server.state()["trolley"][1]
            page.eval("window.__pads = navigator.getGamepads; navigator.getGamepads = () => [{connected: true, axes: [0, -1, 0, 0], buttons: []}]; true")
            time.sleep(1.5)
            page.eval("navigator.getGamepads = window.__pads; true")
            s = server.wait(lambda s: s["stick"] == [0.0, 0.0, 0.0])
            c.check(s["trolley"][1] - y0 > 0.02, f"a gamepad's stick up for 1.5 s moved y by {(s['trolley'][1] - y0) * 1e3:.0f} mm")
            server.wait(at_rest, timeout=15)

            # A click in the top view: the planner moves the crane there.
            target = (0.45, 0.25)
            p = page.eval(f"craneServe.topPoint({target[0]}, {target[1]})")
            click(page, p[0], p[1])
            s = server.wait(lambda s: s["mode"] == "auto", timeout=3)
            aimed = s.get("target") or [float("nan")] * 2
            c.check(s["mode"] == "auto" and max(abs(aimed[0] - target[0]), abs(aimed[1] - target[1])) < 0.01,
                    f"a click in the top view at {target} m starts an automatic move to {aimed}")
            time.sleep(1.0)
            page.screenshot(art / "serve-auto.png")
            s = server.wait(lambda s: s["mode"] == "manual", timeout=20)
            off = max(abs(s["trolley"][0] - aimed[0]), abs(s["trolley"][1] - aimed[1]))
            c.check(s["mode"] == "manual" and off < 2e-3, f"it arrives {off * 1e3:.2f} mm from the clicked point and hands back to the stick")
            c.check(not page.errors, f"drive page: no console error after the interaction {page.errors or ''}")

            # A second page watches the same crane and cannot move it.
            req = urllib.request.Request(devtools + "/json/new?" + urllib.parse.quote(server.watch, safe=""), method="PUT")
            with urllib.request.urlopen(req) as r:
                second = json.load(r)
            page2 = Page(second["webSocketDebuggerUrl"])
            page2.call("Emulation.setDeviceMetricsOverride", width=1400, height=900, deviceScaleFactor=1, mobile=False)
            open_live(page2, server.watch, "watch")
            s = server.state()
            c.check(s["watchers"] == 2 and s["driven"], f"the server counts {s['watchers']} pages, one driving")
            # At rest, so that the pages' and the server's latest states hold the same position.
            for name, p in (("first", page), ("second", page2)):
                front(p)
                time.sleep(0.5)
                seen, now = p.eval("craneServe.state"), server.state()
                off = max(abs(seen["trolley"][i] - now["trolley"][i]) for i in range(2))
                c.check(off < 1e-4 and abs(seen["t"] - now["t"]) < 0.5,
                        f"the {name} page shows the server's state: t {seen['t']:.2f} / {now['t']:.2f} s, trolley off by {off * 1e3:.3f} mm")
            x0 = server.state()["trolley"][0]
            front(page2)
            hold(page2, "ArrowLeft", 1.0)
            time.sleep(0.5)
            c.check(abs(server.state()["trolley"][0] - x0) < 1e-4, "the watching page's jog key moves nothing")
            page2.screenshot(art / "serve-watcher.png")
            c.check(not page2.errors, f"watch page: no console error {page2.errors or ''}")

            # Closing the pages ends their streams; the server goes on.
            for target_id in [t["id"] for t in json.load(urllib.request.urlopen(devtools + "/json/list")) if t["type"] == "page"]:
                urllib.request.urlopen(devtools + "/json/close/" + target_id).read()
            s = server.wait(lambda s: s["watchers"] == 0, timeout=5)
            left = [l for l in server.stderr if "left (closed by the page)" in l]
            c.check(s["watchers"] == 0 and len(left) >= 2, f"closing the pages ends their streams: {s['watchers']} watchers, {len(left)} 'left (closed by the page)'")
            t0 = server.state()["t"]
            time.sleep(0.5)
            c.check(server.proc.poll() is None and server.state()["t"] > t0, "the server keeps running with no page")
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    server.proc.send_signal(signal.SIGINT)
    try:
        code = server.proc.wait(10)
    except subprocess.TimeoutExpired:
        server.proc.kill()
        code = None
    c.check(code == 0, f"SIGINT stops crane serve with exit 0 (got {code})")
    errors = [l for l in server.stderr if "refused" in l or "error" in l.lower()]
    c.check(not errors, f"crane serve's standard error has no refusal or error {errors or ''}")
    (art / "serve-stderr.txt").write_text("".join(server.stderr))
    print(f"screenshots in {art}")
    if c.failed:
        print(f"{len(c.failed)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
