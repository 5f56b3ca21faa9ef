"""The sensor model (flightctl.flight.sensors_model) and its parts in the loop (flightctl.flight.parts.sensors).

References: the specification of each channel is its sigma (docs/sensors.md). Over n independent
samples of N(b, sigma^2) the sample mean has standard error sigma/sqrt(n) and the sample standard
deviation a relative standard error of about 1/sqrt(2(n - 1)); the tolerances below are 4 of those
(a true model fails one with probability below 1e-4; the draws are seeded, so the test is
deterministic). A random walk of increments N(0, q^2 dt) has variance q^2 T after T; a first-order
lag of time constant tau answers a unit step with 1 - exp(-t/tau); a zero-order hold at f Hz changes
only at multiples of 1/f. A delay of N physics steps shows step k the state of step k - N, exactly.
"""

import math

import numpy as np
import pytest

from flightctl.control.pid import PidAutopilot
from flightctl.core.state import VehicleState
from flightctl.flight.loop import fly
from flightctl.flight.parts.sensors import CommandDelayPart, SensorsPart, TruthSensors, sensor_parts
from flightctl.flight.scenario import ScenarioError, apply_overrides, load_scenario
from flightctl.flight.sensors_model import (SENSOR_KEYS, SENSOR_PRESETS, SensorModel, is_ideal, steps_of_ms)

DT = 1.0 / 120.0
ZERO = {k: 0.0 for k in SENSOR_KEYS}


def truth(**kw) -> VehicleState:
    s = VehicleState(t_s=0.0, x_rwy_ft=-20000.0, y_rwy_ft=100.0, h_rwy_ft=3000.0, vx_rwy_fps=500.0, vy_rwy_fps=-5.0,
                     hdot_fps=-150.0, psi_rwy_deg=1.0, vtas_fps=520.0, vground_fps=math.hypot(500.0, -5.0),
                     keas_kt=280.0, mach=0.5, qbar_psf=265.0, alpha_deg=6.0, beta_deg=0.5, phi_deg=10.0,
                     theta_deg=-10.0, psi_deg=150.0, gamma_deg=-16.7, p_rps=0.01, q_rps=-0.02, r_rps=0.03,
                     nz_g=1.1, ny_g=0.01, gear_pos_norm=0.0)
    for k, v in kw.items():
        setattr(s, k, v)
    return s


def samples(values: dict, n: int, seed: int = 7, every: int = 2) -> tuple[list[VehicleState], SensorModel]:
    m = SensorModel({**ZERO, **values}, seed, DT)
    s = truth()
    out = []
    for i in range(n):
        s.t_s = i * every * DT
        o = m.measure(s, i * every)
        out.append(VehicleState(**{f: getattr(o, f) for f in o.__slots__}))
    return out, m


N = 20000
DEG = 180.0 / math.pi
CHANNELS = [  # (sigma key, bias key, per axis: measured minus true -> error in the sigma's unit, and its bias's name)
    ("gyro_noise_dps", "gyro_bias_dps", ((lambda o, s: (o.p_rps - s.p_rps) * DEG, "gyro_p_dps"),
                                         (lambda o, s: (o.q_rps - s.q_rps) * DEG, "gyro_q_dps"),
                                         (lambda o, s: (o.r_rps - s.r_rps) * DEG, "gyro_r_dps"))),
    ("accel_noise_g", "accel_bias_g", ((lambda o, s: o.nz_g - s.nz_g, "accel_nz_g"),
                                       (lambda o, s: o.ny_g - s.ny_g, "accel_ny_g"))),
    ("alpha_noise_deg", "alpha_bias_deg", ((lambda o, s: o.alpha_deg - s.alpha_deg, "alpha_deg"),)),
    ("beta_noise_deg", "beta_bias_deg", ((lambda o, s: o.beta_deg - s.beta_deg, "beta_deg"),)),
    ("airspeed_noise_pct", "airspeed_bias_pct", ((lambda o, s: 100.0 * (o.keas_kt / s.keas_kt - 1.0), "airspeed_frac"),)),
    ("mach_noise", "mach_bias", ((lambda o, s: o.mach - s.mach, "mach"),)),
    ("attitude_noise_deg", "attitude_bias_deg", ((lambda o, s: o.phi_deg - s.phi_deg, "phi_deg"),
                                                 (lambda o, s: o.theta_deg - s.theta_deg, "theta_deg"),
                                                 (lambda o, s: o.psi_deg - s.psi_deg, "psi_deg"))),
    ("nav_position_noise_ft", "nav_position_bias_ft", ((lambda o, s: o.x_rwy_ft - s.x_rwy_ft, "x_ft"),
                                                       (lambda o, s: o.y_rwy_ft - s.y_rwy_ft, "y_ft"))),
    ("nav_height_noise_ft", "nav_height_bias_ft", ((lambda o, s: o.h_rwy_ft - s.h_rwy_ft, "h_ft"),)),
    ("nav_velocity_noise_fps", "nav_velocity_bias_fps", ((lambda o, s: o.vx_rwy_fps - s.vx_rwy_fps, "vx_fps"),
                                                         (lambda o, s: o.vy_rwy_fps - s.vy_rwy_fps, "vy_fps"),
                                                         (lambda o, s: o.hdot_fps - s.hdot_fps, "hdot_fps"))),
]


@pytest.mark.parametrize("noise_key,bias_key,axes", CHANNELS, ids=[c[0] for c in CHANNELS])
def test_noise_has_the_specified_mean_and_standard_deviation(noise_key, bias_key, axes):
    sigma, bias_sigma = 0.3, 0.5
    got, m = samples({noise_key: sigma, bias_key: bias_sigma}, N)
    s = truth()
    centred = []
    for error, bias_name in axes:
        e = np.array([error(o, s) for o in got])
        bias = m.biases[bias_name] * (100.0 if bias_name == "airspeed_frac" else 1.0)
        assert bias != 0.0
        assert abs(e.mean() - bias) < 4.0 * sigma / math.sqrt(N), bias_name
        assert abs(e.std(ddof=1) / sigma - 1.0) < 4.0 / math.sqrt(2.0 * (N - 1)), bias_name
        # successive samples are independent (lag-1 autocorrelation ~ N(0, 1/n))
        d = e - e.mean()
        assert abs(np.dot(d[1:], d[:-1]) / np.dot(d, d)) < 4.0 / math.sqrt(N), bias_name
        centred.append(d)
    for i in range(len(centred)):  # and so are the axes of one sensor (correlation ~ N(0, 1/n))
        for j in range(i):
            a, b = centred[i], centred[j]
            assert abs(np.dot(a, b) / math.sqrt(np.dot(a, a) * np.dot(b, b))) < 4.0 / math.sqrt(N), (i, j)
    assert len({m.biases[name] for _, name in axes}) == len(axes)  # each axis its own turn-on bias


def test_qbar_carries_twice_the_relative_airspeed_error_and_tas_the_same():
    got, _ = samples({"airspeed_noise_pct": 1.0, "airspeed_bias_pct": 2.0}, 50)
    s = truth()
    for o in got:
        e = o.keas_kt / s.keas_kt
        assert o.vtas_fps / s.vtas_fps == pytest.approx(e, rel=1e-14)
        assert o.qbar_psf / s.qbar_psf == pytest.approx(e * e, rel=1e-14)


def test_turn_on_biases_across_seeds_have_zero_mean_and_the_specified_sigma():
    n, sigma = 4000, 0.2
    b = np.array([SensorModel({**ZERO, "alpha_bias_deg": sigma}, seed, DT).biases["alpha_deg"] for seed in range(n)])
    assert abs(b.mean()) < 4.0 * sigma / math.sqrt(n)
    assert abs(b.std(ddof=1) / sigma - 1.0) < 4.0 / math.sqrt(2.0 * (n - 1))


def test_gyro_drift_is_a_random_walk_of_variance_q2_t():
    n, q, steps = 4000, 0.01, 6000  # T = 50 s in one interval, then 2 s in 120 more
    first, second = [], []
    for seed in range(n):
        m = SensorModel({**ZERO, "gyro_drift_dps_per_sqrt_s": q}, seed, DT)
        s = truth()
        b0 = m.measure(s, 0).p_rps
        first.append((m.measure(s, steps).p_rps - b0) * 180.0 / math.pi)
        for k in range(steps + 2, steps + 242, 2):
            o = m.measure(s, k)
        second.append((o.p_rps - s.p_rps) * 180.0 / math.pi - first[-1])
    for got, t in ((first, steps * DT), (second, 240 * DT)):
        var = np.var(got, ddof=1)
        assert abs(var / (q * q * t) - 1.0) < 4.0 * math.sqrt(2.0 / (n - 1))


def test_air_data_lag_answers_a_step_with_one_minus_exp():
    tau = 0.2
    m = SensorModel({**ZERO, "air_data_lag_s": tau}, 1, DT)
    s = truth(alpha_deg=0.0)
    assert m.measure(s, 0).alpha_deg == 0.0  # starts on the true value
    s.alpha_deg = 1.0
    for k in range(2, 240, 2):
        assert m.measure(s, k).alpha_deg == pytest.approx(1.0 - math.exp(-(k * DT) / tau), abs=1e-12)


def test_navigation_is_held_between_updates_at_its_rate():
    m = SensorModel({**ZERO, "nav_rate_hz": 10.0}, 1, DT)
    s = truth()
    seen = []
    for k in range(0, 121, 2):
        s.t_s, s.x_rwy_ft, s.h_rwy_ft = k * DT, -20000.0 + 5.0 * k, 3000.0 - 1.25 * k
        o = m.measure(s, k)
        seen.append((k, o.x_rwy_ft, o.h_rwy_ft))
    for k, x, h in seen:
        k_update = (k // 12) * 12  # the last multiple of 0.1 s (12 steps at 120 Hz)
        assert (x, h) == (-20000.0 + 5.0 * k_update, 3000.0 - 1.25 * k_update), k


def test_zero_errors_measure_the_true_state_exactly():
    got, _ = samples({}, 3)
    s = truth()
    for o in got:
        assert all(getattr(o, f) == getattr(s, f) for f in s.__slots__ if f != "t_s")


def test_presets_and_overrides_resolve_and_ideal_is_the_truth_itself():
    sc = load_scenario("nominal")
    assert sc.sensors.values() == SENSOR_PRESETS["ideal"] and is_ideal(sc.sensors.values())
    parts = sensor_parts(sc, 120.0, 2)
    assert [p.name for p in parts] == ["sensors"] and isinstance(parts[0].model, TruthSensors)
    nominal = load_scenario("sensors-nominal")
    assert nominal.sensors.values() == SENSOR_PRESETS["nominal"]
    assert [p.name for p in sensor_parts(nominal, 120.0, 2)] == ["command_delay", "sensor_delay", "sensors"]
    over = apply_overrides(nominal, ["sensors.gyro_noise_dps=0.5", "sensors.command_delay_ms=0"])
    v = over.sensors.values()
    assert v["gyro_noise_dps"] == 0.5 and v["alpha_bias_deg"] == SENSOR_PRESETS["nominal"]["alpha_bias_deg"]
    assert over.to_dict()["sensors"] == {"preset": "nominal", "gyro_noise_dps": 0.5, "command_delay_ms": 0.0}
    assert [p.name for p in sensor_parts(over, 120.0, 2)] == ["sensor_delay", "sensors"]
    back = apply_overrides(over, ["sensors.preset=degraded"])  # the overrides stay on the new preset
    assert back.sensors.values()["gyro_noise_dps"] == 0.5
    assert back.sensors.values()["alpha_bias_deg"] == SENSOR_PRESETS["degraded"]["alpha_bias_deg"]
    assert "sensors" not in sc.to_dict()  # the default is not written


@pytest.mark.parametrize("item,fragment", [
    ("sensors.preset=perfect", 'sensors.preset = "perfect" is not one of "ideal", "nominal", "degraded"'),
    ("sensors.gyro_noise_dps=-0.1", "sensors.gyro_noise_dps = -0.1 is out of range [0, 10.0]"),
    ("sensors.measurement_delay_ms=5000", "sensors.measurement_delay_ms = 5000.0 is out of range [0, 1000.0]"),
    ("sensors.gyro_noise=0.1", "sensors.gyro_noise is not a known key (allowed: preset, gyro_noise_dps,"),
    ("sensors.nav_rate_hz=true", "sensors.nav_rate_hz = true has type boolean; expected a number in [0, 1000.0]"),
])
def test_bad_sensor_entries_are_refused_in_one_line(item, fragment):
    with pytest.raises(ScenarioError) as info:
        apply_overrides(load_scenario("nominal"), [item])
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("scenarios/nominal.toml --set: ") and fragment in msg, msg


def test_a_sensors_table_in_a_file_is_checked_with_its_name(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "nominal"\ndescription = "d"\nverifies = "v"\n[sensors]\npreset = "nominal"\n'
                 'alpha_bias_deg = 11.0\n')
    with pytest.raises(ScenarioError, match=r"^.*s\.toml: sensors\.alpha_bias_deg = 11\.0 is out of range \[0, 10\.0\]$"):
        load_scenario(p)


def test_the_sensor_stream_is_independent_of_the_turbulence_stream():
    """Same seed, other errors: the sensor draws are their own; the turbulence is JSBSim's, so a
    flight with ideal sensors is the same whatever the sensor keys would have drawn."""
    a = SensorModel({**ZERO, "alpha_bias_deg": 1.0}, 5, DT).biases["alpha_deg"]
    b = SensorModel({**ZERO, "alpha_bias_deg": 1.0}, 6, DT).biases["alpha_deg"]
    assert a != b and a == SensorModel({**ZERO, "alpha_bias_deg": 1.0}, 5, DT).biases["alpha_deg"]
    assert steps_of_ms(10.0, 120.0) == 1 and steps_of_ms(25.0, 120.0) == 3 and steps_of_ms(0.0, 120.0) == 0


class Spy(PidAutopilot):
    """The PID, keeping what it measured at each of its steps."""

    def __init__(self):
        super().__init__()
        self.seen = []

    def step(self, state, cmd, dt_s):
        self.seen.append((round(state.t_s * 120.0), state.t_s, state.alpha_deg, state.keas_kt, state.h_rwy_ft))
        return super().step(state, cmd, dt_s)


@pytest.mark.parametrize("n", [1, 3])
def test_a_measurement_delay_of_n_steps_shifts_the_measurements_by_exactly_n_steps(n):
    sc = apply_overrides(load_scenario("nominal"), ["sim.t_max_s=3.0", f"sensors.measurement_delay_ms={n * 1000.0 / 120.0}"])
    from flightctl.flight.loop import FlightConfig

    spy = Spy()
    r = fly(sc, spy, config=FlightConfig(record_every=1))  # truth recorded at every physics step
    rows = {round(t * 120.0): i for i, t in enumerate(r["t_s"])}
    checked = 0
    for j, (k_meas, t_meas, alpha, keas, h) in enumerate(spy.seen[2:], start=2):  # after the start's steps
        k = 2 * (j - 1)  # the autopilot's physics step (every 2 steps from 0; one step before at start)
        want = rows[max(k - n, 0)]
        assert (alpha, keas, h) == (r["alpha_deg"][want], r["keas_kt"][want], r["h_rwy_ft"][want]), k
        assert k_meas == max(k - n, 0)
        checked += 1
    assert checked > 150


class FakeSim:
    def __init__(self):
        self.writes = []
        self.step = 0

    def set_surface_commands(self, cmds):
        self.writes.append((self.step, list(cmds)))


class FakeCtx:
    def __init__(self, sim):
        self.sim = sim
        self.send_cmds = sim.set_surface_commands


@pytest.mark.parametrize("n", [1, 2, 5])
def test_a_command_delay_of_n_steps_reaches_jsbsim_exactly_n_steps_later(n):
    sim, every = FakeSim(), 2
    part = CommandDelayPart(n, every)
    ctx = FakeCtx(sim)
    due = part.start(ctx)
    assert ctx.send_cmds == part.push
    sent = {}
    for k in range(0, 60):
        sim.step = k
        if k == due:  # the loop's order: the delay line, then the allocator
            due = part.step(k)
        if k % every == 0:
            cmds = [float(k)] * 7
            sent[k] = cmds
            ctx.send_cmds(cmds)
    assert sim.writes and all(sent[k - n] == cmds for k, cmds in sim.writes)
    assert [k for k, _ in sim.writes] == list(range(n, 60, every))[:len(sim.writes)]


def test_the_sensors_part_with_ideal_sensors_hands_on_the_true_state_object():
    class Ctx:
        truth = VehicleState()
        meas = None

    part = SensorsPart()
    ctx = Ctx()
    part.start(ctx)
    assert ctx.meas is ctx.truth
