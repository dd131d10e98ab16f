"""Tire, rubber and tread presets (MODEL.md "Reference values from the paper").

A :class:`Preset` is a named set of :func:`rrm_fast.simulate` keyword arguments; its
:meth:`Preset.simulate` rolls it over a profile, with any argument overridden.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class Preset:
    """A named tire + rubber + model configuration.

    Attributes
    ----------
    name : str
    description : str
    radius, width : float  tire radius and width [m]
    load : float  normal load [N]
    speed : float  rolling speed [m s-1]
    K : float  rubber stiffness [N m-3]
    C : float  rubber viscosity [N s m-3]
    mu_loc : float  local friction coefficient [1]
    contact_length : float or None  apparent contact length [m]; None runs step 1
    """

    name: str
    description: str
    radius: float
    width: float
    load: float
    speed: float
    K: float
    C: float
    mu_loc: float = 1e-3
    contact_length: float | None = None
    extra: dict = field(default_factory=dict)

    def kwargs(self, **overrides) -> dict:
        """The keyword arguments of :func:`rrm_fast.simulate`, with ``overrides`` applied."""
        out = dict(radius=self.radius, width=self.width, load=self.load, speed=self.speed,
                   K=self.K, C=self.C, mu_loc=self.mu_loc, contact_length=self.contact_length,
                   **self.extra)
        out.update(overrides)
        return out

    def simulate(self, z, dx, **overrides):
        """Run :func:`rrm_fast.simulate` on profile ``z`` [m] at spacing ``dx`` [m]."""
        from .model import simulate

        return simulate(z, dx, **self.kwargs(**overrides))

    def with_(self, **changes) -> "Preset":
        """A copy with some fields changed."""
        return replace(self, **changes)


WS_CONE = Preset(
    name="ws_cone",
    description="one rubber cone of the Wehner/Schulze machine (mean radius 29 mm, "
                "392 N over three cones, 500 rpm at a track radius of 82.25 mm)",
    radius=0.029, width=0.060, load=392.0 / 3.0, speed=4.31, K=3.0e8, C=1.0e4, mu_loc=1e-3,
)

CAR = Preset(
    name="car",
    description="a passenger-car tire: R 0.3 m, width 0.2 m, 4 kN at 22 m/s, 0.12 m contact",
    radius=0.3, width=0.2, load=4000.0, speed=22.0, K=3.0e8, C=1.0e4, mu_loc=1e-3,
    contact_length=0.12,
)

PRESETS = {p.name: p for p in (WS_CONE, CAR)}
