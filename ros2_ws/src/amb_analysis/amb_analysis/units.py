"""Unit conversions at the edges of the analyses (SI inside, rpm and Hz only for people).

The one place amb_analysis defines them; every module of the package imports from here.
"""

from __future__ import annotations

import math

#: rad/s per rpm: ``omega = n_rpm * RPM``.
RPM = math.pi / 30.0
#: rpm per rad/s: ``n_rpm = omega * RPM_PER_RAD_S``.
RPM_PER_RAD_S = 30.0 / math.pi
#: rad/s per Hz.
HZ = 2.0 * math.pi


def rpm_to_rad_s(rpm):
    """Speed [rpm] to [rad/s] (scalars or arrays)."""
    return rpm * RPM


def rad_s_to_rpm(omega):
    """Speed [rad/s] to [rpm] (scalars or arrays)."""
    return omega * RPM_PER_RAD_S


def rad_s_to_hz(omega):
    """Angular frequency [rad/s] to [Hz]."""
    return omega / HZ
