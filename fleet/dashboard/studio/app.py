"""The studio's HTTP API, mounted by the dashboard at ``/studio/api``.

- ``GET  /nodes``: the built-in node IDs with kinds and ports (the palette);
- ``POST /parse`` ``{"xml", "file"}`` -> ``{"doc", "problems"}``;
- ``POST /xml`` ``{"doc", "file"}`` -> ``{"xml", "problems"}``;
- ``POST /export/{svg|tex|dot|txt}`` ``{"doc", "file"}`` -> ``{"text", "problems"}``.

All are pure functions of the request: the studio reads and writes no file on the server; opening and
saving go through the browser.
"""

from __future__ import annotations

import json

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import JSONResponse
from starlette.routing import Route

from fleet.dashboard.studio import ops
from fleet.dashboard.studio.model import builtins_json

MAX_BODY = 4_000_000


async def _body(request: Request) -> dict | JSONResponse:
    raw = await request.body()
    if len(raw) > MAX_BODY:
        return JSONResponse({"error": f"request over {MAX_BODY} bytes"}, status_code=413)
    try:
        data = json.loads(raw)
    except ValueError as exc:
        return JSONResponse({"error": f"the request is not JSON: {exc}"}, status_code=400)
    if not isinstance(data, dict):
        return JSONResponse({"error": "the request must be a JSON object"}, status_code=400)
    return data


def _file(data: dict) -> str:
    name = data.get("file")
    return name if isinstance(name, str) and name else "studio.xml"


async def nodes(request: Request) -> JSONResponse:
    return JSONResponse({"nodes": builtins_json()})


async def parse(request: Request) -> JSONResponse:
    data = await _body(request)
    if isinstance(data, JSONResponse):
        return data
    if not isinstance(data.get("xml"), str):
        return JSONResponse({"error": "xml: expected the file's text"}, status_code=400)
    return JSONResponse(ops.parse(data["xml"], _file(data)))


async def to_xml(request: Request) -> JSONResponse:
    data = await _body(request)
    if isinstance(data, JSONResponse):
        return data
    return JSONResponse(ops.to_xml(data.get("doc"), _file(data)))


async def export(request: Request) -> JSONResponse:
    data = await _body(request)
    if isinstance(data, JSONResponse):
        return data
    return JSONResponse(ops.export(data.get("doc"), request.path_params["fmt"], _file(data)))


def make_app() -> Starlette:
    return Starlette(
        routes=[
            Route("/nodes", nodes),
            Route("/parse", parse, methods=["POST"]),
            Route("/xml", to_xml, methods=["POST"]),
            Route("/export/{fmt}", export, methods=["POST"]),
        ]
    )
