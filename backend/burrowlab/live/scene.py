"""The 3D pose of the snake in its bed, in viser: one bridge from the live bus, one atomic update per frame.

The body's shape comes from the measured joint angles through the body's forward kinematics; it is placed in the
bed so that its middle sensor sits at the height the middle magnetometer measured. The three sensors are marked
with their heights. viser's Share button is off: nothing leaves the machine.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

import numpy as np

from burrowlab.live.bus import LiveBus
from burrowlab.robot.body import N_SEGMENTS, BodyGeometry, forward_kinematics
from burrowlab.sim.granular import BED_SIZE_M

log = logging.getLogger(__name__)

FRAME_S = 0.1
SEGMENT_SECTION_M = (0.036, 0.036)
SENSOR_NAMES = ("head", "middle", "tail")


def _wxyz(rotation: np.ndarray) -> tuple[float, float, float, float]:
    w = np.sqrt(max(1e-12, 1.0 + np.trace(rotation))) / 2.0
    return (
        float(w),
        float((rotation[2, 1] - rotation[1, 2]) / (4 * w)),
        float((rotation[0, 2] - rotation[2, 0]) / (4 * w)),
        float((rotation[1, 0] - rotation[0, 1]) / (4 * w)),
    )


class SnakeScene:
    """The bed, its magnet array, the five segments and the three sensors in one viser server's scene."""

    def __init__(self, server, geometry: BodyGeometry) -> None:  # type: ignore[no-untyped-def]
        self.server = server
        self.geometry = geometry
        scene = server.scene
        x, y, z = BED_SIZE_M
        scene.add_box(
            "/bed", color=(150, 120, 80), dimensions=(x, y, z), wireframe=True, position=(x / 2, y / 2, z / 2)
        )
        for i in range(12):  # the magnet array at the base
            scene.add_box(
                f"/magnets/{i}",
                color=(90, 90, 110),
                dimensions=(0.06, 0.01, 0.003),
                position=(x / 2 - 0.3 + 0.055 * i, y / 2, 0.0015),
            )
        self._segments = [
            scene.add_box(f"/snake/segment_{s}", color=(40, 140, 90), dimensions=(length, *SEGMENT_SECTION_M))
            for s, length in enumerate(geometry.segment_lengths_m)
        ]
        self._sensors = [scene.add_icosphere(f"/sensors/{n}", radius=0.012, color=(220, 60, 60)) for n in SENSOR_NAMES]
        self._labels = [scene.add_label(f"/sensors/{n}/label", f"{n}") for n in SENSOR_NAMES]
        self.frames = 0
        self.show(np.zeros(2 * N_SEGMENTS), np.full(3, 61.0))

    def show(self, positions_deg: np.ndarray, heights_cm: np.ndarray) -> None:
        """Pose the body from measured angles, at the measured middle height; one atomic update."""
        pose = forward_kinematics(positions_deg, self.geometry)
        middle = pose.midpoints[2]
        offset = np.array([BED_SIZE_M[0] / 2, BED_SIZE_M[1] / 2, heights_cm[1] / 100.0]) - middle
        points = (pose.joints[0], pose.midpoints[2], pose.joints[-1])
        with self.server.atomic():
            for handle, centre, rotation in zip(self._segments, pose.midpoints, pose.rotations, strict=True):
                handle.position = tuple(centre + offset)
                handle.wxyz = _wxyz(rotation)
            for sphere, label, point, name, height in zip(
                self._sensors, self._labels, points, SENSOR_NAMES, heights_cm, strict=True
            ):
                sphere.position = tuple(point + offset)
                label.position = tuple(point + offset + np.array([0.0, 0.0, 0.04]))
                label.text = f"{name}: {height:.1f} cm"
        self.frames += 1


class PoseScene:
    """The live view: a viser server whose scene follows the newest sample on the bus."""

    def __init__(self, *, bus: LiveBus, geometry: BodyGeometry, host: str, port: int) -> None:
        self._bus = bus
        self.geometry = geometry
        self._host, self._requested_port = host, port
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.server = None
        self.scene: SnakeScene | None = None

    @property
    def port(self) -> int:
        return self.server.get_port() if self.server is not None else 0

    @property
    def frames(self) -> int:
        return self.scene.frames if self.scene is not None else 0

    def start(self) -> None:
        import viser

        self.server = viser.ViserServer(host=self._host, port=self._requested_port, verbose=False)
        self.server.gui.configure_theme(show_share_button=False, show_logo=False)
        self.scene = SnakeScene(self.server, self.geometry)
        self._thread = threading.Thread(target=self._follow, name="viser-bridge", daemon=True)
        self._thread.start()
        log.info("3D view (viser) on port %d", self.port)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
        if self.server is not None:
            self.server.stop()

    def _follow(self) -> None:
        cursor = self._bus.last_seq
        while not self._stop.wait(FRAME_S):
            backlog = self._bus.since(cursor)
            if not backlog.messages:
                continue
            cursor = backlog.messages[-1]["seq"]
            samples = [m for m in backlog.messages if m["type"] == "sample"]
            if samples and self.scene is not None:  # only the newest pose matters
                latest = samples[-1]
                try:
                    self.scene.show(np.asarray(latest["pos_deg"]), np.asarray(latest["heights_cm"]))
                except Exception:
                    log.exception("could not update the 3D view")


class ReplayRecorder:
    """Turns a stored trial into a viser recording (.viser), played back by viser's own client with its play bar.

    One private viser server on loopback, used only to build recordings, one at a time.
    """

    def __init__(self, geometry: BodyGeometry) -> None:
        self.geometry = geometry
        self._lock = threading.Lock()
        self._server = None

    def record(self, positions_deg: np.ndarray, heights_cm: np.ndarray, period_s: float) -> bytes:
        import viser

        with self._lock:
            if self._server is None:
                self._server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
            self._server.scene.reset()
            scene = SnakeScene(self._server, self.geometry)
            serializer = self._server.get_scene_serializer()
            for angles, heights in zip(positions_deg, heights_cm, strict=True):
                scene.show(angles, heights)
                serializer.insert_sleep(period_s)
            return serializer.serialize()

    def close(self) -> None:
        if self._server is not None:
            self._server.stop()


def viser_client_html() -> bytes:
    """viser's single-file web client, which plays a recording named by its ?playbackPath= parameter."""
    import viser

    return (Path(viser.__file__).parent / "client" / "build" / "index.html").read_bytes()
