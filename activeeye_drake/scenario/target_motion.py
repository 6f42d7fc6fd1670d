"""How the target disk moves (the scenario's ``target_motion``), by YAML tag.

The paper's target stands still (``!Still {}``, the default). The others move
it by a translation in the world frame, from the pose the seed drew (its
orientation is kept):

- ``!Line {velocity_mm_s: [vx, vy, vz], start_s: T}``: constant velocity
  from time T;
- ``!Circle {radius_mm: R, period_s: P, normal: [nx, ny, nz]}``: round the
  drawn pose, in the plane of that normal, starting at ``R e1`` (``e1`` the
  plane's direction nearest the world's +x... see :func:`circle_axes`) and
  turning right-handed about the normal;
- ``!Jump {offset_mm: [dx, dy, dz], at_s: T}``: one step at T.

Each is its own path: :meth:`offset_m` and :meth:`velocity_m_s` at a time,
plain numbers.
"""

import dataclasses as dc
import math
import typing

import numpy as np

from activeeye_drake.field_checks import Check, at_least, checked, is_finite, positive


def _vector(default: list[float], nonzero: bool = False):
    def allows(v) -> bool:
        return (len(v) == 3 and all(is_finite(x) for x in v)
                and (not nonzero or any(x != 0 for x in v)))
    return checked(default_factory=lambda: list(default), check=Check(
        allows, "must be 3 numbers, not all zero" if nonzero else "must be 3 numbers"))


@dc.dataclass
class Still:
    """The paper's target: it does not move (YAML ``!Still {}``)."""

    moves: typing.ClassVar[bool] = False

    def offset_m(self, t: float) -> np.ndarray:
        return np.zeros(3)

    def velocity_m_s(self, t: float) -> np.ndarray:
        return np.zeros(3)

    def travel_m(self, until_s: float) -> float:
        """How far the target goes from its drawn pose by ``until_s``, at most, m."""
        return 0.0

    def describe(self) -> str:
        return "still"


@dc.dataclass
class Line:
    """Constant velocity in the world frame from ``start_s`` (YAML
    ``!Line {velocity_mm_s: [0, 2, 0]}``)."""

    velocity_mm_s: list[float] = _vector([0.0, 0.0, 0.0])
    start_s: float = at_least(0.0, 0, "must be >= 0")

    moves: typing.ClassVar[bool] = True

    def offset_m(self, t: float) -> np.ndarray:
        return 1e-3 * np.asarray(self.velocity_mm_s, float) * max(0.0, t - self.start_s)

    def velocity_m_s(self, t: float) -> np.ndarray:
        return (1e-3 * np.asarray(self.velocity_mm_s, float) if t >= self.start_s
                else np.zeros(3))

    def travel_m(self, until_s: float) -> float:
        return float(np.linalg.norm(self.offset_m(until_s)))

    def describe(self) -> str:
        v = np.asarray(self.velocity_mm_s, float)
        return f"line {np.linalg.norm(v):g} mm/s along {np.round(v, 3).tolist()}"


def circle_axes(normal) -> "tuple[np.ndarray, np.ndarray]":
    """Two unit vectors spanning the plane of ``normal``, ``(e1, e2)`` with
    ``e1 x e2`` along the normal: ``e1`` the world's +x projected into the
    plane (the world's +y where the normal is along x)."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    seed = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = seed - (seed @ n) * n
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


@dc.dataclass
class Circle:
    """Round the drawn pose at constant speed (YAML ``!Circle {radius_mm: 20,
    period_s: 20, normal: [1, 0, 0]}``: in the plane facing the head)."""

    radius_mm: float = at_least(20.0, 0, "must be >= 0")
    period_s: float = positive(20.0, "must be a positive number (s)")
    normal: list[float] = _vector([1.0, 0.0, 0.0], nonzero=True)

    moves: typing.ClassVar[bool] = True

    def _phase(self, t: float) -> float:
        return 2.0 * math.pi * t / self.period_s

    def offset_m(self, t: float) -> np.ndarray:
        e1, e2 = circle_axes(self.normal)
        a = self._phase(t)
        return 1e-3 * self.radius_mm * (math.cos(a) * e1 + math.sin(a) * e2)

    def velocity_m_s(self, t: float) -> np.ndarray:
        e1, e2 = circle_axes(self.normal)
        a, w = self._phase(t), 2.0 * math.pi / self.period_s
        return 1e-3 * self.radius_mm * w * (-math.sin(a) * e1 + math.cos(a) * e2)

    def travel_m(self, until_s: float) -> float:
        return 1e-3 * self.radius_mm

    def describe(self) -> str:
        speed = 2.0 * math.pi * self.radius_mm / self.period_s
        return f"circle {self.radius_mm:g} mm every {self.period_s:g} s ({speed:.2g} mm/s)"


@dc.dataclass
class Jump:
    """One step of ``offset_mm`` at ``at_s`` (YAML ``!Jump {offset_mm: [0, 10,
    0], at_s: 8}``)."""

    offset_mm: list[float] = _vector([0.0, 10.0, 0.0])
    at_s: float = at_least(8.0, 0, "must be >= 0")

    moves: typing.ClassVar[bool] = True

    def offset_m(self, t: float) -> np.ndarray:
        return 1e-3 * np.asarray(self.offset_mm, float) * (1.0 if t >= self.at_s else 0.0)

    def velocity_m_s(self, t: float) -> np.ndarray:
        return np.zeros(3)

    def travel_m(self, until_s: float) -> float:
        return float(np.linalg.norm(self.offset_m(until_s)))

    def describe(self) -> str:
        return f"jump {np.round(self.offset_mm, 3).tolist()} mm at {self.at_s:g} s"


TargetMotion = typing.Union[Still, Line, Circle, Jump]
TARGET_MOTIONS = (Still, Line, Circle, Jump)

# How far a moving target may go from the pose its seed drew during a trial
# (by trial.max_sim_time_s), m: the disk's own size twice over, inside the
# +-5 cm the seeds draw it in and the arm's reach round the target's stand.
MAX_TARGET_TRAVEL_M = 0.25
