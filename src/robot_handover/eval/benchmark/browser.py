"""Open a report page in headless Chromium and check it: it loads, every image and
video resolves, and the console stays free of errors.

Talks to Chromium over the DevTools protocol (the ``websockets`` package), so the
check sees what a reader's browser sees: failed resource loads, script errors and
console errors, and each ``<img>``'s decoded size and each ``<video>``'s first frame.
"""

from __future__ import annotations

import asyncio
import json
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The path of a Chromium/Chrome executable on PATH, or None."""
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class PageCheck:
    """What the browser saw on one page.

    Attributes:
        url: the page. loaded: the load event fired. images / videos: how many there were.
        broken_images / broken_videos: sources that did not decode (or load).
        console_errors: console errors, script exceptions and failed resource loads.
    """

    url: str
    loaded: bool = False
    images: int = 0
    videos: int = 0
    broken_images: list[str] = field(default_factory=list)
    broken_videos: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.loaded and not self.broken_images and not self.broken_videos and not self.console_errors


_MEDIA_JS = """
(async () => {
  const imgs = Array.from(document.images);
  const vids = Array.from(document.querySelectorAll('video'));
  const vidOk = await Promise.all(vids.map(v => new Promise(res => {
    if (v.readyState >= 2) return res(true);
    v.addEventListener('loadeddata', () => res(true), {once: true});
    v.addEventListener('error', () => res(false), {once: true});
    setTimeout(() => res(v.readyState >= 2), %d);
  })));
  return JSON.stringify({
    images: imgs.length, videos: vids.length,
    broken_images: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),
    broken_videos: vids.filter((v, k) => !vidOk[k]).map(v => v.currentSrc || v.src)});
})()
"""


async def _check(ws_url: str, url: str, timeout_s: float) -> PageCheck:
    import websockets

    out = PageCheck(url)
    async with websockets.connect(ws_url, max_size=None) as ws:
        ids = iter(range(1, 10**6))
        waiting: dict[int, asyncio.Future] = {}
        loaded = asyncio.Event()

        async def reader():
            async for msg in ws:
                m = json.loads(msg)
                if "id" in m and m["id"] in waiting:
                    waiting.pop(m["id"]).set_result(m)
                    continue
                method, p = m.get("method"), m.get("params", {})
                if method == "Page.loadEventFired":
                    loaded.set()
                elif method == "Runtime.exceptionThrown":
                    out.console_errors.append(p["exceptionDetails"].get("text", "exception"))
                elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                    out.console_errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
                elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
                    e = p["entry"]
                    out.console_errors.append(f"{e.get('text', '')} {e.get('url', '')}".strip())

        async def call(method: str, session: str | None = None, **params):
            i = next(ids)
            fut = asyncio.get_running_loop().create_future()
            waiting[i] = fut
            msg = {"id": i, "method": method, "params": params}
            if session:
                msg["sessionId"] = session
            await ws.send(json.dumps(msg))
            res = await asyncio.wait_for(fut, timeout_s)
            if "error" in res:
                raise RuntimeError(f"{method}: {res['error']}")
            return res.get("result", {})

        task = asyncio.create_task(reader())
        try:
            target = (await call("Target.createTarget", url="about:blank"))["targetId"]
            sess = (await call("Target.attachToTarget", targetId=target, flatten=True))["sessionId"]
            for domain in ("Page", "Runtime", "Log"):
                await call(f"{domain}.enable", sess)
            await call("Page.navigate", sess, url=url)
            try:
                await asyncio.wait_for(loaded.wait(), timeout_s)
                out.loaded = True
            except asyncio.TimeoutError:
                return out
            res = await call("Runtime.evaluate", sess, expression=_MEDIA_JS % int(timeout_s * 1000 * 0.8),
                             awaitPromise=True, returnByValue=True)
            media = json.loads(res["result"]["value"])
            out.images, out.videos = media["images"], media["videos"]
            out.broken_images, out.broken_videos = media["broken_images"], media["broken_videos"]
            await asyncio.sleep(0.2)  # late console messages
        finally:
            task.cancel()
    return out


def check_pages(paths: list[Path], chromium: str | None = None, timeout_s: float = 30.0) -> list[PageCheck]:
    """Open each HTML file in one headless Chromium and check it.

    Raises:
        FileNotFoundError: no Chromium executable (install the Debian ``chromium`` package).
        RuntimeError: Chromium did not start its DevTools endpoint.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("no Chromium found on PATH (apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="handover-chromium-") as profile:
        proc = subprocess.Popen([exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                                 "--remote-debugging-port=0", f"--user-data-dir={profile}",
                                 "--autoplay-policy=no-user-gesture-required", "about:blank"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            ws_url = _devtools_url(proc, timeout_s)
            return [asyncio.run(_check(ws_url, Path(p).resolve().as_uri(), timeout_s)) for p in paths]
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()


def _devtools_url(proc: subprocess.Popen, timeout_s: float) -> str:
    import time

    t_end = time.monotonic() + timeout_s
    lines = []
    while time.monotonic() < t_end:
        line = proc.stderr.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        lines.append(line)
        m = re.search(r"DevTools listening on (ws://\S+)", line)
        if m:
            import threading

            # Keep reading Chromium's log so a full pipe never blocks it.
            threading.Thread(target=lambda: [None for _ in proc.stderr], daemon=True).start()
            return m.group(1)
    raise RuntimeError("Chromium did not start its DevTools endpoint; its output:\n" + "".join(lines[-20:]))
