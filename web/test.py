"""The web build in a real browser: serves web/dist on 127.0.0.1, opens it in headless
Chromium (software rendering through SwiftShader, WebGL2) and drives it over the DevTools
protocol (through a pipe: no extra packages, no network), then checks what a person would see:

- the loading indicator goes once the sandbox draws, and the water is on screen (a pixel count
  against a bound, the rule of `tidepool shot`);
- Space pauses (the picture holds still), B throws a rigid body that visibly changes the
  picture, Space resumes;
- E (export) downloads the OBJ, PLY and CSV with their headers;
- `?scene=NAME` opens that play scene, its canvas follows a resize, and at a device pixel
  ratio of 2 it draws in device pixels;
- the console has no panic and no error.

Usage: python3 web/test.py [--dist web/dist] [--shots DIR] [--bench] [--webgpu]
  --bench also times the dam break at about 1k, 2k, 4k and 10k particles (mean step time,
  simulated seconds per second of SPH stages).
  --webgpu gives Chromium WebGPU (Dawn on SwiftShader's Vulkan) and checks that
  the page chose the WebGPU build (web/build.sh without --webgl2-only) and draws through it.
Exit status 0 when every check passed; each check prints one line.
"""

import argparse
import base64
import json
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import serve  # noqa: E402


class Browser:
    """Headless Chromium with the DevTools protocol on its fds 3 (in) and 4 (out)."""

    def __init__(self, width, height, log, scale=None, webgpu=False):
        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        if not exe:
            raise SystemExit("web test: no chromium (apt-get install chromium)")
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        self.profile = tempfile.mkdtemp(prefix="tidepool-chromium-")
        args = [
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--ignore-gpu-blocklist",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-timer-throttling",
            "--disable-renderer-backgrounding",
            f"--window-size={width},{height}",
            f"--user-data-dir={self.profile}",
            "--remote-debugging-pipe",
        ]
        if webgpu:
            # Headless Chromium has no WebGPU adapter unless told to offer its software one,
            # and presents a WebGPU canvas only through Vulkan (SwiftShader's): without these
            # two the GPU process finds no shared-image backing for the swap chain and the
            # device is lost at the first frame (measured, Chromium 156).
            args += ["--enable-unsafe-webgpu", "--enable-features=Vulkan", "--use-vulkan=swiftshader"]
        if scale is not None:
            # A real device pixel ratio (the DevTools protocol's emulated one leaves the
            # canvas at CSS pixels, see main).
            args.append(f"--force-device-scale-factor={scale}")
        # The protocol's pipes must be the child's fds 3 and 4 (bash: a second browser's
        # pipes are past fd 9, which dash cannot redirect from).
        script = f'exec "$0" "$@" 3<&{to_chrome_r} 4>&{from_chrome_w}'
        self.proc = subprocess.Popen(
            ["bash", "-c", script, exe, *args],
            pass_fds=(to_chrome_r, from_chrome_w),
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next = 0
        self._replies = {}
        self._cond = threading.Condition()
        self.events = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        buf = b""
        while True:
            chunk = os.read(self._from_chrome, 1 << 16)
            if not chunk:
                return
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                msg = json.loads(raw)
                if "id" in msg:
                    with self._cond:
                        self._replies[msg["id"]] = msg
                        self._cond.notify_all()
                else:
                    self.events.put(msg)

    def call(self, method, session=None, timeout=60, **params):
        """Sends a command and waits for its reply; raises on a protocol error."""
        with self._cond:
            self._next += 1
            k = self._next
        msg = {"id": k, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        end = time.time() + timeout
        with self._cond:
            while k not in self._replies:
                left = end - time.time()
                if left <= 0:
                    raise RuntimeError(f"{method}: no reply in {timeout} s")
                self._cond.wait(left)
            reply = self._replies.pop(k)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def close(self):
        try:
            self.call("Browser.close", timeout=10)
        except Exception:
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


class Page:
    """One tab: console messages collected, JavaScript evaluated, keys pressed, screenshots."""

    def __init__(self, browser, width, height, downloads, emulate=True):
        self.b = browser
        target = browser.call("Target.createTarget", url="about:blank")["targetId"]
        self.s = browser.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable")
        if emulate:
            self.call(
                "Emulation.setDeviceMetricsOverride",
                width=width,
                height=height,
                deviceScaleFactor=1,
                mobile=False,
            )
        browser.call(
            "Browser.setDownloadBehavior",
            behavior="allow",
            downloadPath=downloads,
            eventsEnabled=True,
        )
        self.console = []  # (level, text)

    def call(self, method, **params):
        return self.b.call(method, session=self.s, **params)

    def pump(self):
        """Takes the events that came in: console messages and uncaught exceptions."""
        while True:
            try:
                e = self.b.events.get_nowait()
            except queue.Empty:
                return
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled":
                text = " ".join(
                    str(a.get("value", a.get("description", ""))) for a in p.get("args", [])
                )
                self.console.append((p.get("type", "log"), text))
            elif m == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                text = d.get("exception", {}).get("description") or d.get("text", "")
                self.console.append(("exception", text))
            elif m == "Log.entryAdded":
                entry = p.get("entry", {})
                self.console.append((entry.get("level", "info"), entry.get("text", "")))

    def eval(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r.get("result", {}).get("value")

    def stats(self):
        """The sandbox's `window.tidepoolStats`, or None before it publishes one."""
        raw = self.eval("window.tidepoolStats || null")
        return json.loads(raw) if raw else None

    def wait(self, what, condition, timeout):
        end = time.time() + timeout
        while time.time() < end:
            self.pump()
            value = condition()
            if value:
                return value
            time.sleep(0.25)
        self.pump()
        raise RuntimeError(f"timed out after {timeout:.0f} s waiting for {what}")

    def key(self, key, code, vk):
        for kind in ("keyDown", "keyUp"):
            self.call(
                "Input.dispatchKeyEvent",
                type=kind,
                key=key,
                code=code,
                windowsVirtualKeyCode=vk,
                nativeVirtualKeyCode=vk,
            )
            time.sleep(0.05)

    def screenshot(self):
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])


def png_rgb(data):
    """(width, height, rows of RGB bytes) of an 8-bit, non-interlaced RGB or RGBA PNG (what
    Chromium writes), decoded with the standard library."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n = int.from_bytes(data[pos : pos + 4], "big")
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            width, height = int.from_bytes(body[:4], "big"), int.from_bytes(body[4:8], "big")
            depth, colour, interlace = body[8], body[9], body[12]
            assert depth == 8 and colour in (2, 6) and interlace == 0, "unexpected PNG format"
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        if f == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 255
        elif f == 2:
            for i in range(stride):
                line[i] = (line[i] + prev[i]) & 255
        elif f == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif f == 4:
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b, c = prev[i], prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(bytes(line) if bpp == 3 else bytes(v for i, v in enumerate(line) if i % 4 != 3))
        prev = line
    return width, height, rows


def water_pixels(img):
    """Pixels the rule of `tidepool shot` (app::shot::is_water) calls water."""
    _, _, rows = img
    n = 0
    for row in rows:
        for i in range(0, len(row), 3):
            r, g, b = row[i], row[i + 1], row[i + 2]
            n += b > r + 40 and b > g + 10 and b > 60
    return n


def changed_pixels(a, b, threshold=40):
    """Pixels whose colour moved by more than `threshold` (sum over RGB) between two shots."""
    n = 0
    for ra, rb in zip(a[2], b[2]):
        for i in range(0, len(ra), 3):
            d = abs(ra[i] - rb[i]) + abs(ra[i + 1] - rb[i + 1]) + abs(ra[i + 2] - rb[i + 2])
            n += d > threshold
    return n


class Checks:
    def __init__(self):
        self.passed = self.failed = 0

    def check(self, ok, text):
        print(f"{'ok  ' if ok else 'FAIL'} {text}", flush=True)
        self.passed += bool(ok)
        self.failed += not ok


def open_scene(browser, base, query, width, height, downloads, timeout, emulate=True):
    """A tab on `base + query`, waited on until the sandbox has drawn; (page, seconds to the
    first frames). `emulate`: the tab's size set through the DevTools protocol (else the
    window's)."""
    page = Page(browser, width, height, downloads, emulate)
    start = time.time()
    page.call("Page.navigate", url=base + query)
    try:
        page.wait(
            "the loading indicator to go (the first frames)",
            lambda: page.eval("document.readyState === 'complete' && !document.getElementById('loading')"),
            timeout,
        )
    except RuntimeError:
        for k, t in page.console[-20:]:
            print(f"     console {k}: {t[:300]}")
        print(f"     page: {page.eval('document.body.innerText')[:300]!r}")
        raise
    loaded = time.time() - start
    page.wait("the sandbox's stats", page.stats, 30)
    return page, loaded


def paused_time(page):
    """Whether the simulated time stands still over half a second."""
    t = page.stats()["time"]
    time.sleep(0.6)
    return page.stats()["time"] == t


def errors(console):
    bad = [(k, t) for k, t in console if k in ("error", "exception", "assert")]
    return bad + [(k, t) for k, t in console if "panicked" in t and (k, t) not in bad]


CANVAS_SIZE = (
    "(() => { const c = document.getElementById('tidepool');"
    " return [innerWidth, innerHeight, devicePixelRatio, c.width, c.height]; })()"
)


def canvas_becomes(page, what, page_ok, timeout=20):
    """Waits up to `timeout` s until the page's size passes `page_ok(width, height, ratio)`
    and the canvas has its size times the device pixel ratio (within 2 pixels); (whether it
    did, [width, height, ratio, canvas width, canvas height])."""

    def ok():
        w, h, dpr, cw, ch = page.eval(CANVAS_SIZE)
        return page_ok(w, h, dpr) and abs(cw - w * dpr) <= 2 and abs(ch - h * dpr) <= 2

    try:
        page.wait(what, ok, timeout)
    except RuntimeError:
        pass
    return ok(), page.eval(CANVAS_SIZE)


def device_pixel_ratio_check(base, shots, downloads, timeout, c, webgpu):
    """The dam break in a browser started at device pixel ratio 2 (`--force-device-scale-factor`,
    as a HiDPI screen): its canvas has twice the page's CSS pixels each way (within the
    rounding of the window's chrome). Returns the console messages."""
    log = open(os.path.join(shots, "chromium_dpr2.log"), "wb")
    browser = Browser(900, 560, log, scale=2, webgpu=webgpu)
    try:
        page, _ = open_scene(browser, base, "?scene=dam_break", 900, 560, downloads, timeout, emulate=False)

        ok, (w, h, dpr, cw, ch) = canvas_becomes(page, "the canvas at device pixels", lambda w, h, dpr: dpr == 2)
        c.check(ok, f"at device pixel ratio {dpr} the {w}x{h} page's canvas has {cw}x{ch} pixels (twice each way)")
        page.pump()
        return page.console
    finally:
        browser.close()


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dist", default=os.path.join(here, "dist"))
    ap.add_argument("--shots", default=None, help="folder for the screenshots (default: a temporary one)")
    ap.add_argument("--bench", action="store_true")
    ap.add_argument("--timeout", type=float, default=240, help="seconds to wait for the first frames")
    ap.add_argument("--webgpu", action="store_true", help="give Chromium WebGPU and expect the page to use it")
    a = ap.parse_args()
    if not os.path.exists(os.path.join(a.dist, "index.html")):
        raise SystemExit(f"web test: no build in {a.dist} (run web/build.sh --webgl2-only)")
    shots = a.shots or tempfile.mkdtemp(prefix="tidepool-web-shots-")
    os.makedirs(shots, exist_ok=True)
    downloads = tempfile.mkdtemp(prefix="tidepool-web-downloads-")
    httpd = serve.server(a.dist)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{httpd.server_address[1]}/"
    width, height = 1280, 800
    log = open(os.path.join(shots, "chromium.log"), "wb")
    browser = Browser(width, height, log, webgpu=a.webgpu)
    c = Checks()
    console = []
    page = None
    try:
        # The default scene: water on screen.
        page, loaded = open_scene(browser, base, "", width, height, downloads, a.timeout)
        s = page.stats()
        print(f"     first frames {loaded:.1f} s after navigating; renderer {s.get('renderer')}")
        if a.webgpu:
            chosen = page.eval("window.tidepoolRenderer")
            c.check(
                chosen == "webgpu" and str(s.get("renderer", "")).startswith("WebGPU"),
                f"the page took the WebGPU build ({chosen}) and draws through {s.get('renderer')}",
            )
        c.check(s["particles"] > 500, f"the pool has water: {s['particles']} particles")
        # The key overlay is hidden at first (a one-line hint instead): nothing covers the water.
        page.wait("a second of simulated time", lambda: page.stats()["time"] > 1.0, 120)
        before = png_rgb(page.screenshot())
        open(os.path.join(shots, "web_pool.png"), "wb").write(page.screenshot())
        water = water_pixels(before)
        c.check(
            water > 0.03 * width * height,
            f"water is visible: {water} water pixels ({100 * water / (width * height):.1f} % of the page, bound 3 %)",
        )
        # Space pauses everything: the picture holds still (but for the panel's fps). Then B
        # throws a body, which appears where it was thrown from and stays there while paused.
        page.key(" ", "Space", 32)
        page.wait("the pause", lambda: page.stats()["clock_speed"] >= 0 and paused_time(page), 20)
        time.sleep(1.0)
        still = png_rgb(page.screenshot())
        time.sleep(1.5)
        idle = changed_pixels(still, png_rgb(page.screenshot()))
        c.check(idle < 0.002 * width * height, f"Space froze the picture: {idle} pixels changed in 1.5 s")
        bodies = page.stats()["bodies"]
        page.key("b", "KeyB", 66)
        page.wait("the thrown body", lambda: page.stats()["bodies"] > bodies, 30)
        time.sleep(1.0)
        thrown = changed_pixels(still, png_rgb(page.screenshot()))
        c.check(page.stats()["bodies"] == bodies + 1, f"B threw one body ({bodies} -> {page.stats()['bodies']})")
        c.check(
            thrown > max(3 * idle, 0.001 * width * height),
            f"the throw changed the picture: {thrown} pixels changed against {idle} without a key",
        )
        # Space again: it falls into the water.
        page.key(" ", "Space", 32)
        t = page.stats()["time"]
        page.wait("the run to go on", lambda: page.stats()["time"] > t + 0.6, 60)
        open(os.path.join(shots, "web_pool_throw.png"), "wb").write(page.screenshot())
        # E: the three exports as downloads.
        page.key("e", "KeyE", 69)
        want = ["surface_00000.obj", "particles_00000.ply", "particles_00000.csv"]

        def downloaded():
            names = os.listdir(downloads)
            return all(w in names for w in want) and not any(n.endswith(".crdownload") for n in names)

        try:
            page.wait("the export's downloads", downloaded, 30)
        except RuntimeError as e:
            print(f"     {e}; in the folder: {os.listdir(downloads)}")
        heads = {}
        for w in want:
            p = os.path.join(downloads, w)
            heads[w] = open(p, "rb").readline().decode(errors="replace").strip() if os.path.exists(p) else None
        c.check(
            heads[want[0]] is not None and heads[want[0]].startswith("# tidepool surface"),
            f"E downloaded the surface OBJ ({heads[want[0]]!r})",
        )
        c.check(heads[want[1]] == "ply", f"E downloaded the particles PLY ({heads[want[1]]!r})")
        c.check(
            heads[want[2]] == "x,y,z,vx,vy,vz,density,pressure,surface",
            f"E downloaded the particles CSV ({heads[want[2]]!r})",
        )
        page.pump()
        console += page.console
        page.call("Page.close")
        # ?scene=NAME opens that scene.
        page, loaded = open_scene(browser, base, "?scene=dam_break", width, height, downloads, a.timeout)
        s = page.stats()
        c.check(
            s["scene"] == "dam break",
            f"?scene=dam_break opened {s['scene']!r} ({s['particles']} particles, first frames in {loaded:.1f} s)",
        )
        page.wait("a second of the dam break", lambda: page.stats()["time"] > 1.0, 120)
        open(os.path.join(shots, "web_dam_break.png"), "wb").write(page.screenshot())
        # The canvas follows the page's size. (Its pixels at the protocol's emulated device
        # pixel ratio of 2 are printed, not checked: the sandbox draws at CSS pixels there,
        # issue 14's note; a real ratio of 2 is checked below, in a browser started with it.)
        page.call("Emulation.setDeviceMetricsOverride", width=900, height=560, deviceScaleFactor=1, mobile=False)
        ok, (w, h, dpr, cw, ch) = canvas_becomes(page, "the canvas to follow the resize", lambda w, h, dpr: w == 900)
        c.check(ok, f"the canvas follows a resize to {w}x{h}: {cw}x{ch} pixels")
        page.call("Emulation.setDeviceMetricsOverride", width=900, height=560, deviceScaleFactor=2, mobile=False)
        time.sleep(3)
        w, h, dpr, cw, ch = page.eval(CANVAS_SIZE)
        print(f"     at the emulated pixel ratio {dpr} the {w}x{h} page's canvas has {cw}x{ch} pixels")
        page.pump()
        console += page.console
        page.call("Page.close")
        # A screen of device pixel ratio 2: the canvas draws in device pixels.
        console += device_pixel_ratio_check(base, shots, downloads, a.timeout, c, a.webgpu)
        if a.bench:
            # The dam break at budgets of 1k, 2k, 4k and 10k particles.
            for budget in ("1000", "2000", "4000", "10000"):
                q = f"?scene=dam_break&particles={budget}"
                page, loaded = open_scene(browser, base, q, width, height, downloads, a.timeout)
                end = time.time() + 90
                page.wait(
                    "1.5 simulated seconds or 90 s",
                    lambda: page.stats()["time"] > 1.5 or time.time() > end,
                    120,
                )
                s = page.stats()
                print(
                    f"     bench: dam break at a budget of {budget}: {s['particles']} particles, "
                    f"{s['step_ms']:.2f} ms per step, real time x{s['real_time_mean']:.2f} "
                    f"(SPH stages only; the clock ran at x{s['clock_speed']:.2f}), "
                    f"first frames {loaded:.1f} s"
                )
                page.pump()
                console += page.console
                page.call("Page.close")
        bad = errors(console)
        for k, t in bad[:10]:
            print(f"     console {k}: {t[:300]}")
        c.check(not bad, f"the console has no panic and no error ({len(bad)} of {len(console)} messages)")
    except Exception:
        # Say what the page said before the failure.
        if page is not None:
            page.pump()
            for k, t in page.console[-20:]:
                print(f"     console {k}: {t[:300]}")
        raise
    finally:
        browser.close()
        httpd.shutdown()
        shutil.rmtree(downloads, ignore_errors=True)
    print(f"web test: screenshots in {shots}")
    print(f"web: {c.passed} passed, {c.failed} failed")
    sys.exit(1 if c.failed else 0)


if __name__ == "__main__":
    main()
