"""The dashboard's ASGI app: the page and its assets, a JSON API, and the live WebSocket.

Routes:

- ``/`` the single page; ``/static/...`` its scripts and styles (all shipped in this package: no CDN);
- ``/api/config``, ``/api/state`` (every section), ``/api/history?t0=&t1=`` (frames for the time slider),
  ``/api/robots/{id}/tree`` (the robot's BtTree; ``?refresh=1`` asks the robot again);
- ``/ws`` pushes the sections that changed, at most ``rate`` frames per second per browser;
- whatever ``mounts`` adds (the command line mounts the BT studio's API at ``/studio/api``).

Nothing a browser sends is ever published to the fleet: the WebSocket reads only to notice a closed
connection, and the bridge's node refuses to publish. ``Guard`` checks the Host header (against DNS
rebinding), the Origin of WebSockets and POSTs, and the access token when one is set.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from fleet.dashboard.bridge import FleetBridge
from fleet.dashboard.state import SECTIONS
from protocol.codec import to_jsonable
from protocol.keys import KeyGrammarError

log = logging.getLogger("btfleet.dashboard")

STATIC = Path(__file__).parent / "static"
COOKIE = "btfleet_dashboard"
LOOPBACK_NAMES = {"127.0.0.1", "localhost", "::1", "[::1]"}


class Guard:
    """ASGI middleware: Host check on loopback, same-origin WebSockets and POSTs, and the token."""

    def __init__(self, app, token: str | None, loopback_only: bool) -> None:
        self.app = app
        self.token = token
        self.loopback_only = loopback_only

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        host = headers.get("host", "")
        refusal = self._refusal(scope, headers, host)
        if refusal is not None:
            status, text = refusal
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": text})
            else:
                await PlainTextResponse(text, status_code=status)(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _refusal(self, scope, headers: dict[str, str], host: str) -> tuple[int, str] | None:
        hostname = urlsplit(f"//{host}").hostname or ""
        if self.loopback_only and hostname not in LOOPBACK_NAMES and f"[{hostname}]" not in LOOPBACK_NAMES:
            return 400, f"host {host!r} refused: this dashboard serves 127.0.0.1 only"
        origin = headers.get("origin")
        checked = scope["type"] == "websocket" or scope.get("method") not in ("GET", "HEAD")
        if checked and origin and urlsplit(origin).netloc != host:
            return 403, f"origin {origin!r} refused: only pages of this dashboard may connect"
        if self.token and not self._token_ok(scope, headers):
            return 401, "this dashboard needs its token: open /?token=<token> once, or send Authorization: Bearer"
        return None

    def _token_ok(self, scope, headers: dict[str, str]) -> bool:
        offered = []
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            offered.append(auth[7:].strip())
        offered += parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [])
        for part in headers.get("cookie", "").split(";"):
            name, _, value = part.strip().partition("=")
            if name == COOKIE:
                offered.append(value)
        return any(hmac.compare_digest(o.encode(), self.token.encode()) for o in offered)


def make_app(
    bridge: FleetBridge,
    *,
    rate: float = 15.0,
    token: str | None = None,
    loopback_only: bool = True,
    mounts: dict[str, Any] | None = None,
    on_ready: Callable[[], None] | None = None,
) -> Guard:
    """The dashboard for ``bridge``'s fleet; ``rate`` caps the frames per second sent to each browser."""
    if not (math.isfinite(rate) and 0.5 <= rate <= 60):
        raise ValueError(f"push rate {rate} Hz is outside 0.5..60")
    routes = [
        *_api_routes(bridge, rate, token, studio=bool(mounts and "/studio/api" in mounts)),
        WebSocketRoute("/ws", _live(bridge.state, 1.0 / rate)),
        Mount("/static", app=StaticFiles(directory=STATIC), name="static"),
    ]
    routes += [Mount(path, app=sub) for path, sub in (mounts or {}).items()]

    @contextlib.asynccontextmanager
    async def lifespan(app):
        loop_task = asyncio.get_running_loop().create_task(bridge.run())
        if on_ready is not None:
            on_ready()
        try:
            yield
        finally:
            await bridge.close()
            loop_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await loop_task

    app = Starlette(routes=routes, lifespan=lifespan)
    return Guard(app, token, loopback_only)


def _api_routes(bridge: FleetBridge, rate: float, token: str | None, studio: bool) -> list[Route]:
    """The page and the JSON API."""
    state = bridge.state

    async def index(request: Request) -> Response:
        response = FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})
        if token and request.query_params.get("token"):
            response.set_cookie(COOKIE, token, httponly=True, samesite="strict")
        return response

    async def config(request: Request) -> Response:
        return JSONResponse({"fleet": state.fleet, "rate": rate, "studio": studio})

    async def full_state(request: Request) -> Response:
        return JSONResponse(state.full())

    async def history(request: Request) -> Response:
        try:
            t0 = float(request.query_params.get("t0", 0))
            t1 = float(request.query_params.get("t1", "inf"))
        except ValueError:
            return JSONResponse({"error": "t0 and t1 must be numbers (simulated seconds)"}, status_code=400)
        return JSONResponse({"frames": state.history_since(t0, t1)})

    async def robot_tree(request: Request) -> Response:
        robot_id = request.path_params["robot"]
        try:
            tree = await bridge.fetch_tree(robot_id) if request.query_params.get("refresh") else None
        except KeyGrammarError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400)
        tree = tree or state.trees.get(robot_id)
        if tree is None:
            return JSONResponse({"error": f"robot {robot_id!r} has not served its tree (yet)"}, status_code=404)
        return JSONResponse(to_jsonable(tree))

    return [
        Route("/", index),
        Route("/api/config", config),
        Route("/api/state", full_state),
        Route("/api/history", history),
        Route("/api/robots/{robot}/tree", robot_tree),
    ]


def _live(state, period: float) -> Callable:
    """The WebSocket handler: push the sections that changed, at most once a ``period``."""

    async def live(ws: WebSocket) -> None:
        await ws.accept()
        sent: dict[str, int] = {}
        sender = asyncio.get_running_loop().create_task(_push(ws, sent))
        try:
            while True:
                # The browser may say hello; nothing it says is acted on, least of all published.
                await ws.receive_text()
        except WebSocketDisconnect:
            pass
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    async def _push(ws: WebSocket, sent: dict[str, int]) -> None:
        frame = 0
        while True:
            changed = [name for name in SECTIONS if state.versions[name] != sent.get(name)]
            if changed:
                frame += 1
                body = ",".join(f'"{name}":{state.section_json(name)}' for name in changed)
                await ws.send_text(f'{{"type":"update","frame":{frame},"sections":{{{body}}}}}')
                for name in changed:
                    sent[name] = state.versions[name]
            await asyncio.sleep(period)

    return live
