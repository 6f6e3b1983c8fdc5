"""Headless Chromium driven over the DevTools protocol (aiohttp's websocket client): open a
page, wait for a condition, evaluate JavaScript in the page or in one of its frames."""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from . import browser


class Page:
    """One tab of a headless Chromium; `with Page() as p: p.goto(url); p.eval("...")`."""

    def __init__(self, width: int = 1600, height: int = 900) -> None:
        self.size = (width, height)
        self.loop = asyncio.new_event_loop()
        self._id = 0

    def __enter__(self) -> Page:
        self.profile = tempfile.mkdtemp(prefix="tdrg-chromium-")
        w, h = self.size
        self.proc = subprocess.Popen(
            [
                browser.chromium(),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
                "--disable-site-isolation-trials",
                f"--window-size={w},{h}",
                "--remote-debugging-port=0",
                f"--user-data-dir={self.profile}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port_file = Path(self.profile) / "DevToolsActivePort"
        end = time.monotonic() + 30
        while not (port_file.exists() and port_file.read_text().strip()):
            if time.monotonic() > end:
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        self.loop.run_until_complete(self._connect(port))
        self.call("Page.enable")
        self.call("Runtime.enable")
        return self

    async def _connect(self, port: int) -> None:
        import aiohttp

        self.session = aiohttp.ClientSession()
        async with self.session.get(f"http://127.0.0.1:{port}/json/list") as r:
            tabs = [t for t in await r.json() if t["type"] == "page"]
        self.ws = await self.session.ws_connect(tabs[0]["webSocketDebuggerUrl"], max_msg_size=0)

    def __exit__(self, *exc: Any) -> None:
        try:
            self.loop.run_until_complete(self.ws.close())
            self.loop.run_until_complete(self.session.close())
        finally:
            self.loop.close()
            self.proc.terminate()
            self.proc.wait(timeout=30)
            shutil.rmtree(self.profile, ignore_errors=True)

    async def _call(self, method: str, params: dict | None) -> dict:
        self._id += 1
        me = self._id
        await self.ws.send_str(json.dumps({"id": me, "method": method, "params": params or {}}))
        while True:
            msg = json.loads((await self.ws.receive(timeout=60)).data)
            if msg.get("id") == me:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def call(self, method: str, params: dict | None = None) -> dict:
        return self.loop.run_until_complete(self._call(method, params))

    def goto(self, url: str) -> None:
        self.call("Page.navigate", {"url": url})

    def eval(self, expression: str, context: int | None = None) -> Any:
        params: dict[str, Any] = {"expression": expression, "returnByValue": True}
        if context is not None:
            params["contextId"] = context
        out = self.call("Runtime.evaluate", params)
        if "exceptionDetails" in out:
            raise RuntimeError(f"{expression[:80]}: {out['exceptionDetails']}")
        return out["result"].get("value")

    def wait(self, expression: str, seconds: float = 60, context: int | None = None) -> Any:
        """The first truthy value of `expression`, polled until `seconds` pass."""
        end = time.monotonic() + seconds
        while True:
            try:
                v = self.eval(expression, context)
            except RuntimeError:
                v = None
            if v:
                return v
            if time.monotonic() > end:
                raise TimeoutError(f"not true after {seconds} s: {expression[:120]}")
            time.sleep(0.5)

    def frames(self) -> list[dict]:
        """Every frame of the page (id, url), children included."""
        out: list[dict] = []

        def walk(node: dict) -> None:
            out.append(node["frame"])
            for child in node.get("childFrames", []):
                walk(child)

        walk(self.call("Page.getFrameTree")["frameTree"])
        return out

    def frame_context(self, frame_id: str) -> int:
        """An execution context inside frame `frame_id` (a sandboxed one included)."""
        world = self.call("Page.createIsolatedWorld", {"frameId": frame_id, "worldName": "tdrg"})
        return int(world["executionContextId"])

    def screenshot(self, path: Path) -> Path:
        import base64

        data = self.call("Page.captureScreenshot", {"format": "png"})["data"]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data))
        return path
