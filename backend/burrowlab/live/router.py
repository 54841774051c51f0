"""``WS /api/live``: a schema message first, then batches of sequenced messages about ten times a second.

Reconnect with ``?session_id=...&since=<last seq>`` to get what was missed from the bus's ring; a different
session id (the server restarted) or a backlog that has left the ring is announced with a ``gap`` message.
"""

from __future__ import annotations

import asyncio
from typing import Annotated
from urllib.parse import urlencode

import numpy as np
from fastapi import APIRouter, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from burrowlab.api_types import IdPath
from burrowlab.auth.deps import READ, TOKEN_QUERY, AuthError, authorize
from burrowlab.auth.models import Scope
from burrowlab.deps import SessionDep
from burrowlab.errors import API_RESPONSES, Conflict, Unavailable, documented
from burrowlab.live.bus import LiveBus
from burrowlab.live.scene import ReplayRecorder, viser_client_html
from burrowlab.robot.body import MOTOR_NAMES
from burrowlab.trials import service as trials
from burrowlab.trials.columns import HEIGHT_COLUMNS, POS_COLUMNS

router = APIRouter(tags=["live"], dependencies=[READ], responses=API_RESPONSES)
socket_router = APIRouter(tags=["live"])  # HTTP dependencies do not apply to a WebSocket: it checks its token itself

BATCH_INTERVAL_S = 0.1
HEARTBEAT_S = 5.0  # an idle connection still sends, so a vanished client is noticed
SCHEMA = {
    "sample": {
        "trial_id": "int",
        "sample": "sample number in the trial",
        "n_samples": "samples the trial will have",
        "t_s": "trial seconds at which the command was computed",
        "cmd_deg": list(MOTOR_NAMES),
        "pos_deg": list(MOTOR_NAMES),
        "heights_cm": ["head", "mid", "tail"],
    },
    "trial": {"trial_id": "int", "status": "queued|running|succeeded|aborted|failed", "exit_reason": "str|null"},
    "queue": {"state": "idle|running|paused", "current_trial_id": "int|null"},
}


@router.get("/api/live/scene")
def scene_address(request: Request) -> dict:
    """Where the viser 3D view is served: the API's host name, viser's real port. 503 when it is off."""
    scene = request.app.state.scene
    if scene is None:
        raise Unavailable("the 3D view is off (BURROWLAB_VISER=false)")
    host = request.url.hostname or "127.0.0.1"
    return {"url": f"{request.url.scheme}://{host}:{scene.port}/", "port": scene.port, "frames": scene.frames}


def _recorder(request: Request) -> ReplayRecorder:
    state = request.app.state
    if getattr(state, "replays", None) is None:
        state.replays = ReplayRecorder(state.settings.geometry)
    return state.replays


@router.get(
    "/api/trials/{trial_id}/replay.viser", response_class=Response, tags=["trials"], responses=documented(404, 409)
)
def trial_recording(trial_id: IdPath, request: Request, session: SessionDep) -> Response:
    """The trial as a viser recording: the body posed from each measured sample, at the trial's rate."""
    trial = trials.get_trial(session, trial_id=trial_id)
    samples = trials.trial_samples(session, trial_id=trial_id)
    if not samples:
        raise Conflict(f"trial {trial_id} has no samples to replay")
    positions = np.array([[getattr(s, c) for c in POS_COLUMNS] for s in samples])
    heights = np.array([[getattr(s, c) for c in HEIGHT_COLUMNS] for s in samples])
    blob = _recorder(request).record(positions, heights, 1.0 / trial.rate_hz)
    return Response(blob, media_type="application/octet-stream")


@router.get(
    "/api/trials/{trial_id}/replay.html", response_class=HTMLResponse, tags=["trials"], responses=documented(404)
)
def trial_replay(trial_id: IdPath, request: Request, session: SessionDep) -> Response:
    """viser's player, with its play bar, on the trial's recording."""
    trials.get_trial(session, trial_id=trial_id)
    if "playbackPath" not in request.query_params:
        recording = f"/api/trials/{trial_id}/replay.viser"
        token = request.query_params.get(TOKEN_QUERY)
        query = {"playbackPath": f"{recording}?{urlencode({TOKEN_QUERY: token})}" if token else recording}
        if token:  # the player fetches the recording by URL: it needs the token there too
            query[TOKEN_QUERY] = token
        return RedirectResponse(f"{request.url.path}?{urlencode(query, safe='/')}")
    return HTMLResponse(viser_client_html())


@socket_router.websocket("/api/live")
async def live(
    websocket: WebSocket, session_id: str | None = None, since: Annotated[int | None, Query(ge=0)] = None
) -> None:
    bus: LiveBus = websocket.app.state.bus
    await websocket.accept()
    try:
        authorize(websocket, Scope.read)
    except AuthError as error:  # accepted first, so that a browser sees why: 4401 no valid token, 4403 scope
        await websocket.close(code=4000 + error.status_code, reason=error.detail)
        return
    await websocket.send_json({"type": "schema", "session_id": bus.session_id, "seq": bus.last_seq, "messages": SCHEMA})
    cursor = bus.last_seq
    if since is not None:
        if session_id == bus.session_id:
            cursor = since
        else:
            await websocket.send_json({"type": "gap", "reason": "restart", "session_id": bus.session_id})
    quiet = 0.0
    try:
        while True:
            backlog = bus.since(cursor)
            if backlog.gap_from is not None:
                await websocket.send_json(
                    {"type": "gap", "reason": "overrun", "from": backlog.gap_from, "to": backlog.gap_to}
                )
            if backlog.messages:
                cursor = backlog.messages[-1]["seq"]
                await websocket.send_json({"type": "batch", "seq": cursor, "items": backlog.messages})
                quiet = 0.0
            elif quiet >= HEARTBEAT_S:
                await websocket.send_json({"type": "heartbeat", "seq": cursor})
                quiet = 0.0
            await asyncio.sleep(BATCH_INTERVAL_S)
            quiet += BATCH_INTERVAL_S
    except (WebSocketDisconnect, RuntimeError):
        return
