"""The swarm frame: one local North-East-Down frame about a geodetic origin, shared by every vehicle.

Positions of the control core are the first n axes of this frame (x north, y east, in metres; the
copter scenarios fly the horizontal plane, n = 2, with altitude held per vehicle). MAVLink's
LOCAL_POSITION_NED is the same kind of frame about each vehicle's own EKF origin, so a vehicle's
position in the swarm frame is its local position plus the offset of its origin from the swarm's:
there is no rotation between them, and a velocity is the same vector in both.

Offsets use the local flat-earth approximation on the WGS-84 ellipsoid (meridian and prime-vertical
radii of curvature at the origin's latitude): under 1 mm of error per 100 m of offset, far below
what a GPS or a formation cares about, for swarms spread over a few kilometres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WGS84_A = 6378137.0  # semi-major axis (m)
WGS84_E2 = 6.69437999014e-3  # first eccentricity squared


@dataclass(frozen=True)
class GeoPoint:
    """A geodetic point: latitude and longitude (degrees), altitude (m above mean sea level)."""

    lat: float
    lon: float
    alt: float = 0.0

    @classmethod
    def from_mavlink(cls, lat_e7: int, lon_e7: int, alt_mm: int) -> GeoPoint:
        """From MAVLink's integer fields (degE7, degE7, mm), as GPS_GLOBAL_ORIGIN, HOME_POSITION and
        GLOBAL_POSITION_INT carry them."""
        return cls(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3)


def _radii(lat_deg: float) -> tuple[float, float]:
    """Meridian (north) and prime-vertical (east) radii of curvature at a latitude (m)."""
    s = math.sin(math.radians(lat_deg))
    w = 1.0 - WGS84_E2 * s * s
    return WGS84_A * (1.0 - WGS84_E2) / w**1.5, WGS84_A / math.sqrt(w)


def ned_of(origin: GeoPoint, point: GeoPoint) -> np.ndarray:
    """``point`` in the NED frame about ``origin``, shape (3,) (m)."""
    r_north, r_east = _radii(origin.lat)
    north = math.radians(point.lat - origin.lat) * r_north
    east = math.radians(point.lon - origin.lon) * r_east * math.cos(math.radians(origin.lat))
    return np.array([north, east, origin.alt - point.alt])


def geo_of(origin: GeoPoint, ned: np.ndarray) -> GeoPoint:
    """The geodetic point at ``ned`` (shape (2,) or (3,), m) in the NED frame about ``origin``."""
    r_north, r_east = _radii(origin.lat)
    down = float(ned[2]) if len(ned) > 2 else 0.0
    return GeoPoint(origin.lat + math.degrees(float(ned[0]) / r_north),
                    origin.lon + math.degrees(float(ned[1]) / (r_east * math.cos(math.radians(origin.lat)))),
                    origin.alt - down)
