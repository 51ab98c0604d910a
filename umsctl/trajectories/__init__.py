"""Desired trajectories :math:`X_d(t)` (Eq. 5) for tracking controllers."""

from umsctl.trajectories.base import Reference, Regulation

__all__ = ["Reference", "Regulation"]
