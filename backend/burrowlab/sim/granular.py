"""A reduced-order model of the snake burrowing into packing peanuts (DESIGN.md section 6).

The body keeps its centroid fixed in x and y at the centre of the bed and moves only vertically; its shape
comes from the servos through forward kinematics. Three effects decide how deep it gets:

* **Support** from resistive force theory (Li, Zhang & Goldman 2013): a segment at depth d below the surface
  and inclined by β to the horizontal carries ζ·α(β)·d·L·w, with α(β) = 0.564 + 0.436·cos 2β (N/cm³), so a
  flat segment is held about eight times more strongly than a vertical one.
* **Fluidisation**: moving segments agitate the grains in their 2.5 cm voxel (f += k·|Δp|, f decays as
  e^{−t/τ}); agitated medium holds a segment (1 − 0.9·f) as strongly (Darbois Texier et al. 2017). Periodic
  gaits revisit their own voxels and sink in a self-fluidised tube; random gaits keep meeting fresh medium.
* **Ratchet**: fast upward segment motion lets grains fall into the void beneath (Rosato et al. 1987), which
  lifts the body at v↑ = k_r·mean(u²/(u + u_c)).

The body sinks at v↓ = v0·max(0, 1 − F/mg); the medium stiffens towards the floor (Stone et al. 2004) by
(1 + b·e^{−z/ℓ}). Each trial draws its own bed: ζ, χ (packing), b, ℓ and a layered strength profile s(z).
Fields follow the paper's fit: ||B|| = 8333/H along the world's −z, seen in each sensor's frame, plus noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from burrowlab.robot.body import N_MOTORS, BodyGeometry, clip_joint, forward_kinematics
from burrowlab.robot.seeding import trial_streams
from burrowlab.robot.sensing import PAPER_K

GRAVITY = 9.81
BED_SIZE_M = (1.8288, 0.9144, 0.6096)  # 6 ft x 3 ft x 2 ft raised garden bed
SEGMENT_WIDTH_CM = 3.6
MIN_SENSOR_HEIGHT_CM = 0.5


@dataclass(frozen=True)
class SimParams:
    """Model constants.

    The prototype's values from DESIGN.md, except agitation (2.5 → 20 per metre of segment travel) and the
    ratchet gain (0.12 → 0.3): this model integrates in 50 ms steps and agitates one voxel per segment, and with
    the prototype's gains every gait stayed within 3 cm of a still robot. With these, over 8 seeds at 2.53 Hz
    (middle sensor, cm): still 46, random 31, sinusoid 24, ε-greedy 30, fold to ±110° with a yaw wriggle 17,
    close to the prototype's 46.6 / 29.6 / 25.8 / - / 16.8 (tests/sim/test_granular.py checks the ordering).
    """

    mass_kg: float = 0.75
    surface_m: float = 0.61
    zeta: float = 0.004
    v0_m_s: float = 0.05
    tau_s: float = 4.0
    agitation_per_m: float = 20.0
    ratchet_k: float = 0.3
    ratchet_uc_m_s: float = 0.15
    floor_b: float = 30.0
    floor_length_m: float = 0.05
    servo_speed_rad_s: float = 5.1
    voxel_m: float = 0.025
    max_step_s: float = 0.05
    field_noise_ut: float = 0.5
    accel_noise_m_s2: float = 0.05
    gyro_noise_rad_s: float = 0.01
    field_k: float = PAPER_K


@dataclass(frozen=True)
class Bed:
    """What differs from one trial's bed of peanuts to the next."""

    zeta: float
    packing_chi: float
    floor_b: float
    floor_length_m: float
    layer_heights_m: np.ndarray  # knots of the strength profile s(z)
    layer_strength: np.ndarray  # s at each knot, within 1 ± 15 %

    @classmethod
    def draw(cls, params: SimParams, rng: np.random.Generator) -> Bed:
        knots = np.arange(0.0, BED_SIZE_M[2] + 0.05, 0.05)
        return cls(
            zeta=params.zeta * rng.lognormal(0.0, 0.25),
            packing_chi=rng.uniform(0.0, 0.4),
            floor_b=params.floor_b * rng.lognormal(0.0, 0.2),
            floor_length_m=params.floor_length_m * rng.lognormal(0.0, 0.2),
            layer_heights_m=knots,
            layer_strength=rng.uniform(0.85, 1.15, size=knots.size),
        )

    def strength(self, z_m: np.ndarray) -> np.ndarray:
        return np.interp(z_m, self.layer_heights_m, self.layer_strength)


@dataclass
class SimState:
    t_s: float
    joints_rad: np.ndarray  # (10,) measured servo angles
    goal_rad: np.ndarray  # (10,)
    centroid_z_m: float
    midpoints_m: np.ndarray  # (5, 3) world positions of the segment midpoints
    fluid: dict[tuple[int, int, int], tuple[float, float]] = field(default_factory=dict)  # voxel -> (f, t)


@dataclass(frozen=True)
class SimReading:
    joints_deg: np.ndarray  # (10,)
    sensor_heights_cm: np.ndarray  # (3,) head, middle, tail
    fields_ut: np.ndarray  # (3, 3) head (the IMU's magnetometer), middle, tail; sensor frames
    quaternion_wxyz: np.ndarray  # (4,) head orientation
    accel_m_s2: np.ndarray  # (3,)
    gyro_rad_s: np.ndarray  # (3,)


def attack_coefficient(beta_rad: np.ndarray) -> np.ndarray:
    """RFT vertical stress per unit depth (N/cm³) of a plate inclined by β, intruding downwards."""
    return 0.564 + 0.436 * np.cos(2.0 * beta_rad)


class BurrowSim:
    """One trial in one bed. Deterministic given the bed and the noise generator.

    Drive it with ``set_goal`` (joint degrees) and ``advance_to`` (trial seconds); ``read`` samples the
    servos, the IMU and the three magnetometers at the current time.
    """

    def __init__(
        self,
        *,
        bed: Bed,
        noise: np.random.Generator,
        params: SimParams | None = None,
        geometry: BodyGeometry | None = None,
    ) -> None:
        self.params = params or SimParams()
        self.geometry = geometry or BodyGeometry()
        self.bed = bed
        self._noise = noise
        self._lengths_cm = 100.0 * np.asarray(self.geometry.segment_lengths_m)
        self._xy = np.array([BED_SIZE_M[0] / 2, BED_SIZE_M[1] / 2])
        zeros = np.zeros(N_MOTORS)
        shape = self._shape(zeros)
        self.state = SimState(
            t_s=0.0,
            joints_rad=zeros.copy(),
            goal_rad=zeros.copy(),
            centroid_z_m=self.params.surface_m,
            midpoints_m=self._place(shape[0], self.params.surface_m),
        )
        self._last_head_rotation = shape[2][0]
        self._last_read_t = 0.0

    def _shape(self, joints_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment midpoints and joints relative to the body centroid, and segment rotations."""
        pose = forward_kinematics(np.degrees(joints_rad), self.geometry)
        mids = pose.midpoints
        centre = mids.mean(axis=0)
        return mids - centre, pose.joints - centre, pose.rotations

    def _place(self, relative: np.ndarray, centroid_z: float) -> np.ndarray:
        world = relative.copy()
        world[:, :2] += self._xy
        world[:, 2] += centroid_z
        return world

    def set_goal(self, joints_deg: np.ndarray) -> None:
        self.state.goal_rad = np.radians(clip_joint(np.asarray(joints_deg, dtype=float)))

    def advance_to(self, t_s: float) -> None:
        while self.state.t_s < t_s - 1e-12:
            self._step(min(self.params.max_step_s, t_s - self.state.t_s))

    def _agitate(self, points: np.ndarray, displacement_m: np.ndarray, t: float) -> np.ndarray:
        """Add agitation to each segment's voxel and return its fluidisation f after decay."""
        p = self.params
        fluid = self.state.fluid
        cells = np.floor(points / p.voxel_m).astype(int)
        result = np.empty(len(points))
        for i, cell in enumerate(map(tuple, cells)):
            f_old, t_old = fluid.get(cell, (0.0, t))
            f_new = min(1.0, f_old * np.exp(-(t - t_old) / p.tau_s) + p.agitation_per_m * displacement_m[i])
            fluid[cell] = (f_new, t)
            result[i] = f_new
        return result

    def _step(self, h: float) -> None:
        p, s, bed = self.params, self.state, self.bed
        max_move = p.servo_speed_rad_s * h
        s.joints_rad = s.joints_rad + np.clip(s.goal_rad - s.joints_rad, -max_move, max_move)
        s.t_s += h

        mids_rel, _, rotations = self._shape(s.joints_rad)
        moved = self._place(mids_rel, s.centroid_z_m)
        displacement = moved - s.midpoints_m
        fluid = self._agitate(moved, np.linalg.norm(displacement, axis=1), s.t_s)

        z = moved[:, 2]
        depth_cm = 100.0 * np.maximum(0.0, p.surface_m - z)
        beta = np.arcsin(np.clip(np.abs(rotations[:, 2, 0]), 0.0, 1.0))
        height = np.maximum(z, 0.0)
        support = (
            bed.zeta
            * attack_coefficient(beta)
            * depth_cm
            * self._lengths_cm
            * SEGMENT_WIDTH_CM
            * (1.0 - 0.9 * fluid)
            * (1.0 + bed.packing_chi)
            * bed.strength(height)
            * (1.0 + bed.floor_b * np.exp(-height / bed.floor_length_m))
        ).sum()
        v_down = p.v0_m_s * max(0.0, 1.0 - support / (p.mass_kg * GRAVITY))
        upward = np.maximum(0.0, displacement[:, 2]) / h
        v_up = p.ratchet_k * float(np.mean(upward**2 / (upward + p.ratchet_uc_m_s)))
        centroid = s.centroid_z_m + (v_up - v_down) * h
        lowest_rel = float(mids_rel[:, 2].min())
        # The ratchet only fills voids under a buried body: it never lifts the body above the surface.
        centroid = min(centroid, max(s.centroid_z_m, p.surface_m))
        centroid = max(centroid, 0.01 - lowest_rel)  # the floor is hard
        s.centroid_z_m = centroid
        s.midpoints_m = self._place(mids_rel, centroid)

    def read(self) -> SimReading:
        p, s = self.params, self.state
        mids_rel, joints_rel, rotations = self._shape(s.joints_rad)
        head = joints_rel[0, 2]
        tail = joints_rel[-1, 2]
        middle = mids_rel[2, 2]
        heights_cm = np.maximum(MIN_SENSOR_HEIGHT_CM, 100.0 * (s.centroid_z_m + np.array([head, middle, tail])))
        sensor_rotations = (rotations[0], rotations[2], rotations[4])
        norms = p.field_k / heights_cm
        world_field = np.zeros((3, 3))
        world_field[:, 2] = -norms
        fields = np.stack([r.T @ b for r, b in zip(sensor_rotations, world_field, strict=True)])
        fields += self._noise.normal(0.0, p.field_noise_ut, size=fields.shape)

        head_rotation = rotations[0]
        accel = head_rotation.T @ np.array([0.0, 0.0, GRAVITY])
        accel += self._noise.normal(0.0, p.accel_noise_m_s2, size=3)
        dt = s.t_s - self._last_read_t
        gyro = _rotation_vector(self._last_head_rotation.T @ head_rotation) / dt if dt > 0 else np.zeros(3)
        gyro += self._noise.normal(0.0, p.gyro_noise_rad_s, size=3)
        self._last_head_rotation, self._last_read_t = head_rotation, s.t_s
        return SimReading(
            joints_deg=np.degrees(s.joints_rad),
            sensor_heights_cm=heights_cm,
            fields_ut=fields,
            quaternion_wxyz=_quaternion(head_rotation),
            accel_m_s2=accel,
            gyro_rad_s=gyro,
        )


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    cos_angle = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    if angle < 1e-9:
        return 0.5 * axis
    return axis * (angle / (2.0 * np.sin(angle)))


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    w = np.sqrt(max(0.0, 1.0 + np.trace(rotation))) / 2.0
    if w < 1e-6:  # a half turn: take the largest diagonal term instead
        i = int(np.argmax(np.diag(rotation)))
        j, k = (i + 1) % 3, (i + 2) % 3
        r = np.sqrt(max(0.0, 1.0 + rotation[i, i] - rotation[j, j] - rotation[k, k]))
        q = np.empty(4)
        q[0] = (rotation[k, j] - rotation[j, k]) / (2 * r)
        q[1 + i] = r / 2
        q[1 + j] = (rotation[j, i] + rotation[i, j]) / (2 * r)
        q[1 + k] = (rotation[k, i] + rotation[i, k]) / (2 * r)
        return q
    return np.array(
        [
            w,
            (rotation[2, 1] - rotation[1, 2]) / (4 * w),
            (rotation[0, 2] - rotation[2, 0]) / (4 * w),
            (rotation[1, 0] - rotation[0, 1]) / (4 * w),
        ]
    )


def simulate(commands_deg: np.ndarray, *, seed: int, rate_hz: float, params: SimParams | None = None) -> np.ndarray:
    """Play a command sequence in the bed of ``seed``: (n, 3) head/middle/tail heights (cm), each read one period
    after its command, as the runner records them."""
    params = params or SimParams()
    streams = trial_streams(seed)
    sim = BurrowSim(bed=Bed.draw(params, streams.bed), noise=streams.noise, params=params)
    heights = np.empty((len(commands_deg), 3))
    for k, command in enumerate(commands_deg):
        sim.set_goal(command)
        sim.advance_to((k + 1) / rate_hz)
        heights[k] = sim.read().sensor_heights_cm
    return heights
