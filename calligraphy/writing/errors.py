"""What writing a user's input can refuse, as one line for the user: ``WriteError`` and the checks of the settings."""

from __future__ import annotations

import math

from envs import UnreachableWaypointError
from envs.trajectory import PROFILES, JointSpeedError, TrajectoryTooLongError


class WriteError(RuntimeError):
    """A stroke that cannot be written (bad image, bad run folder, unknown class...), for the user."""


def as_write_error(make, *args):
    """Run a trajectory builder; a stroke the arm cannot follow becomes a ``WriteError`` for the user."""
    try:
        return make(*args)
    except (UnreachableWaypointError, JointSpeedError) as e:
        raise WriteError(str(e)) from None
    except TrajectoryTooLongError as e:  # the trajectory's max_samples is the write's limits.max_samples
        raise WriteError(str(e).replace("max_samples", "limits.max_samples")) from None


def check_number(name: str, value, allow_none: bool = False) -> float | None:
    """``value`` as a finite number > 0 (or None where ``allow_none``), else a WriteError naming the setting."""
    if value is None and allow_none:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not number > 0 or math.isinf(number):
        raise WriteError(f"{name} must be a number > 0{' (or null)' if allow_none else ''}, got {value!r}")
    return number


def check_settings(control_rate_hz, speed_m_s, duration_s, profile, invert) -> tuple[float, float, float | None]:
    """The time law's settings and ``invert`` checked: (control rate, speed, duration), as numbers."""
    rate = check_number("control_rate_hz", control_rate_hz)
    duration = check_number("duration_s", duration_s, allow_none=True)
    speed = check_number("speed_m_s", speed_m_s) if duration is None else speed_m_s  # unused when duration is set
    if profile not in PROFILES:
        raise WriteError(f"unknown profile {profile!r}; expected one of {PROFILES}")
    if invert != "auto" and not isinstance(invert, bool):
        raise WriteError(f"invert must be auto, true or false, got {invert!r}")
    return rate, speed, duration
