"""Onboard control-effectiveness model of the HL-20: B_A of the seed chapter's eq. 8.47 (pure computation).

The tables (flightctl/control/data/hl20_effectiveness.json) are generated from NASA's DAVE-ML model by
tools/gen_effectiveness.py (gear up, out of ground effect, beta 0, zero body rates) and loaded once,
in ``__init__``; nothing here reads JSBSim (the flight model's aerodynamic truth) or imports it.
Every moment is about the CG (0.555 L): Cm_cg = Cm_mrp + 0.015*CN, Cn_cg = Cn_mrp + 0.0305*CY.

Grid: Mach (NASA's 13 breakpoints 0.3 .. 4.0) x alpha (-2 .. 30 deg, 2 deg) x speedbrake (0, 15, 30,
45 deg through NasaMixer's speedbrake schedule). Interpolation is trilinear; each coordinate is
clamped to its table range first (Mach below 0.3 uses 0.3, above 4.0 uses 4.0; alpha outside
[-2, 30] deg and speedbrake outside [0, 45] deg likewise), so nothing is ever extrapolated.

Angular accelerations (zero body rates, no products of inertia):
    pdot = qbar*S*b*Cl/Ixx,  qdot = qbar*S*cbar*Cm/Iyy,  rdot = qbar*S*b*Cn/Izz        [rad/s^2]

Virtual channels (flightctl.control.allocation.mixer.NasaMixer, degrees of virtual surface):
    roll_deg (+ right roll), pitch_deg (+ trailing edge down, nose down), yaw_deg (+ rudder TE left).

B_A (eq. 8.47): ``virtual_commands`` inverts the 3x3 ``virtual_b`` in closed form (adjugate over
the determinant). Near-singular cases (the rudder is ineffective at Mach >= 3, so the yaw column
vanishes there) are regularised: the columns are normalised to unit length (a zero column stays
zero and its command is 0) and the normalised determinant h = |det| (the Hadamard ratio, 1 for
orthogonal columns) is compared with H_MIN = 0.02. For h >= H_MIN the exact inverse is used; below,
damped least squares (B~'B~ + mu^2 I) y = B~' a with mu = MU0 * (1 - h/H_MIN), MU0 = 0.1, which
is continuous with the exact inverse at h = H_MIN and bounded at h = 0.

One-sided slopes. NASA's flap tables are piecewise linear in deflection with breakpoints at the base
deflections (wing flaps at 0 deg; lower body flaps at 0/15/30/45 deg), so the central difference at
the base is the mean of two different segment slopes: at Mach 0.9 the TE-down wing-flap pitch power
is about 40 % of the TE-up one. ``surface_b_sided`` / ``virtual_b_sided`` give the slope on each
side (exact over the 15-deg segment), and ``virtual_commands_sided`` inverts the matrix whose
columns are on the side of the resulting commands: through NasaMixer it delivers the commanded
angular accelerations in JSBSim to 0.1 % on the grid where the central B_A misses by 3-45 %
(docs/effectiveness.md). ``virtual_commands`` stays the inverse of the central ``virtual_b``.

Per call (CPython): virtual_b and virtual_commands about 15 us, surface_b about 20 us,
virtual_commands_sided about 45 us; loading the tables in __init__ about 45 ms.
"""

from __future__ import annotations

import bisect
import json
import math
from pathlib import Path

import numpy as np

from flightctl.control.allocation.mixer import speedbrake_flaps

DATA_PATH = Path(__file__).resolve().parent / "data" / "hl20_effectiveness.json"
H_MIN = 0.02
MU0 = 0.1

# Record layout per grid point (floats):
_CL, _CD, _CM_CG, _CM_MRP, _CNA = 0, 1, 2, 3, 4
_SURF, _SURF_UP, _SURF_DN = 5, 26, 47  # 21 values each: rows (Cl, Cm, Cn) x 7 surfaces (SURFACE_ORDER)
_VIRT, _VIRT_UP, _VIRT_DN = 68, 77, 86  # 9 values each: rows (Cl, Cm, Cn) x columns (roll, pitch, yaw)
_CNP = 95  # d(CN)/d(virtual pitch deg): the elevator's direct lift
_CLB, _CNB = 96, 97  # d(Cl, Cn_cg)/d(beta deg) of the bare airframe
_NREC = 98


def _locate(bps: tuple, x: float) -> tuple[int, float]:
    """Lower index and weight in a sorted breakpoint tuple, x clamped to the table range."""
    if x <= bps[0]:
        return 0, 0.0
    if x >= bps[-1]:
        return len(bps) - 2, 1.0
    i = bisect.bisect_left(bps, x) - 1  # the last breakpoint below x
    return i, (x - bps[i]) / (bps[i + 1] - bps[i])


class EffectivenessModel:
    """Onboard HL-20 effectiveness tables with trilinear, clamped interpolation.

    Matrices are tuples of row tuples. Rows are always (pdot, qdot, rdot) - or (Cl, Cm, Cn) for the
    coefficient-level methods; ``virtual_*`` columns are (roll_deg, pitch_deg, yaw_deg); ``surface_*``
    columns are the 7 surfaces in flightctl.control.allocation.mixer.SURFACE_ORDER.
    """

    def __init__(self, path: str | Path | None = None):
        p = Path(path) if path is not None else DATA_PATH
        try:
            d = json.loads(p.read_text())
        except FileNotFoundError:
            raise ValueError(f"effectiveness tables not found: {p} (run tools/gen_effectiveness.py)") from None
        ref = d["reference"]
        self.reference = dict(ref)
        self.s_ft2 = float(ref["S_ft2"])
        self.b_ft = float(ref["b_ft"])
        self.cbar_ft = float(ref["cbar_ft"])
        self.ixx = float(ref["Ixx_slugft2"])
        self.iyy = float(ref["Iyy_slugft2"])
        self.izz = float(ref["Izz_slugft2"])
        self.weight_lbf = float(ref["weight_lbf"])
        self._k = (self.s_ft2 * self.b_ft / self.ixx, self.s_ft2 * self.cbar_ft / self.iyy,
                   self.s_ft2 * self.b_ft / self.izz)
        self.mach_bp = tuple(float(x) for x in d["mach"])
        self.alpha_bp = tuple(float(x) for x in d["alpha_deg"])
        self.sb_bp = tuple(float(x) for x in d["speedbrake_deg"])
        self.surface_order = tuple(d["surface_order"])
        self.base_deflections = tuple(tuple(r) for r in d["base_deflection_deg"])
        na, ns = len(self.alpha_bp), len(self.sb_bp)
        self._strides = (na * ns, ns, 1)
        npts = len(self.mach_bp) * na * ns
        # JSON virtual columns are (pitch, roll, yaw); reorder to (roll, pitch, yaw).
        vcol = (1, 0, 2)
        recs = []
        for i in range(npts):
            r = [d["CL"][i], d["CD"][i], d["Cm_cg"][i], d["Cm_mrp"][i], d["CN_alpha_per_rad"][i]]
            for kind in ("", "_up", "_down"):
                for row in ("dCl", "dCm", "dCn"):
                    r.extend(d[f"surface_{row}{kind}_per_deg"][7 * i:7 * i + 7])
            for kind in ("", "_up", "_down"):
                for row in ("dCl", "dCm", "dCn"):
                    v = d[f"virtual_{row}{kind}_per_deg"][3 * i:3 * i + 3]
                    r.extend(v[c] for c in vcol)
            r.append(d["CN_pitch_per_deg"][i])
            r.append(d["Cl_beta_per_deg"][i])
            r.append(d["Cn_beta_cg_per_deg"][i])
            if len(r) != _NREC:
                raise ValueError(f"{p}: grid point {i} has {len(r)} values, expected {_NREC}")
            recs.append(tuple(float(x) for x in r))
        self._recs = tuple(recs)
        self._alloc_block = np.array([r[_SURF:_CNP] for r in recs])  # allocation_coeffs' columns

    # ----------------------------------------------------------- interpolation
    def _corners(self, mach: float, alpha_deg: float, sb_deg: float) -> list[tuple[float, tuple]]:
        """The grid records around a condition with their trilinear weights (the zero weights left
        out), in a fixed order: every lookup at that condition sums them in this order."""
        recs = self._recs
        return [(w, recs[i]) for w, i in self._corners_indexed(mach, alpha_deg, sb_deg)]

    def _corners_indexed(self, mach: float, alpha_deg: float, sb_deg: float) -> list[tuple[float, int]]:
        """As _corners, with the grid point's index in place of its record."""
        if mach != mach or alpha_deg != alpha_deg or sb_deg != sb_deg:
            raise ValueError(f"effectiveness: non-finite condition mach={mach}, alpha_deg={alpha_deg}, "
                             f"speedbrake_deg={sb_deg}")
        im, wm = _locate(self.mach_bp, mach)
        ia, wa = _locate(self.alpha_bp, alpha_deg)
        isb, ws = _locate(self.sb_bp, sb_deg)
        s0, s1, _ = self._strides
        out = []
        for dm, fm in ((0, 1.0 - wm), (1, wm)):
            if fm == 0.0:
                continue
            for da, fa in ((0, 1.0 - wa), (1, wa)):
                if fa == 0.0:
                    continue
                fmfa = fm * fa
                base = (im + dm) * s0 + (ia + da) * s1 + isb
                for ds, fs in ((0, 1.0 - ws), (1, ws)):
                    w = fmfa * fs
                    if w != 0.0:
                        out.append((w, base + ds))
        return out

    @staticmethod
    def _sum(corners: list, start: int, n: int) -> list[float]:
        """Values start..start+n-1 of the records, weighted and summed corner by corner."""
        if n == 1:
            acc = 0.0
            for w, rec in corners:
                acc += w * rec[start]
            return [acc]
        out = [0.0] * n
        stop = start + n
        for w, rec in corners:
            out = [o + w * x for o, x in zip(out, rec[start:stop])]
        return out

    def _interp(self, mach: float, alpha_deg: float, sb_deg: float, start: int, n: int) -> list[float]:
        return self._sum(self._corners(mach, alpha_deg, sb_deg), start, n)

    def cl(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> float:
        """Base lift coefficient (surfaces at the speedbrake's base deflection)."""
        return self._interp(mach, alpha_deg, speedbrake_deg, _CL, 1)[0]

    def cd(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> float:
        """Base drag coefficient."""
        return self._interp(mach, alpha_deg, speedbrake_deg, _CD, 1)[0]

    def cm_cg(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> float:
        """Base pitching-moment coefficient about the CG (+ nose up)."""
        return self._interp(mach, alpha_deg, speedbrake_deg, _CM_CG, 1)[0]

    def cn_alpha_per_rad(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> float:
        """Normal-force slope d(CL cos a + CD sin a)/d(alpha), per rad."""
        return self._interp(mach, alpha_deg, speedbrake_deg, _CNA, 1)[0]

    def cn_pitch_per_deg(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> float:
        """Normal-force coefficient per virtual pitch deg through NasaMixer (+ trailing edge down):
        the elevator's direct lift, which reaches Nz before the pitching motion does."""
        return self._interp(mach, alpha_deg, speedbrake_deg, _CNP, 1)[0]

    def beta_derivatives_per_deg(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> tuple[float, float]:
        """(Cl_beta, Cn_beta about the CG) per deg of sideslip, surfaces at the speedbrake's base
        (+ beta: wind from the right; Cl_beta < 0 rolls left, Cn_beta > 0 yaws into the wind)."""
        v = self._interp(mach, alpha_deg, speedbrake_deg, _CLB, 2)
        return v[0], v[1]

    def base_deflection_deg(self, speedbrake_deg: float) -> tuple[float, ...]:
        """The 7 surface deflections of a speedbrake command alone (NasaMixer's schedule)."""
        upper, lower = speedbrake_flaps(speedbrake_deg)
        return (0.0, 0.0, upper, upper, lower, lower, 0.0)

    # ------------------------------------------------------------ coefficients
    def surface_coeffs(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> tuple:
        """3x7 d(Cl, Cm_cg, Cn_cg)/d(surface deg) about the speedbrake's base deflection."""
        v = self._interp(mach, alpha_deg, speedbrake_deg, _SURF, 21)
        return (tuple(v[0:7]), tuple(v[7:14]), tuple(v[14:21]))

    def surface_coeffs_sided(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> tuple:
        """(up, down): 3x7 one-sided slopes d(Cl, Cm_cg, Cn_cg)/d(surface deg) for a deflection above
        (up) and below (down) the speedbrake's base deflection; exact over NASA's table segment."""
        v = self._interp(mach, alpha_deg, speedbrake_deg, _SURF_UP, 42)
        return ((tuple(v[0:7]), tuple(v[7:14]), tuple(v[14:21])),
                (tuple(v[21:28]), tuple(v[28:35]), tuple(v[35:42])))

    def virtual_coeffs_sided(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> tuple:
        """(up, down): 3x3 one-sided slopes through NasaMixer for positive (up) and negative (down)
        virtual commands; columns (roll, pitch, yaw)."""
        v = self._interp(mach, alpha_deg, speedbrake_deg, _VIRT_UP, 18)
        return (((v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8])),
                ((v[9], v[10], v[11]), (v[12], v[13], v[14]), (v[15], v[16], v[17])))

    def allocation_coeffs(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> tuple:
        """(surface, surface_up, surface_down, virtual_up, virtual_down, virtual) from one look-up of
        the grid: the numbers of surface_coeffs, surface_coeffs_sided, virtual_coeffs_sided and
        virtual_coeffs at this condition, bit for bit (the constrained allocator's passes all read
        these)."""
        # The corners' rows weighted and summed in the corners' order, element by element as _sum
        # does (IEEE products and sums, so the same numbers), 90 values at once.
        rows = self._alloc_block
        out = None
        for w, rec in self._corners_indexed(mach, alpha_deg, speedbrake_deg):
            out = 0.0 + w * rows[rec] if out is None else out + w * rows[rec]
        v = out.tolist()
        s = tuple(tuple(v[i:i + 7]) for i in range(0, 63, 7))
        w = tuple(tuple(v[i:i + 3]) for i in range(_VIRT - _SURF, _CNP - _SURF, 3))
        return s[0:3], s[3:6], s[6:9], w[3:6], w[6:9], w[0:3]

    def virtual_coeffs(self, mach: float, alpha_deg: float, speedbrake_deg: float) -> tuple:
        """3x3 d(Cl, Cm_cg, Cn_cg)/d(virtual deg) through NasaMixer; columns (roll, pitch, yaw)."""
        v = self._interp(mach, alpha_deg, speedbrake_deg, _VIRT, 9)
        return ((v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8]))

    # --------------------------------------------------- angular accelerations
    def _check_qbar(self, qbar_psf: float) -> None:
        if not qbar_psf > 0.0 or qbar_psf == math.inf:
            raise ValueError(f"effectiveness: qbar_psf = {qbar_psf} is out of range (0, inf)")

    def virtual_b(self, mach: float, alpha_deg: float, speedbrake_deg: float, qbar_psf: float) -> tuple:
        """3x3 angular acceleration (rad/s^2) per virtual deg.

        Rows (pdot, qdot, rdot); columns (roll_deg, pitch_deg, yaw_deg).
        """
        self._check_qbar(qbar_psf)
        v = self._interp(mach, alpha_deg, speedbrake_deg, _VIRT, 9)
        kp, kq, kr = (qbar_psf * k for k in self._k)
        return ((kp * v[0], kp * v[1], kp * v[2]), (kq * v[3], kq * v[4], kq * v[5]),
                (kr * v[6], kr * v[7], kr * v[8]))

    def schedule(self, mach: float, alpha_deg: float, speedbrake_deg: float,
                 qbar_psf: float) -> tuple[float, tuple]:
        """(cn_alpha_per_rad, virtual_b) at one condition from one look-up of the grid (the SMC/SMDO's
        schedule): the same numbers as the two methods called one after the other."""
        self._check_qbar(qbar_psf)
        corners = self._corners(mach, alpha_deg, speedbrake_deg)
        cna = self._sum(corners, _CNA, 1)[0]
        v = self._sum(corners, _VIRT, 9)
        kp, kq, kr = (qbar_psf * k for k in self._k)
        return cna, ((kp * v[0], kp * v[1], kp * v[2]), (kq * v[3], kq * v[4], kq * v[5]),
                     (kr * v[6], kr * v[7], kr * v[8]))

    def schedule_terms(self, mach: float, alpha_deg: float, speedbrake_deg: float,
                       qbar_psf: float) -> tuple[float, tuple, float, float]:
        """(cn_alpha_per_rad, virtual_b, cn_pitch_per_deg, cm_cg) from one look-up of the grid: the
        numbers of :meth:`schedule`, :meth:`cn_pitch_per_deg` and :meth:`cm_cg` at this condition,
        bit for bit (the same corners summed in the same order)."""
        self._check_qbar(qbar_psf)
        corners = self._corners(mach, alpha_deg, speedbrake_deg)
        cna = self._sum(corners, _CNA, 1)[0]
        v = self._sum(corners, _VIRT, 9)
        kp, kq, kr = (qbar_psf * k for k in self._k)
        return (cna, ((kp * v[0], kp * v[1], kp * v[2]), (kq * v[3], kq * v[4], kq * v[5]),
                      (kr * v[6], kr * v[7], kr * v[8])),
                self._sum(corners, _CNP, 1)[0], self._sum(corners, _CM_CG, 1)[0])

    def surface_b(self, mach: float, alpha_deg: float, speedbrake_deg: float, qbar_psf: float) -> tuple:
        """3x7 angular acceleration (rad/s^2) per surface deg; rows (pdot, qdot, rdot), SURFACE_ORDER columns."""
        self._check_qbar(qbar_psf)
        v = self._interp(mach, alpha_deg, speedbrake_deg, _SURF, 21)
        kp, kq, kr = (qbar_psf * k for k in self._k)
        return (tuple(kp * x for x in v[0:7]), tuple(kq * x for x in v[7:14]), tuple(kr * x for x in v[14:21]))

    def surface_b_sided(self, mach: float, alpha_deg: float, speedbrake_deg: float, qbar_psf: float) -> tuple:
        """(up, down): 3x7 one-sided angular accelerations (rad/s^2) per surface deg, as surface_b."""
        self._check_qbar(qbar_psf)
        up, dn = self.surface_coeffs_sided(mach, alpha_deg, speedbrake_deg)
        k = self._k
        return tuple(tuple(tuple(qbar_psf * k[r] * x for x in m[r]) for r in range(3)) for m in (up, dn))

    def virtual_commands(self, mach: float, alpha_deg: float, speedbrake_deg: float, qbar_psf: float,
                         pdot_c: float, qdot_c: float, rdot_c: float) -> tuple[float, float, float]:
        """B_A of eq. 8.47: virtual deflections (pitch_deg, roll_deg, yaw_deg) for the commanded
        angular accelerations (rad/s^2), i.e. virtual_b^-1 [pdot_c, qdot_c, rdot_c] (regularised
        near singularity, see the module docstring). Not clamped: NasaMixer clamps to +/-30 deg."""
        b = self.virtual_b(mach, alpha_deg, speedbrake_deg, qbar_psf)
        roll, pitch, yaw = solve3(b, pdot_c, qdot_c, rdot_c)
        return pitch, roll, yaw

    def virtual_b_sided(self, mach: float, alpha_deg: float, speedbrake_deg: float, qbar_psf: float,
                        roll_deg: float, pitch_deg: float, yaw_deg: float) -> tuple:
        """3x3 like virtual_b, each column the one-sided slope on the side of that virtual command
        (>= 0: up, < 0: down), i.e. the mixer's exact effectiveness for a command of those signs
        (within NASA's 15-deg table segments and away from the mixer's clamps)."""
        self._check_qbar(qbar_psf)
        up, dn = self.virtual_coeffs_sided(mach, alpha_deg, speedbrake_deg)
        sides = (up if roll_deg >= 0.0 else dn, up if pitch_deg >= 0.0 else dn, up if yaw_deg >= 0.0 else dn)
        k = self._k
        return tuple(tuple(qbar_psf * k[r] * sides[c][r][c] for c in range(3)) for r in range(3))

    def virtual_commands_sided(self, mach: float, alpha_deg: float, speedbrake_deg: float, qbar_psf: float,
                               pdot_c: float, qdot_c: float, rdot_c: float) -> tuple[float, float, float]:
        """B_A with one-sided effectiveness: (pitch_deg, roll_deg, yaw_deg) solving
        virtual_b_sided(signs of the solution) x = [pdot_c, qdot_c, rdot_c].

        Starts from the central-difference solution, then re-solves with the columns of its signs
        (at most 3 times) until the signs repeat. A channel whose sign still flips (its command is
        near zero, where either side is within a small error) keeps the central column."""
        b = self.virtual_b(mach, alpha_deg, speedbrake_deg, qbar_psf)
        x = solve3(b, pdot_c, qdot_c, rdot_c)
        central = [False, False, False]
        for _ in range(3):
            bs = self.virtual_b_sided(mach, alpha_deg, speedbrake_deg, qbar_psf, *x)
            cols = [[bs[r][c] if not central[c] else b[r][c] for r in range(3)] for c in range(3)]
            m = tuple(tuple(cols[c][r] for c in range(3)) for r in range(3))
            y = solve3(m, pdot_c, qdot_c, rdot_c)
            flips = [(y[c] >= 0.0) != (x[c] >= 0.0) and not central[c] for c in range(3)]
            x = y
            if not any(flips):
                break
            for c in range(3):
                central[c] = central[c] or flips[c]
        roll, pitch, yaw = x
        return pitch, roll, yaw


def solve3(b, y0: float, y1: float, y2: float) -> tuple[float, float, float]:
    """x with b x = y for a 3x3 b (tuple of rows), closed form, regularised when near singular."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = b
    n0 = math.sqrt(a00 * a00 + a10 * a10 + a20 * a20)
    n1 = math.sqrt(a01 * a01 + a11 * a11 + a21 * a21)
    n2 = math.sqrt(a02 * a02 + a12 * a12 + a22 * a22)
    d0 = 1.0 / n0 if n0 > 0.0 else 0.0
    d1 = 1.0 / n1 if n1 > 0.0 else 0.0
    d2 = 1.0 / n2 if n2 > 0.0 else 0.0
    # Column-normalised matrix.
    c00, c10, c20 = a00 * d0, a10 * d0, a20 * d0
    c01, c11, c21 = a01 * d1, a11 * d1, a21 * d1
    c02, c12, c22 = a02 * d2, a12 * d2, a22 * d2
    det = c00 * (c11 * c22 - c12 * c21) - c01 * (c10 * c22 - c12 * c20) + c02 * (c10 * c21 - c11 * c20)
    h = abs(det)
    if h >= H_MIN:
        # Exact inverse of the normalised matrix: y_n = adj(C) y / det; x = D y_n.
        x0 = ((c11 * c22 - c12 * c21) * y0 - (c01 * c22 - c02 * c21) * y1 + (c01 * c12 - c02 * c11) * y2) / det
        x1 = (-(c10 * c22 - c12 * c20) * y0 + (c00 * c22 - c02 * c20) * y1 - (c00 * c12 - c02 * c10) * y2) / det
        x2 = ((c10 * c21 - c11 * c20) * y0 - (c00 * c21 - c01 * c20) * y1 + (c00 * c11 - c01 * c10) * y2) / det
        return x0 * d0, x1 * d1, x2 * d2
    mu = MU0 * (1.0 - h / H_MIN)
    m2 = mu * mu
    # Damped normal equations M z = C' y, M = C'C + mu^2 I (symmetric).
    m00 = c00 * c00 + c10 * c10 + c20 * c20 + m2
    m11 = c01 * c01 + c11 * c11 + c21 * c21 + m2
    m22 = c02 * c02 + c12 * c12 + c22 * c22 + m2
    m01 = c00 * c01 + c10 * c11 + c20 * c21
    m02 = c00 * c02 + c10 * c12 + c20 * c22
    m12 = c01 * c02 + c11 * c12 + c21 * c22
    r0 = c00 * y0 + c10 * y1 + c20 * y2
    r1 = c01 * y0 + c11 * y1 + c21 * y2
    r2 = c02 * y0 + c12 * y1 + c22 * y2
    i00 = m11 * m22 - m12 * m12
    i01 = m02 * m12 - m01 * m22
    i02 = m01 * m12 - m02 * m11
    i11 = m00 * m22 - m02 * m02
    i12 = m01 * m02 - m00 * m12
    i22 = m00 * m11 - m01 * m01
    dm = m00 * i00 + m01 * i01 + m02 * i02
    z0 = (i00 * r0 + i01 * r1 + i02 * r2) / dm
    z1 = (i01 * r0 + i11 * r1 + i12 * r2) / dm
    z2 = (i02 * r0 + i12 * r1 + i22 * r2) / dm
    return z0 * d0, z1 * d1, z2 * d2
