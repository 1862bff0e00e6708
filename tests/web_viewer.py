"""Opens a URL in headless Chromium over the DevTools protocol, waits, records which hosts the
page contacted, and saves a screenshot. Prints a JSON summary.

usage: python3 tests/web_viewer.py URL SCREENSHOT.png SECONDS
"""
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

import websocket

url, shot, wait = sys.argv[1], sys.argv[2], float(sys.argv[3])
port = 9300 + os.getpid() % 500
profile = tempfile.mkdtemp(prefix="cemdem-chromium-")
browser = subprocess.Popen(
    ["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
     "--disable-background-networking", "--disable-component-update", "--disable-sync",
     f"--user-data-dir={profile}", "--window-size=1280,800", f"--remote-debugging-port={port}", "about:blank"],
    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
try:
    for _ in range(100):
        try:
            targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
            page = next(t for t in targets if t["type"] == "page")
            break
        except Exception:
            time.sleep(0.2)
    ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=5)
    ids = iter(range(1, 1_000_000))
    def call(method, **params):
        i = next(ids)
        ws.send(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            msg = json.loads(ws.recv())
            if msg.get("id") == i:
                return msg.get("result", {})
            events.append(msg)
    events = []
    call("Network.enable")
    call("Page.enable")
    call("Page.navigate", url=url)
    deadline = time.time() + wait
    ws.settimeout(0.5)
    while time.time() < deadline:
        try:
            events.append(json.loads(ws.recv()))
        except websocket.WebSocketTimeoutException:
            pass
    # The viewer's wasm keeps the page's main thread busy, and on a loaded machine a call into
    # the page (Runtime.evaluate) waited past 30 s: the title comes from the browser's own list
    # of targets instead, and the screenshot, which needs only the compositor, gets more time.
    title = next(t["title"] for t in json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
                 if t["id"] == page["id"])
    ws.settimeout(120)
    data = call("Page.captureScreenshot", format="png")["data"]
    open(shot, "wb").write(base64.b64decode(data))
    requested = sorted({e["params"]["request"]["url"].split("/")[2] for e in events
                        if e.get("method") == "Network.requestWillBeSent" and "://" in e["params"]["request"]["url"]})
    print(json.dumps({"title": title, "hosts": requested, "requests": sum(e.get("method") == "Network.requestWillBeSent" for e in events)}))
finally:
    browser.kill()
    browser.wait()
    shutil.rmtree(profile, ignore_errors=True)
