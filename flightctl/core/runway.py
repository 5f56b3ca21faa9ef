"""Runways and the runway frame (pure computation).

Runway frame: origin at the landing threshold on the runway surface; x along the
centreline in the landing direction, y to the right of the centreline, h up
(height above the runway's elevation, measured along the local geodetic
vertical). Positions are exact on the WGS-84 ellipsoid: geodetic position ->
ECEF -> east/north/up at the threshold -> rotated by the runway's true heading.
Height is geodetic height minus the runway elevation, so the Earth's curvature
does not leak into h at TAEM distances (2,000 ft at 50 nmi in a flat-plane
approximation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FT_PER_M = 1.0 / 0.3048
WGS84_A_FT = 6378137.0 * FT_PER_M
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
DEG = math.pi / 180.0


@dataclass(frozen=True)
class Runway:
    """A runway: its landing threshold, true heading, elevation and size."""

    id: str
    name: str
    threshold_lat_deg: float
    threshold_lon_deg: float
    elevation_ft: float
    heading_true_deg: float
    length_ft: float
    width_ft: float
    note: str = ""

    def __post_init__(self):
        if not -90.0 <= self.threshold_lat_deg <= 90.0:
            raise ValueError(f"runway {self.id}: threshold_lat_deg = {self.threshold_lat_deg} is out of range [-90, 90]")
        if not 0.0 <= self.heading_true_deg < 360.0:
            raise ValueError(f"runway {self.id}: heading_true_deg = {self.heading_true_deg} is out of range [0, 360)")
        if self.length_ft <= 0 or self.width_ft <= 0:
            raise ValueError(f"runway {self.id}: length_ft and width_ft must be positive")


def geodetic_to_ecef_ft(lat_deg: float, lon_deg: float, h_ft: float) -> tuple[float, float, float]:
    slat, clat = math.sin(lat_deg * DEG), math.cos(lat_deg * DEG)
    slon, clon = math.sin(lon_deg * DEG), math.cos(lon_deg * DEG)
    n = WGS84_A_FT / math.sqrt(1.0 - WGS84_E2 * slat * slat)
    return ((n + h_ft) * clat * clon, (n + h_ft) * clat * slon, (n * (1.0 - WGS84_E2) + h_ft) * slat)


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """ECEF (ft) to geodetic latitude, longitude (deg) and height (ft); Bowring iteration."""
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - WGS84_E2))
    h = 0.0
    for _ in range(8):
        s = math.sin(lat)
        n = WGS84_A_FT / math.sqrt(1.0 - WGS84_E2 * s * s)
        h = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + h)))
    return lat / DEG, lon / DEG, h


_sin, _cos, _sqrt, _atan2 = math.sin, math.cos, math.sqrt, math.atan2


class RunwayFrame:
    """Conversions between geodetic coordinates and the runway frame of one runway."""

    def __init__(self, runway: Runway):
        self.runway = runway
        lat0, lon0 = runway.threshold_lat_deg * DEG, runway.threshold_lon_deg * DEG
        self._origin = geodetic_to_ecef_ft(runway.threshold_lat_deg, runway.threshold_lon_deg, runway.elevation_ft)
        sl, cl, so, co = math.sin(lat0), math.cos(lat0), math.sin(lon0), math.cos(lon0)
        # Rows: east, north, up unit vectors at the threshold, in ECEF.
        self._east = (-so, co, 0.0)
        self._north = (-sl * co, -sl * so, cl)
        self._up = (cl * co, cl * so, sl)
        h = runway.heading_true_deg * DEG
        self._ch, self._sh = math.cos(h), math.sin(h)
        # state()'s constants in one tuple (one unpacking per call)
        self._state_consts = (*self._origin, *self._east[:2], *self._north, self._ch, self._sh)

    # east/north <-> runway x/y: x = n cos(h) + e sin(h), y = -n sin(h) + e cos(h)
    def _en_to_xy(self, e: float, n: float) -> tuple[float, float]:
        return n * self._ch + e * self._sh, -n * self._sh + e * self._ch

    def _xy_to_en(self, x: float, y: float) -> tuple[float, float]:
        return x * self._sh + y * self._ch, x * self._ch - y * self._sh

    def position(self, lat_deg: float, lon_deg: float, h_sl_ft: float) -> tuple[float, float, float]:
        """(x_rwy_ft, y_rwy_ft, h_rwy_ft) of a geodetic position."""
        px, py, pz = geodetic_to_ecef_ft(lat_deg, lon_deg, h_sl_ft)
        dx, dy, dz = px - self._origin[0], py - self._origin[1], pz - self._origin[2]
        ex, ey, ez = self._east
        nx, ny, nz = self._north
        e = ex * dx + ey * dy
        n = nx * dx + ny * dy + nz * dz
        x, y = self._en_to_xy(e, n)
        return x, y, h_sl_ft - self.runway.elevation_ft

    def geodetic(self, x_rwy_ft: float, y_rwy_ft: float, h_rwy_ft: float) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, h_sl_ft) of a runway-frame position (inverse of :meth:`position`)."""
        e, n = self._xy_to_en(x_rwy_ft, y_rwy_ft)
        # Find the point whose ECEF offset projects to (e, n) horizontally; iterate on the
        # vertical offset so that the geodetic height is exactly h.
        u = 0.0
        for _ in range(6):
            px = self._origin[0] + e * self._east[0] + n * self._north[0] + u * self._up[0]
            py = self._origin[1] + e * self._east[1] + n * self._north[1] + u * self._up[1]
            pz = self._origin[2] + e * self._east[2] + n * self._north[2] + u * self._up[2]
            lat, lon, hh = ecef_to_geodetic(px, py, pz)
            u += (h_rwy_ft + self.runway.elevation_ft) - hh
        return lat, lon, h_rwy_ft + self.runway.elevation_ft

    def state(self, lat_deg: float, lon_deg: float, h_sl_ft: float, v_north_fps: float, v_east_fps: float,
              v_down_fps: float) -> tuple[float, float, float, float, float, float]:
        """(x_rwy_ft, y_rwy_ft, vx_rwy_fps, vy_rwy_fps, hdot_fps, convergence_deg) in one pass:
        :meth:`position` and :meth:`velocity` sharing their trigonometry (the loop's hot path)."""
        lat, lon = lat_deg * DEG, lon_deg * DEG
        slat, clat, slon, clon = _sin(lat), _cos(lat), _sin(lon), _cos(lon)
        n_rad = WGS84_A_FT / _sqrt(1.0 - WGS84_E2 * slat * slat)
        o0, o1, o2, ex, ey, nx, ny, nz, ch, sh = self._state_consts
        r = (n_rad + h_sl_ft) * clat
        dx = r * clon - o0
        dy = r * slon - o1
        dz = (n_rad * (1.0 - WGS84_E2) + h_sl_ft) * slat - o2
        e = ex * dx + ey * dy
        n = nx * dx + ny * dy + nz * dz
        x, y = n * ch + e * sh, -n * sh + e * ch
        # local NED unit vectors at the vehicle, in ECEF
        nox, noy, noz = -slat * clon, -slat * slon, clat
        upx, upy = clat * clon, clat * slon
        vx_e = v_north_fps * nox + v_east_fps * -slon - v_down_fps * upx
        vy_e = v_north_fps * noy + v_east_fps * clon - v_down_fps * upy
        vz_e = v_north_fps * noz - v_down_fps * slat
        ve = ex * vx_e + ey * vy_e
        vn = nx * vx_e + ny * vy_e + nz * vz_e
        conv = _atan2(ex * nox + ey * noy, nx * nox + ny * noy + nz * noz) / DEG
        return x, y, vn * ch + ve * sh, -vn * sh + ve * ch, -v_down_fps, conv

    def velocity(self, lat_deg: float, lon_deg: float, v_north_fps: float, v_east_fps: float, v_down_fps: float):
        """Ground velocity (local NED at the vehicle) to runway axes (vx, vy, hdot), and the
        convergence angle (deg) between north at the vehicle and north at the threshold."""
        sl, cl = math.sin(lat_deg * DEG), math.cos(lat_deg * DEG)
        so, co = math.sin(lon_deg * DEG), math.cos(lon_deg * DEG)
        # NED unit vectors at the vehicle in ECEF
        north = (-sl * co, -sl * so, cl)
        east = (-so, co, 0.0)
        up = (cl * co, cl * so, sl)
        vx_e = v_north_fps * north[0] + v_east_fps * east[0] - v_down_fps * up[0]
        vy_e = v_north_fps * north[1] + v_east_fps * east[1] - v_down_fps * up[1]
        vz_e = v_north_fps * north[2] + v_east_fps * east[2] - v_down_fps * up[2]
        e = self._east[0] * vx_e + self._east[1] * vy_e
        n = self._north[0] * vx_e + self._north[1] * vy_e + self._north[2] * vz_e
        vx, vy = self._en_to_xy(e, n)
        ne = self._east[0] * north[0] + self._east[1] * north[1]
        nn = self._north[0] * north[0] + self._north[1] * north[1] + self._north[2] * north[2]
        convergence_deg = math.atan2(ne, nn) / DEG
        return vx, vy, -v_down_fps, convergence_deg


def wrap_deg(angle: float) -> float:
    """Wrap an angle to (-180, 180]."""
    a = math.fmod(angle + 180.0, 360.0)
    if a <= 0.0:
        a += 360.0
    return a - 180.0


def _ksc15() -> Runway:
    # Kennedy Space Center Shuttle Landing Facility, runway 15/33 (reference guidance.md):
    # 15,000 ft x 300 ft, elevation 10 ft, airport reference point 28.615 N 80.6945 W taken
    # as the runway midpoint; runway 15 is 150 deg magnetic, true heading taken as 144 deg
    # (about 6 deg of westerly variation). The threshold of runway 15 lies 7,500 ft from
    # the midpoint opposite the landing direction. APPROXIMATE: derived, not surveyed.
    heading = 144.0
    mid = RunwayFrame(Runway("tmp", "tmp", 28.615, -80.6945, 10.0, heading, 15000.0, 300.0))
    lat, lon, _ = mid.geodetic(-7500.0, 0.0, 0.0)
    return Runway(
        id="KSC15",
        name="Kennedy Space Center Shuttle Landing Facility runway 15",
        threshold_lat_deg=lat,
        threshold_lon_deg=lon,
        elevation_ft=10.0,
        heading_true_deg=heading,
        length_ft=15000.0,
        width_ft=300.0,
        note="approximate: threshold derived from the airport reference point, length and heading",
    )


RUNWAYS: dict[str, Runway] = {"KSC15": _ksc15()}


def get_runway(runway_id: str) -> Runway:
    try:
        return RUNWAYS[runway_id]
    except KeyError:
        raise ValueError(f"unknown runway {runway_id!r}; known runways: {', '.join(sorted(RUNWAYS))}") from None
