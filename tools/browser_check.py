"""view.html in a real browser: headless Chromium driven over the DevTools protocol.

    python tools/browser_check.py --crane target/release/crane --artefacts DIR

Runs the fast experiment (`crane run --view`) and a three-method comparison (`crane compare
--view`) into a scratch directory, opens each page from file:// and checks:

- it loads with no console error, no uncaught exception and no error in the browser's log
  (a Content-Security-Policy violation lands there);
- the 3D canvas is not blank (a screenshot of it has pixel variance);
- `craneView.setTime(t)` and a click on the time slider put the trolley where log.csv has it
  at that time (read back from the page), and the load where the log's state puts it;
- the comparison's scene holds one load per method.

Screenshots go to the artefacts directory. The driver is this script over `websocket-client`
(one small pure-Python package) rather than a Rust client crate: the protocol calls used are a
handful, and the test stays out of the workspace's build (no async runtime or a second
Chromium download compiled into `cargo test`). Exit status 0 when every check passes.
"""

from __future__ import annotations

import argparse
import base64
import csv
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request
import zlib
from pathlib import Path

import websocket  # websocket-client

ROOT = Path(__file__).resolve().parent.parent


class Page:
    """One page target over the DevTools protocol, collecting console errors as they come."""

    def __init__(self, ws_url: str):
        self.ws = websocket.create_connection(ws_url, timeout=60, suppress_origin=True)
        self.next_id = 0
        self.errors: list[str] = []
        for domain in ("Runtime", "Log", "Page"):
            self.call(f"{domain}.enable")

    def _event(self, msg: dict) -> None:
        method, p = msg.get("method"), msg.get("params", {})
        if method == "Runtime.exceptionThrown":
            d = p["exceptionDetails"]
            self.errors.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
        elif method == "Runtime.consoleAPICalled" and p["type"] in ("error", "assert"):
            self.errors.append("console: " + " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
        elif method == "Log.entryAdded" and p["entry"]["level"] == "error":
            self.errors.append("log: " + p["entry"]["text"])

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        me = self.next_id
        self.ws.send(json.dumps({"id": me, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == me:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self._event(msg)

    def eval(self, expr: str):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def open(self, url: str, timeout: float = 30.0) -> None:
        self.call("Page.navigate", url=url)
        end = time.time() + timeout
        while time.time() < end:
            try:
                if self.eval("!!(window.craneView && window.craneView.ready)"):
                    return
            except RuntimeError:
                pass
            time.sleep(0.2)
        raise RuntimeError(f"{url}: craneView.ready never became true; errors: {self.errors}")

    def screenshot(self, path: Path, clip: dict | None = None) -> bytes:
        params = {"format": "png"}
        if clip:
            params["clip"] = dict(clip, scale=1)
        png = base64.b64decode(self.call("Page.captureScreenshot", **params)["data"])
        path.write_bytes(png)
        return png


def png_pixels(png: bytes) -> tuple[int, int, int, list[bytearray]]:
    """Width, height, channels and rows of an 8-bit RGB or RGBA PNG (what Chromium writes)."""
    i, idat, w, h, ch = 8, b"", 0, 0, 3
    while i < len(png):
        n = struct.unpack(">I", png[i : i + 4])[0]
        kind, body = png[i + 4 : i + 8], png[i + 8 : i + 8 + n]
        if kind == b"IHDR":
            w, h = struct.unpack(">II", body[:8])
            ch = {2: 3, 6: 4}[body[9]]
        elif kind == b"IDAT":
            idat += body
        i += 12 + n
    raw, stride, rows, prev, k = zlib.decompress(idat), w * ch, [], bytearray(w * ch), 0
    for _ in range(h):
        f, line = raw[k], bytearray(raw[k + 1 : k + 1 + stride])
        k += 1 + stride
        for x in range(stride):
            a = line[x - ch] if x >= ch else 0
            b = prev[x]
            c = prev[x - ch] if x >= ch else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, ch, rows


def variance(png: bytes) -> tuple[float, int]:
    """Grey-level variance of the picture and its number of distinct grey levels."""
    w, h, ch, rows = png_pixels(png)
    vals = [sum(r[x * ch : x * ch + 3]) / 3 for r in rows[::2] for x in range(0, w, 2)]
    m = sum(vals) / len(vals)
    return sum((v - m) ** 2 for v in vals) / len(vals), len({int(v) for v in vals})


def read_log(path: Path) -> list[dict[str, float]]:
    with path.open() as f:
        return [{k: float(v) for k, v in row.items() if k in ("t", "x", "y", "l", "theta_x", "theta_y")} for row in csv.DictReader(f)]


def load_position(r: dict[str, float]) -> tuple[float, float, float]:
    """crane_model::State::load_position."""
    l, tx, ty = r["l"], r["theta_x"], r["theta_y"]
    return (r["x"] + l * math.sin(tx) * math.cos(ty), r["y"] + l * math.sin(ty), -l * math.cos(tx) * math.cos(ty))


def log_at(log: list[dict[str, float]], t: float) -> dict[str, float]:
    """The log linearly interpolated at t (as the page does between two samples)."""
    for a, b in zip(log, log[1:]):
        if a["t"] <= t <= b["t"]:
            f = (t - a["t"]) / (b["t"] - a["t"])
            return {k: a[k] + f * (b[k] - a[k]) for k in a}
    return log[-1] if t > log[-1]["t"] else log[0]


class Checks:
    def __init__(self) -> None:
        self.failed: list[str] = []

    def check(self, ok: bool, what: str) -> None:
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            self.failed.append(what)


def start_chromium(binary: str, profile: Path) -> tuple[subprocess.Popen, str]:
    args = [
        binary, "--headless=new", "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader", "--no-first-run", "--no-default-browser-check", "--hide-scrollbars",
        "--window-size=1400,900", f"--user-data-dir={profile}", "--remote-debugging-port=0", "about:blank",
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    port_file = profile / "DevToolsActivePort"
    for _ in range(300):
        if port_file.exists() and port_file.read_text().strip():
            port = port_file.read_text().split()[0]
            break
        if proc.poll() is not None:
            raise RuntimeError(f"{binary} exited with {proc.returncode}")
        time.sleep(0.1)
    else:
        raise RuntimeError("Chromium wrote no DevToolsActivePort")
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
        targets = json.load(r)
    page = next(t for t in targets if t["type"] == "page")
    return proc, page["webSocketDebuggerUrl"]


def check_page(page: Page, c: Checks, html: Path, art: Path, name: str) -> None:
    page.errors.clear()
    page.open(html.as_uri())
    time.sleep(0.5)
    c.check(not page.errors, f"{name}: loads from file:// with no console error {page.errors or ''}")
    rect = page.eval("(() => { const r = document.querySelector('#scene canvas').getBoundingClientRect(); return {x: r.x, y: r.y, width: r.width, height: r.height}; })()")
    page.screenshot(art / f"{name}-page.png")
    shot = page.screenshot(art / f"{name}-scene.png", rect)
    var, levels = variance(shot)
    c.check(var > 20 and levels > 20, f"{name}: the 3D canvas is not blank (grey variance {var:.0f}, {levels} levels)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crane", default=str(ROOT / "target/release/crane"))
    ap.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    ap.add_argument("--artefacts", default=os.environ.get("CRANE_BROWSER_ARTEFACTS", str(ROOT / "target/browser-artefacts")))
    a = ap.parse_args()
    art = Path(a.artefacts)
    art.mkdir(parents=True, exist_ok=True)
    c = Checks()
    with tempfile.TemporaryDirectory(prefix="crane-browser-") as tmp:
        tmp = Path(tmp)
        fast = ROOT / "experiments/fast.toml"
        run = subprocess.run([a.crane, "run", str(fast), "--method", "zvd-damped", "--out", str(tmp / "run"), "--view"], capture_output=True, text=True)
        c.check(run.returncode == 0, f"crane run --view exits 0 {run.stderr[-500:] if run.returncode else ''}")
        methods = ["III", "zvd-damped", "zvd"]
        cmp_ = subprocess.run([a.crane, "compare", str(fast), "--methods", ",".join(methods), "--out", str(tmp / "cmp"), "--view", "--quiet"], capture_output=True, text=True)
        c.check(cmp_.returncode == 0, f"crane compare --view exits 0 {cmp_.stderr[-500:] if cmp_.returncode else ''}")
        for p in (tmp / "run/view.html", tmp / "cmp/view.html"):
            print(f"     {p.relative_to(tmp)}: {p.stat().st_size / 1e6:.2f} MB")
        proc, ws = start_chromium(a.chromium, tmp / "profile")
        try:
            page = Page(ws)
            page.call("Emulation.setDeviceMetricsOverride", width=1400, height=900, deviceScaleFactor=1, mobile=False)
            # One run.
            check_page(page, c, tmp / "run/view.html", art, "run")
            log = read_log(tmp / "run/log.csv")
            for i in (0, 731, 2350, 4000, len(log) - 1):
                row = log[i]
                s = page.eval(f"craneView.setTime({row['t']!r})")
                dx, dy = s["trolley"]["x"] - row["x"], s["trolley"]["y"] - row["y"]
                lx, ly, lz = load_position(row)
                dl = max(abs(s["load"]["x"] - lx), abs(s["load"]["y"] - ly), abs(s["load"]["z"] - lz))
                c.check(
                    abs(s["t"] - row["t"]) < 1e-9 and max(abs(dx), abs(dy)) <= 1e-5 and dl <= 5e-5,
                    f"run: setTime({row['t']:.2f}) puts the trolley at the log's ({row['x']:.5f}, {row['y']:.5f}) m "
                    f"(off by {max(abs(dx), abs(dy)) * 1e3:.4f} mm), the load within {dl * 1e3:.4f} mm",
                )
            page.screenshot(art / "run-t-end.png")
            # A click on the slider at 40 % of its width: the page's time, and the log there.
            r = page.eval("(() => { const r = document.getElementById('slider').getBoundingClientRect(); return {x: r.x, y: r.y, w: r.width, h: r.height}; })()")
            x, y = r["x"] + 0.4 * r["w"], r["y"] + r["h"] / 2
            for kind in ("mousePressed", "mouseReleased"):
                page.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
            time.sleep(0.2)
            s = page.eval("craneView.state()")
            want = log_at(log, s["t"])
            off = max(abs(s["trolley"]["x"] - want["x"]), abs(s["trolley"]["y"] - want["y"]))
            span = log[-1]["t"] - log[0]["t"]
            c.check(
                abs(s["t"] - 0.4 * span) < 0.05 * span and off <= 2e-5,
                f"run: a click on the slider at 40 % goes to t = {s['t']:.2f} s, the trolley at the log's position there (off by {off * 1e3:.4f} mm)",
            )
            page.screenshot(art / "run-slider.png")
            c.check(not page.errors, f"run: no console error after the interaction {page.errors or ''}")
            # The comparison.
            check_page(page, c, tmp / "cmp/view.html", art, "compare")
            loads = page.eval("craneView.loads()")
            c.check(sorted(loads) == sorted(methods), f"compare: one load per method in the scene: {loads}")
            s = page.eval("craneView.setTime(4.0)")
            ok = True
            for run_ in s["runs"]:
                row = next(r for r in read_log(tmp / "cmp" / run_["method"] / "log.csv") if abs(r["t"] - 4.0) < 1e-9)
                ok &= max(abs(run_["trolley"]["x"] - row["x"]), abs(run_["trolley"]["y"] - row["y"])) <= 1e-5
            c.check(ok, "compare: at t = 4 s each method's trolley is where its own log has it")
            page.screenshot(art / "compare-t4.png")
            c.check(not page.errors, f"compare: no console error {page.errors or ''}")
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    print(f"screenshots in {art}")
    if c.failed:
        print(f"{len(c.failed)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
