"""``WS /api/live``: a schema message first, then batches of sequenced messages about ten times a second.

Reconnect with ``?session_id=...&since=<last seq>`` to get what was missed from the bus's ring; a different
session id (the server restarted) or a backlog that has left the ring is announced with a ``gap`` message.
"""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Query, Request, WebSocket, WebSocketDisconnect

from burrowlab.errors import Unavailable
from burrowlab.live.bus import LiveBus
from burrowlab.robot.body import MOTOR_NAMES

router = APIRouter(tags=["live"])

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


@router.websocket("/api/live")
async def live(
    websocket: WebSocket, session_id: str | None = None, since: Annotated[int | None, Query(ge=0)] = None
) -> None:
    bus: LiveBus = websocket.app.state.bus
    await websocket.accept()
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
