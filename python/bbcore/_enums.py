"""Codes of the engine's arrays as IntEnums: ``SimResult.modes``, the events' ``from``/``to``
and the sweeps' ``segment_outcomes``."""
from __future__ import annotations

from enum import IntEnum

__all__ = ["Mode", "Outcome"]


class Mode(IntEnum):
    """A mode code of the hybrid plant (``SimResult.modes``, an event's ``from`` and ``to``).

    Bits 0-1 are the band (He Zhen eqs. 6-9): 0 ``HOLD`` (the beam angle moves inside the
    play, the ball sees a held angle), 1 ``CONTACT_PLUS`` and 2 ``CONTACT_MINUS`` (the
    play's upper or lower edge drives the ball's angle), 3 ``OMEGA`` (inside the deadzone:
    the ball sees zero); bit 2 (4) the beam is stuck by its dry friction; bit 3 (8) the ball
    is stuck. A plant with no band is always in ``HOLD`` for its band bits.
    """

    HOLD = 0
    CONTACT_PLUS = 1
    CONTACT_MINUS = 2
    OMEGA = 3
    HOLD_BEAM_STUCK = 4
    CONTACT_PLUS_BEAM_STUCK = 5
    CONTACT_MINUS_BEAM_STUCK = 6
    OMEGA_BEAM_STUCK = 7
    HOLD_BALL_STUCK = 8
    CONTACT_PLUS_BALL_STUCK = 9
    CONTACT_MINUS_BALL_STUCK = 10
    OMEGA_BALL_STUCK = 11
    HOLD_BEAM_BALL_STUCK = 12
    CONTACT_PLUS_BEAM_BALL_STUCK = 13
    CONTACT_MINUS_BEAM_BALL_STUCK = 14
    OMEGA_BEAM_BALL_STUCK = 15

    @property
    def band(self) -> "Mode":
        """The band's part alone (``HOLD``, ``CONTACT_PLUS``, ``CONTACT_MINUS``, ``OMEGA``)."""
        return Mode(int(self) & 3)

    @property
    def beam_stuck(self) -> bool:
        """Whether the beam is stuck (``coulomb_beam``)."""
        return bool(int(self) & 4)

    @property
    def ball_stuck(self) -> bool:
        """Whether the ball is stuck (``coulomb_ball``)."""
        return bool(int(self) & 8)


class Outcome(IntEnum):
    """The outcome of one half period of a square-wave reference (``segment_outcomes``):
    ``SETTLED`` when the beam angle's peak-to-peak over the last 3 s is below 2e-3 rad."""

    OSCILLATING = 0
    SETTLED = 1
