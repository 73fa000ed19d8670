"""Headless Chromium (Debian's /usr/bin/chromium) driven over the DevTools protocol, for the page tests.

    with Chromium() as c:
        page = c.open("file:///tmp/run.html")      # waits for the load event
        page.eval("hdracView.time()")
        page.screenshot("a.png")
        page.requests, page.console_errors          # every request the page made; errors it logged

Software WebGL through SwiftShader; a fresh profile per browser; no background networking.
"""
import base64
import json
import os
import re
import select
import shutil
import subprocess
import tempfile
import threading
import time
import urllib.request

import websocket  # websocket-client

CHROMIUM = os.environ.get("HDRAC_CHROMIUM", "/usr/bin/chromium")
FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         "--no-default-browser-check", "--disable-extensions", "--mute-audio", "--hide-scrollbars"]


class PageError(Exception):
    pass


def available():
    return os.access(CHROMIUM, os.X_OK)


class Page:
    def __init__(self, ws_url, timeout=30):
        self.ws = websocket.create_connection(ws_url, timeout=timeout, suppress_origin=True)
        self.next_id = 0
        self.events = []
        self.requests = []          # URLs of Network.requestWillBeSent
        self.console_errors = []    # console.error / warnings of level error / uncaught exceptions / log errors

    def _record(self, msg):
        method, params = msg.get("method"), msg.get("params", {})
        if method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"])
        elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            self.console_errors.append("console.%s: %s" % (params["type"], " ".join(
                str(a.get("value", a.get("description", ""))) for a in params.get("args", []))))
        elif method == "Runtime.exceptionThrown":
            d = params.get("exceptionDetails", {})
            self.console_errors.append("exception: " + str(d.get("exception", {}).get("description") or d.get("text")))
        elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
            self.console_errors.append("log: " + params["entry"].get("text", ""))
        self.events.append(msg)

    def call(self, method, timeout=60, **params):
        self.next_id += 1
        my_id = self.next_id
        self.ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            self.ws.settimeout(max(0.05, deadline - time.monotonic()))
            try:
                msg = json.loads(self.ws.recv())
            except websocket.WebSocketTimeoutException:
                raise PageError(f"{method}: no answer in {timeout} s")
            if msg.get("id") == my_id:
                if "error" in msg:
                    raise PageError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self._record(msg)

    def wait_event(self, method, timeout=30):
        for i, m in enumerate(self.events):
            if m.get("method") == method:
                return self.events.pop(i)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.ws.settimeout(max(0.05, deadline - time.monotonic()))
            try:
                msg = json.loads(self.ws.recv())
            except websocket.WebSocketTimeoutException:
                break
            self._record(msg)
            if msg.get("method") == method:
                self.events.remove(msg)
                return msg
        raise PageError(f"no {method} within {timeout} s")

    def pump(self, seconds):
        """Reads events for a while (console errors, requests)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.ws.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                self._record(json.loads(self.ws.recv()))
            except websocket.WebSocketTimeoutException:
                pass

    def eval(self, expr, timeout=60):
        r = self.call("Runtime.evaluate", timeout=timeout, expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            d = r["exceptionDetails"]
            raise PageError(f"{expr}: {d.get('exception', {}).get('description') or d.get('text')}")
        return r["result"].get("value")

    def wait_for(self, expr, timeout=30, interval=0.05):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                v = self.eval(expr)
            except PageError:
                v = None
            if v:
                return v
            time.sleep(interval)
        raise PageError(f"{expr!r} not true within {timeout} s")

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", format="png")["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))
        return path

    def navigate(self, url, timeout=60):
        self.call("Page.navigate", url=url)
        return self.wait_event("Page.loadEventFired", timeout)

    def close(self):
        try:
            self.ws.close()
        except Exception:
            pass


class Chromium:
    def __init__(self, width=1280, height=800):
        self.size = (width, height)
        self.proc = None
        self.profile = None

    def __enter__(self):
        if not available():
            raise PageError(f"{CHROMIUM} is not installed (Debian package chromium; scripts/bootstrap.sh)")
        self.profile = tempfile.mkdtemp(prefix="hdrac-chromium-")
        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={self.profile}", f"--window-size={self.size[0]},{self.size[1]}",
             "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        err = []
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stderr], [], [], 0.5)
            if ready:
                line = self.proc.stderr.readline()
                if not line:
                    break
                err.append(line)
                m = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
                if m:
                    self.port = int(m.group(1))
                    break
            if self.proc.poll() is not None:
                break
        else:
            self.__exit__(None, None, None)
            raise PageError("chromium did not open its DevTools port in 60 s")
        if not getattr(self, "port", None):
            self.__exit__(None, None, None)
            raise PageError("chromium failed to start: " + "".join(err[-10:]))
        # keep reading its stderr so it never blocks on a full pipe
        self.drain = threading.Thread(target=lambda: [None for _ in self.proc.stderr], daemon=True)
        self.drain.start()
        return self

    def open(self, url, timeout=60):
        """A new tab with Network, Runtime, Log and Page events on, navigated to url (load event waited)."""
        req = urllib.request.Request(f"http://127.0.0.1:{self.port}/json/new?about:blank", method="PUT")
        with urllib.request.urlopen(req, timeout=30) as r:
            target = json.loads(r.read())
        page = Page(target["webSocketDebuggerUrl"])
        for domain in ("Page", "Runtime", "Network", "Log"):
            page.call(f"{domain}.enable")
        page.call("Emulation.setDeviceMetricsOverride", width=self.size[0], height=self.size[1],
                  deviceScaleFactor=1, mobile=False)
        page.navigate(url, timeout)
        return page

    def __exit__(self, *exc):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc:
            if getattr(self, "drain", None):
                self.drain.join(5)
            self.proc.stderr.close()
        if self.profile:
            shutil.rmtree(self.profile, ignore_errors=True)
        return False
