"""The simulator behind the robot protocol: the runner cannot tell it from the real servos."""

from __future__ import annotations

import numpy as np

from burrowlab.hardware.protocol import Reading
from burrowlab.robot.body import N_MOTORS, BodyGeometry
from burrowlab.robot.seeding import trial_streams
from burrowlab.sim import Bed, BurrowSim, SimParams


class SimulatedRobot:
    """A granular-bed simulator. ``speed`` = 1 runs in real time, 0 as fast as possible."""

    kind = "sim"

    def __init__(
        self, *, speed: float = 1.0, params: SimParams | None = None, geometry: BodyGeometry | None = None
    ) -> None:
        if speed < 0:
            raise ValueError("simulator speed must be >= 0")
        self.time_scale = 0.0 if speed == 0 else 1.0 / speed
        self.params = params or SimParams()
        self.geometry = geometry or BodyGeometry()
        self._sim: BurrowSim | None = None

    def _require_sim(self) -> BurrowSim:
        if self._sim is None:
            raise RuntimeError("start_trial must be called first")
        return self._sim

    def start_trial(self, *, seed: int, rate_hz: float) -> None:
        streams = trial_streams(seed)
        bed = Bed.draw(self.params, streams.bed)
        self._sim = BurrowSim(bed=bed, noise=streams.noise, params=self.params, geometry=self.geometry)

    def move(self, goal_deg: np.ndarray) -> None:
        goal = np.asarray(goal_deg, dtype=float)
        if goal.shape != (N_MOTORS,):
            raise ValueError(f"expected {N_MOTORS} goal angles, got shape {goal.shape}")
        self._require_sim().set_goal(goal)

    def advance_to(self, t_s: float) -> None:
        self._require_sim().advance_to(t_s)

    def read(self) -> Reading:
        sim = self._require_sim()
        r = sim.read()
        return Reading(
            t_s=sim.state.t_s,
            positions_deg=r.joints_deg,
            fields_ut=r.fields_ut,
            quaternion_wxyz=r.quaternion_wxyz,
            accel_m_s2=r.accel_m_s2,
            gyro_rad_s=r.gyro_rad_s,
        )

    def end_trial(self) -> None:
        self._sim = None

    def emergency_stop(self) -> None:
        self._sim = None

    def close(self) -> None:
        self._sim = None
