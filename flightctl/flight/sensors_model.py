"""The sensor model between the true state and the flight software (pure computation: numpy, no
jsbsim, no I/O).

What the guidance and the autopilots measure, channel by channel (every error 1-sigma; the presets
and their sources are in docs/sensors.md):

  rate gyros p, q, r        truth + bias(t) + white noise; bias(t) = turn-on bias + a random walk
                            (the drift), both per axis;
  accelerometers Nz, Ny     truth + turn-on bias + white noise;
  air data                  alpha, beta, KEAS / true airspeed / qbar and Mach through one first-order
                            lag (``air_data_lag_s``, the probes and their pneumatic lines), then
                            alpha, beta + bias + noise; KEAS and TAS times (1 + e), qbar times
                            (1 + e)^2 with e = bias + noise (one relative airspeed error, so the
                            three stay consistent: qbar = rho0/2 EAS^2); Mach + bias + noise;
  attitude phi, theta, psi  truth + bias (alignment) + noise; psi_rwy_deg carries psi's error;
  navigation                position (x, y; h) and velocity (vx, vy, hdot) + bias + noise, updated
                            at ``nav_rate_hz`` and held between updates (0: at every sample);
                            vground and gamma follow from the measured velocity;
  gear position, weight on wheels, time   as they are.

Biases are drawn once per flight (normal, zero mean, the given sigma), then the noise of every
sample; all of it from one numpy Generator seeded from the scenario's seed and a stream key of its
own (:data:`SENSOR_STREAM`), independent of JSBSim's turbulence. Noise is drawn in blocks of
:data:`BLOCK` samples, already scaled, and kept as Python floats, so a sample costs float
arithmetic only. A channel whose sigma is 0 adds 0.0 (exact), so with every error 0 the
measurement is the true state itself.

The transport delays (measurements and commands, in physics steps) are the flight loop's
(:mod:`flightctl.flight.parts.sensors`); this module is the arithmetic of one sample.
"""

from __future__ import annotations

import math

import numpy as np

from flightctl.core.state import VehicleState

SENSOR_STREAM = 0x5E45  # the sensors' key in the seed sequence (turbulence is JSBSim's own stream)
BLOCK = 1024  # samples of noise drawn at a time
DEG2RAD = math.pi / 180.0
RAD2DEG = 180.0 / math.pi

# Every value of a [sensors] table: name -> (unit, largest value allowed, meaning). Sigmas are 1-sigma;
# 0 turns the error off; every value is >= 0.
SENSOR_KEYS: dict[str, tuple[str, float, str]] = {
    "gyro_noise_dps": ("deg/s", 10.0, "rate gyros p, q, r: white noise per sample"),
    "gyro_bias_dps": ("deg/s", 10.0, "rate gyros: turn-on bias per axis, drawn once per flight"),
    "gyro_drift_dps_per_sqrt_s": ("deg/s/sqrt(s)", 1.0, "rate gyros: random walk of the bias (drift)"),
    "accel_noise_g": ("g", 1.0, "accelerometers Nz, Ny: white noise per sample"),
    "accel_bias_g": ("g", 1.0, "accelerometers: turn-on bias per axis"),
    "alpha_noise_deg": ("deg", 10.0, "angle of attack: white noise per sample"),
    "alpha_bias_deg": ("deg", 10.0, "angle of attack: bias"),
    "beta_noise_deg": ("deg", 10.0, "sideslip: white noise per sample"),
    "beta_bias_deg": ("deg", 10.0, "sideslip: bias"),
    "airspeed_noise_pct": ("%", 50.0, "KEAS and true airspeed: relative noise per sample (qbar: twice it)"),
    "airspeed_bias_pct": ("%", 50.0, "KEAS and true airspeed: relative bias (qbar: twice it)"),
    "mach_noise": ("-", 0.5, "Mach number: white noise per sample"),
    "mach_bias": ("-", 0.5, "Mach number: bias"),
    "air_data_lag_s": ("s", 5.0, "first-order lag of all air data (alpha, beta, airspeeds, qbar, Mach); 0: none"),
    "attitude_noise_deg": ("deg", 10.0, "phi, theta, psi: white noise per sample"),
    "attitude_bias_deg": ("deg", 10.0, "phi, theta, psi: bias per axis (alignment)"),
    "nav_position_noise_ft": ("ft", 10000.0, "navigation x, y: noise per update"),
    "nav_position_bias_ft": ("ft", 10000.0, "navigation x, y: bias per axis"),
    "nav_height_noise_ft": ("ft", 1000.0, "navigation h: noise per update"),
    "nav_height_bias_ft": ("ft", 1000.0, "navigation h: bias"),
    "nav_velocity_noise_fps": ("ft/s", 100.0, "navigation vx, vy, hdot: noise per update"),
    "nav_velocity_bias_fps": ("ft/s", 100.0, "navigation vx, vy, hdot: bias per axis"),
    "nav_rate_hz": ("Hz", 1000.0, "navigation update rate, held between updates; 0: every sample"),
    "measurement_delay_ms": ("ms", 1000.0, "transport delay of every measurement (whole physics steps)"),
    "command_delay_ms": ("ms", 1000.0, "transport delay of the surface commands (whole physics steps)"),
}

_ZERO = {k: 0.0 for k in SENSOR_KEYS}
SENSOR_PRESETS: dict[str, dict[str, float]] = {
    # today's truth: no error, no delay
    "ideal": dict(_ZERO),
    # a flight-control IMU of tactical grade (Honeywell HG1700 data sheet: gyro bias 1 deg/h, angle
    # random walk 0.125 deg/sqrt(h), accelerometer bias 1 mg, velocity random walk 0.065 ft/s/sqrt(h);
    # white noise at 60 Hz), air data at the RT-FADS flight demonstration's agreement (0.2 deg alpha and
    # beta, 0.003 Mach), a differential-GPS / MSBLS-class navigation solution; docs/sensors.md
    "nominal": {
        **_ZERO,
        "gyro_noise_dps": 0.016, "gyro_bias_dps": 0.00028, "gyro_drift_dps_per_sqrt_s": 1e-5,
        "accel_noise_g": 0.00026, "accel_bias_g": 0.001,
        "alpha_noise_deg": 0.05, "alpha_bias_deg": 0.2, "beta_noise_deg": 0.05, "beta_bias_deg": 0.2,
        "airspeed_noise_pct": 0.2, "airspeed_bias_pct": 1.0, "mach_noise": 0.001, "mach_bias": 0.003,
        "air_data_lag_s": 0.05,
        "attitude_noise_deg": 0.01, "attitude_bias_deg": 0.05,
        "nav_position_noise_ft": 1.0, "nav_position_bias_ft": 2.0, "nav_height_noise_ft": 1.0,
        "nav_height_bias_ft": 1.5, "nav_velocity_noise_fps": 0.2, "nav_velocity_bias_fps": 0.1,
        "nav_rate_hz": 10.0, "measurement_delay_ms": 10.0, "command_delay_ms": 10.0,
    },
    # each error several times the nominal one: a MEMS-class rate and acceleration sensor, air data at
    # the X-33 requirement's bounds, stand-alone GPS (SPS: 3 m horizontal, 5 m vertical, 95 %) updated at
    # 2 Hz, longer delays; docs/sensors.md
    "degraded": {
        **_ZERO,
        "gyro_noise_dps": 0.1, "gyro_bias_dps": 0.05, "gyro_drift_dps_per_sqrt_s": 0.001,
        "accel_noise_g": 0.002, "accel_bias_g": 0.005,
        "alpha_noise_deg": 0.2, "alpha_bias_deg": 0.5, "beta_noise_deg": 0.2, "beta_bias_deg": 0.5,
        "airspeed_noise_pct": 0.5, "airspeed_bias_pct": 3.0, "mach_noise": 0.003, "mach_bias": 0.01,
        "air_data_lag_s": 0.2,
        "attitude_noise_deg": 0.05, "attitude_bias_deg": 0.3,
        "nav_position_noise_ft": 3.0, "nav_position_bias_ft": 4.0, "nav_height_noise_ft": 3.0,
        "nav_height_bias_ft": 8.4, "nav_velocity_noise_fps": 0.5, "nav_velocity_bias_fps": 0.5,
        "nav_rate_hz": 2.0, "measurement_delay_ms": 40.0, "command_delay_ms": 20.0,
    },
}
SENSOR_PRESET_NAMES = tuple(SENSOR_PRESETS)

# the per-sample noise channels, in the block's column order
_CHANNELS = ("gyro_noise_dps",) * 3 + ("gyro_drift_dps_per_sqrt_s",) * 3 + ("accel_noise_g",) * 2 + (
    "alpha_noise_deg", "beta_noise_deg", "airspeed_noise_pct", "mach_noise") + ("attitude_noise_deg",) * 3
_NAV_CHANNELS = ("nav_position_noise_ft",) * 2 + ("nav_height_noise_ft",) + ("nav_velocity_noise_fps",) * 3
_BIASES = ("gyro_bias_dps",) * 3 + ("accel_bias_g",) * 2 + ("alpha_bias_deg", "beta_bias_deg", "airspeed_bias_pct",
                                                          "mach_bias") + ("attitude_bias_deg",) * 3 + (
    "nav_position_bias_ft",) * 2 + ("nav_height_bias_ft",) + ("nav_velocity_bias_fps",) * 3
_PCT = {"airspeed_noise_pct", "airspeed_bias_pct"}  # stored as fractions


def steps_of_ms(delay_ms: float, rate_hz: float) -> int:
    """A delay in ms as whole physics steps at ``rate_hz`` (rounded to the nearest)."""
    return int(round(delay_ms * 1e-3 * rate_hz))


def is_ideal(values: dict) -> bool:
    """True when no error and no delay is set (the measurement is the truth itself)."""
    return all(values[k] == 0.0 for k in SENSOR_KEYS)


def _wrap180(a: float) -> float:
    """(-180, 180]."""
    a = math.fmod(a + 180.0, 360.0)
    if a <= 0.0:
        a += 360.0
    return a - 180.0


class _Noise:
    """Scaled white noise in blocks of BLOCK rows (Python floats), refilled from the generator."""

    def __init__(self, rng: np.random.Generator, sigmas: list[float]):
        self.rng = rng
        self.sigma = np.asarray(sigmas, dtype=float)
        self.z = np.empty((BLOCK, len(sigmas)))
        self.rows: list = []
        self.i = BLOCK

    def next(self) -> list[float]:
        if self.i >= BLOCK:
            self.rng.standard_normal(out=self.z)
            self.rows = (self.z * self.sigma).tolist()
            self.i = 0
        row = self.rows[self.i]
        self.i += 1
        return row


class SensorModel:
    """One flight's sensors. ``measure(truth, k)`` at physics step k returns the measured state (one
    VehicleState owned by the model, rewritten in place at each sample; read-only to its users).

    ``values``: every key of :data:`SENSOR_KEYS`; ``seed``: the scenario's seed; ``dt_s``: the
    physics step. The draws depend only on (values, seed) and the steps at which it is sampled."""

    def __init__(self, values: dict, seed: int, dt_s: float):
        missing = [k for k in SENSOR_KEYS if k not in values]
        if missing:
            raise ValueError(f"SensorModel: values lack {', '.join(missing)}")
        v = {k: float(values[k]) / (100.0 if k in _PCT else 1.0) for k in SENSOR_KEYS}
        self.values = v
        self.dt_s = float(dt_s)
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([SENSOR_STREAM, int(seed)])))
        draws = self.rng.standard_normal(len(_BIASES))
        b = [v[k] * z for k, z in zip(_BIASES, draws)]
        (self.bp, self.bq, self.br, self.b_nz, self.b_ny, self.b_alpha, self.b_beta, self.b_air, self.b_mach,
         self.b_phi, self.b_theta, self.b_psi, self.b_x, self.b_y, self.b_h, self.b_vx, self.b_vy, self.b_hdot) = b
        self.biases = dict(zip(("gyro_p_dps", "gyro_q_dps", "gyro_r_dps", "accel_nz_g", "accel_ny_g", "alpha_deg",
                                "beta_deg", "airspeed_frac", "mach", "phi_deg", "theta_deg", "psi_deg", "x_ft", "y_ft",
                                "h_ft", "vx_fps", "vy_fps", "hdot_fps"), b))
        self.noise = _Noise(self.rng, [v[k] for k in _CHANNELS])
        self.nav_noise = _Noise(self.rng, [v[k] for k in _NAV_CHANNELS])
        self.tau_s = v["air_data_lag_s"]
        self.nav_period_s = 1.0 / v["nav_rate_hz"] if v["nav_rate_hz"] > 0.0 else 0.0
        self.drift = v["gyro_drift_dps_per_sqrt_s"] > 0.0
        self.out = VehicleState()
        self.k_prev: int | None = None
        self._lag_gain: dict[int, float] = {}
        self._sqrt_dt: dict[int, float] = {}
        self.t_nav_next = 0.0
        self.nav: tuple = ()
        self.air: list[float] = []

    def _gain(self, dk: int) -> float:
        """The first-order lag's gain over dk physics steps: 1 - exp(-dk dt / tau)."""
        a = self._lag_gain.get(dk)
        if a is None:
            a = self._lag_gain[dk] = 1.0 - math.exp(-dk * self.dt_s / self.tau_s)
        return a

    def measure(self, s: VehicleState, k: int) -> VehicleState:
        o = self.out
        n = self.noise.next()
        dk = 0 if self.k_prev is None else k - self.k_prev
        self.k_prev = k
        # rate gyros: the drift is a random walk of the bias, its increments scaled by sqrt(dt)
        if self.drift and dk > 0:
            r = self._sqrt_dt.get(dk)
            if r is None:
                r = self._sqrt_dt[dk] = math.sqrt(dk * self.dt_s)
            self.bp += n[3] * r
            self.bq += n[4] * r
            self.br += n[5] * r
        o.p_rps = s.p_rps + (self.bp + n[0]) * DEG2RAD
        o.q_rps = s.q_rps + (self.bq + n[1]) * DEG2RAD
        o.r_rps = s.r_rps + (self.br + n[2]) * DEG2RAD
        o.nz_g = s.nz_g + self.b_nz + n[6]
        o.ny_g = s.ny_g + self.b_ny + n[7]
        # air data: the lag first (on the true values), then the errors
        air = self.air
        if self.tau_s > 0.0 and air:
            a = self._gain(dk) if dk > 0 else 0.0
            air[0] += a * (s.alpha_deg - air[0])
            air[1] += a * (s.beta_deg - air[1])
            air[2] += a * (s.keas_kt - air[2])
            air[3] += a * (s.vtas_fps - air[3])
            air[4] += a * (s.qbar_psf - air[4])
            air[5] += a * (s.mach - air[5])
            alpha, beta, keas, vtas, qbar, mach = air
        else:
            alpha, beta, keas, vtas, qbar, mach = s.alpha_deg, s.beta_deg, s.keas_kt, s.vtas_fps, s.qbar_psf, s.mach
            if self.tau_s > 0.0:
                self.air = [alpha, beta, keas, vtas, qbar, mach]
        o.alpha_deg = alpha + self.b_alpha + n[8]
        o.beta_deg = beta + self.b_beta + n[9]
        e = 1.0 + self.b_air + n[10]
        o.keas_kt = keas * e
        o.vtas_fps = vtas * e
        o.qbar_psf = qbar * (e * e)
        o.mach = mach + self.b_mach + n[11]
        # attitude
        dpsi = self.b_psi + n[14]
        o.phi_deg = s.phi_deg + self.b_phi + n[12]
        o.theta_deg = s.theta_deg + self.b_theta + n[13]
        psi = s.psi_deg + dpsi
        o.psi_deg = psi if 0.0 <= psi < 360.0 else psi % 360.0
        o.psi_rwy_deg = _wrap180(s.psi_rwy_deg + dpsi) if dpsi != 0.0 else s.psi_rwy_deg
        # navigation: updated at its rate, held between
        if self.nav_period_s == 0.0 or s.t_s >= self.t_nav_next - 1e-9:
            if self.nav_period_s > 0.0:
                self.t_nav_next += self.nav_period_s * (1 + int((s.t_s - self.t_nav_next) / self.nav_period_s + 1e-9))
            m = self.nav_noise.next()
            vx = s.vx_rwy_fps + self.b_vx + m[3]
            vy = s.vy_rwy_fps + self.b_vy + m[4]
            hdot = s.hdot_fps + self.b_hdot + m[5]
            if vx == s.vx_rwy_fps and vy == s.vy_rwy_fps and hdot == s.hdot_fps:
                vg, gamma = s.vground_fps, s.gamma_deg
            else:
                vg = math.hypot(vx, vy)
                gamma = s.gamma_deg + (math.atan2(hdot, vg) - math.atan2(s.hdot_fps, s.vground_fps)) * RAD2DEG
            self.nav = (s.x_rwy_ft + self.b_x + m[0], s.y_rwy_ft + self.b_y + m[1], s.h_rwy_ft + self.b_h + m[2],
                        vx, vy, hdot, vg, gamma)
        (o.x_rwy_ft, o.y_rwy_ft, o.h_rwy_ft, o.vx_rwy_fps, o.vy_rwy_fps, o.hdot_fps, o.vground_fps,
         o.gamma_deg) = self.nav
        o.t_s = s.t_s
        o.gear_pos_norm = s.gear_pos_norm
        o.wow = s.wow
        return o
