"""The robot itself: what it is and how it is, the emergency stop, and a reboot after a hardware alert."""

from __future__ import annotations

from fastapi import APIRouter

from burrowlab.auth.deps import ADMIN, OPERATE, READ
from burrowlab.deps import RunnerDep
from burrowlab.errors import API_RESPONSES, Conflict, documented

router = APIRouter(prefix="/api/robot", tags=["robot"], dependencies=[READ], responses=API_RESPONSES)


def _describe(runner: RunnerDep) -> dict:
    robot = runner.robot
    state, current = runner.state()
    body: dict = {"kind": robot.kind, "estop": runner.estopped, "queue": str(state), "current_trial_id": current}
    alert = getattr(robot, "alert", None)
    body["alert"] = (
        None
        if alert is None
        else {"motor": alert.motor, "id": alert.servo_id, "bits": alert.bits, "description": alert.description}
    )
    stats = getattr(robot, "sensor_stats", None)
    body["sensor_link"] = stats() if stats is not None else None
    return body


@router.get("")
def robot_status(runner: RunnerDep) -> dict:
    """The robot the runner drives: kind, e-stop, a latched hardware alert, and the sensor link's counters."""
    return _describe(runner)


@router.post("/estop", dependencies=[OPERATE])
def emergency_stop(runner: RunnerDep) -> dict:
    """Latch the emergency stop: the running trial ends now (aborted), torque goes off, no trial runs until cleared."""
    stopped = runner.estop()
    return {**_describe(runner), "aborted_trial_id": stopped}


@router.post("/estop/clear", dependencies=[OPERATE])
def clear_emergency_stop(runner: RunnerDep) -> dict:
    """Unlatch the emergency stop; the queue carries on (unless it was paused)."""
    runner.clear_estop()
    return _describe(runner)


@router.post("/reboot", dependencies=[ADMIN], responses=documented(409))
def reboot(runner: RunnerDep) -> dict:
    """Reboot every servo and apply the settings again, clearing a latched hardware alert. 409 while a trial runs."""
    if runner.state()[1] is not None:
        raise Conflict("a trial is running: abort it or wait for it to end before rebooting the robot")
    reboot_robot = getattr(runner.robot, "reboot", None)
    if reboot_robot is None:
        raise Conflict(f"the {runner.robot.kind} robot has nothing to reboot")
    reboot_robot()
    return _describe(runner)
