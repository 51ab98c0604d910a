"""Feedback controllers: block backstepping (Eq. 5-20) and the PD, SMC and LQR baselines."""

from umsctl.controllers.base import Controller

__all__ = ["Controller"]
