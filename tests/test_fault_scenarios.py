"""Actuator faults through the scenario path ([[faults]] -> flightctl.flight.parts.faults -> JSBSim), their
detection and the constrained allocator's reconfiguration (flightctl.control.allocation.constrained).

References: a jam holds the jam position from the physics step the fault acts on (aircraft/hl20/README.md);
loss of effectiveness scales the surface's increments of NASA's DAVE-ML build-up (flightctl.vehicle.daveml)
by its factor; a reconfigured allocator holds a failed surface at its measured position, and the moment
demand is met by the others, with that surface's moment Bs_i (x_i - x0_i) in the balance
(held_moment "model": the least-squares optimality of the remaining six, checked against scipy's
bounded least squares) or left to the autopilot's feedback (the default, "feedback": the six allocate
as if the surface sat at its base deflection); a fault never detected leaves the flight software as it
was: the flight is bit-identical up to the fault.
"""

import numpy as np
import pytest

from flightctl.control.allocation.constrained import ConstrainedAllocator
from flightctl.control.pid import PidAutopilot
from flightctl.flight.loop import FlightConfig, fly
from flightctl.flight.parts.faults import FaultsPart
from flightctl.flight.scenario import FaultSpec, ScenarioError, apply_overrides, load_scenario
from flightctl.vehicle.sim import SURFACES, Simulation
from test_aero_checkcases import OUTPUTS, evaluate_in_jsbsim
from test_faults import SUFFIX
from test_uncertainty import STATE, _increment

LL = SURFACES.index("left_lower_body_flap")


def short(*sets, base="nominal"):
    return apply_overrides(load_scenario(base), ["sim.t_max_s=12.0", *sets])


JAM = ["faults.0.t_s=5.0"]


@pytest.fixture(scope="module")
def jam_runs():
    sc = short(*JAM, base="jam-lower-body-flap")
    return {a: fly(sc, PidAutopilot(), config=FlightConfig(allocator=a)) for a in ("nasa", "constrained")}


def test_a_jammed_surface_holds_the_jam_value_from_its_time_on(jam_runs):
    for r in jam_runs.values():
        t, pos = r["t_s"], r["left_lower_body_flap_pos_deg"]
        after = t > 5.0  # the row at step k shows the position after JSBSim's step k - 1
        assert after.sum() > 300 and np.all(pos[after] == 10.0)
        assert pos[t <= 5.0][-1] != 10.0  # it was elsewhere before
        ev = [(e["t_s"], e["kind"]) for e in r.events if e["kind"].startswith(("fault", "reconf"))]
        assert ev[:2] == [(5.0, "fault"), (5.5, "fault_detected")]


def test_detection_reallocates_with_the_failed_surface_at_its_measured_position(jam_runs):
    c, n = jam_runs["constrained"], jam_runs["nasa"]
    t = c["t_s"]
    cmd = c["left_lower_body_flap_cmd_deg"]
    assert np.all(cmd[t >= 5.5] == 10.0)  # the allocator's command is where the flap is
    assert np.all(cmd[(t > 0.5) & (t < 5.5)] != 10.0)
    assert np.any(n["left_lower_body_flap_cmd_deg"][t >= 5.5] != 10.0)  # the mixer goes on commanding it
    texts = {e["kind"]: e["text"] for e in c.events}
    assert "reallocated by the constrained allocator: left_lower_body_flap (jam)" in texts["reconfigured"]
    assert "does not reconfigure" in {e["kind"]: e["text"] for e in n.events}["reconfigured"]


def test_a_fault_never_detected_leaves_the_flight_unchanged_until_it_acts():
    plain = fly(short(), PidAutopilot())
    sc = short(*JAM, base="jam-lower-body-flap")
    undetected = apply_overrides(sc, ["faults.0.detect_delay_s=3000"])  # detected after the flight's end
    r = fly(undetected, PidAutopilot())
    before = r["t_s"] <= 5.0
    for name in plain.columns:
        assert np.array_equal(plain[name][before], r[name][before]), name
    assert not [e for e in r.events if e["kind"] in ("fault_detected", "reconfigured")]
    assert not np.array_equal(plain["left_lower_body_flap_pos_deg"], r["left_lower_body_flap_pos_deg"])


def test_loss_of_effectiveness_from_a_scenario_scales_the_increments_by_its_factor(dave_model):
    """The wing-flap-loe scenario's faults written by the faults part: every coefficient moves by
    (factor - 1) times each wing flap's own increment of NASA's build-up."""
    sim = Simulation()
    out, actual = evaluate_in_jsbsim(sim, STATE)
    ref = dave_model.evaluate(actual)
    sc = load_scenario("wing-flap-loe")

    class Ctx:
        rate_hz = 120.0
        events, failures = [], []

        def event(self, t, kind, text):
            self.events.append((t, kind, text))

    ctx = Ctx()
    ctx.sim = sim
    part = FaultsPart(sc.faults)
    k = part.start(ctx)
    assert k == 150 * 120
    part.step(k)
    sim.run_ic()
    for dml, name in OUTPUTS.items():
        inc = ref[_increment(dml, SUFFIX["left_wing_flap"])] + ref[_increment(dml, SUFFIX["right_wing_flap"])]
        assert sim.get(name) - out[dml] == pytest.approx((0.5 - 1.0) * inc, abs=1e-9), name
    assert [e[1] for e in ctx.events] == ["fault", "fault"]
    assert "left_wing_flap 50 % loss of effectiveness" in ctx.events[0][2]


def test_the_shipped_fault_scenarios_say_what_fails():
    jam = load_scenario("jam-lower-body-flap").faults
    assert jam == (FaultSpec("jam", "left_lower_body_flap", 150.0, 0.5, position_deg=10.0),)
    rud = load_scenario("rudder-jam").faults[0]
    assert (rud.kind, rud.surface, rud.value()) == ("jam", "rudder", 0.0)
    loe = load_scenario("wing-flap-loe").faults
    assert {(f.surface, f.factor) for f in loe} == {("left_wing_flap", 0.5), ("right_wing_flap", 0.5)}
    rl = load_scenario("rate-limit-half").faults[0]
    assert (rl.surfaces, rl.rate_limit_dps) == (SURFACES, 15.0)


def test_a_jam_position_may_be_a_fraction_of_the_travel():
    sc = apply_overrides(load_scenario("jam-lower-body-flap"), ["faults.0.position_frac=0.25"])
    f = sc.faults[0]
    assert f.position_deg is None and f.value() == 15.0  # lower body flap: 0 .. 60 deg
    up = apply_overrides(sc, ["faults.0.surface=left_upper_body_flap"]).faults[0]
    assert up.value() == -45.0  # upper body flap: -60 .. 0 deg
    assert sc.to_dict()["faults"][0]["position_frac"] == 0.25


@pytest.mark.parametrize("item,fragment", [
    ("faults.0.kind=stuck", 'faults.0.kind = "stuck" is not one of "jam", "hardover", "float", "loss_of_effectiveness", "rate_limit"'),
    ("faults.0.surface=all", 'faults.0.surface = "all" is not allowed for kind = "jam"'),
    ("faults.0.surface=elevon", 'faults.0.surface = "elevon" is not one of "left_wing_flap"'),
    ("faults.0.position_deg=-10", "faults.0.position_deg = -10.0 is out of range [0.0, 60.0] (left_lower_body_flap's limits)"),
    ("faults.0.t_s=900", "faults.0.t_s = 900.0 is out of range [0.0, sim.t_max_s = 900.0)"),
    ("faults.0.detect_delay_s=-1", "faults.0.detect_delay_s = -1.0 is out of range [0, 3600]"),
    ("faults.0.factor=0.5", "faults.0.factor is not a known key (allowed: kind, surface, t_s, detect_delay_s, position_deg, position_frac)"),
    ("faults.1.t_s=3", "faults.1.t_s does not exist (the scenario has 1 fault(s); use faults.N.KEY)"),
])
def test_bad_fault_entries_are_refused_in_one_line(item, fragment):
    with pytest.raises(ScenarioError) as info:
        apply_overrides(load_scenario("jam-lower-body-flap"), [item])
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("scenarios/jam-lower-body-flap.toml --set: ") and fragment in msg, msg


@pytest.mark.parametrize("body,fragment", [
    ('[[faults]]\nkind = "loss_of_effectiveness"\nsurface = "rudder"\nt_s = 1.0\n', "faults.0.factor is required (a number in [0, 1])"),
    ('[[faults]]\nkind = "rate_limit"\nsurface = "all"\nt_s = 1.0\nrate_limit_dps = 0.0\n', "faults.0.rate_limit_dps = 0.0 is out of range (0, 30]"),
    ('[[faults]]\nkind = "jam"\nsurface = "rudder"\nt_s = 1.0\n', "faults.0 needs exactly one of position_deg or position_frac"),
    ('[[faults]]\nkind = "jam"\nsurface = "rudder"\nt_s = 1.0\nposition_deg = 1.0\nposition_frac = 0.5\n', "faults.0 gives both position_deg and position_frac"),
    ('[[faults]]\nsurface = "rudder"\nt_s = 1.0\n', 'faults.0.kind is required (one of "jam",'),
    ('[[faults]]\nkind = "hardover"\nsurface = "rudder"\nt_s = 1.0\nstop = "up"\n', 'faults.0.stop = "up" is not one of "upper", "lower"'),
    ('faults = 3\n', "faults = 3 has type integer; expected an array of tables"),
])
def test_bad_fault_tables_in_a_file_are_refused_in_one_line(tmp_path, body, fragment):
    p = tmp_path / "f.toml"
    p.write_text('base = "nominal"\ndescription = "d"\nverifies = "v"\n' + body)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{p}: ") and fragment in msg, msg


# ------------------------------------------------------------------ the allocator's reconfiguration


def allocator(**kw) -> ConstrainedAllocator:
    a = ConstrainedAllocator(**kw)
    a.set_condition(0.6, 6.0, 250.0)
    return a


def test_a_held_surface_stays_at_its_measured_position_and_the_others_meet_the_demand():
    healthy = allocator()
    h = list(healthy.allocate(-4.0, 3.0, 1.0, 20.0).commands_deg)
    assert max(map(abs, healthy.residual_coeffs)) < 1e-6  # the healthy demand is feasible
    a = allocator(held_moment="model")
    a.set_failure(LL, "jam")
    a.set_surface_positions([0.0, 0.0, -7.0, -7.0, 10.0, 20.0, 0.0])
    cmds = a.allocate(-4.0, 3.0, 1.0, 20.0).commands_deg
    assert cmds[LL] == 10.0 and cmds != h
    assert a.demand_coeffs == pytest.approx(healthy.demand_coeffs, abs=1e-15)
    assert max(map(abs, a.residual_coeffs)) < 1e-6  # met by the other six with the flap's moment counted


UL = SURFACES.index("left_upper_body_flap")


def test_in_feedback_mode_a_held_surface_is_out_of_the_balance():
    """held_moment "feedback" (the default): the held flap's column is zero, its command is its
    measured position, and the other six allocate exactly as if it sat at its base deflection with
    its moment counted (held_moment "model" with the flap held at x0, where its moment is zero),
    meeting the whole demand; with the flap's moment counted at -45 deg they would not."""
    fb = allocator()
    assert fb.held_moment == "feedback"
    fb.set_failure(UL, "jam")
    fb.set_surface_positions([0.0, 0.0, -45.0, 0.0, 0.0, 0.0, 0.0])
    bs = fb.problem(-4.0, 3.0, 1.0, 0.0)[6]
    assert [row[UL] for row in bs] == [0.0, 0.0, 0.0] and bs[1][UL + 1] != 0.0
    cmds = list(fb.allocate(-4.0, 3.0, 1.0, 0.0).commands_deg)
    at_base = allocator(held_moment="model")
    at_base.set_failure(UL, "jam")
    at_base.set_surface_positions([0.0] * 7)  # x0 of the upper flaps at speedbrake 0
    ref = list(at_base.allocate(-4.0, 3.0, 1.0, 0.0).commands_deg)
    assert cmds[UL] == -45.0 and ref[UL] == 0.0
    # equal up to the tertiary term's bias: the rows' common scale counts the held column in "model"
    assert [c for i, c in enumerate(cmds) if i != UL] == pytest.approx([c for i, c in enumerate(ref) if i != UL], abs=1e-5)
    assert max(map(abs, fb.residual_coeffs)) < 1e-6
    model = allocator(held_moment="model")
    model.set_failure(UL, "jam")
    model.set_surface_positions([0.0, 0.0, -45.0, 0.0, 0.0, 0.0, 0.0])
    assert list(model.allocate(-4.0, 3.0, 1.0, 0.0).commands_deg) != cmds
    with pytest.raises(ValueError, match="held_moment = 'none' is not one of feedback, model"):
        ConstrainedAllocator(held_moment="none")


@pytest.mark.parametrize("held_moment, departs", [("model", True), ("feedback", False)])
def test_an_upper_flap_jammed_at_minus_45_deg_departs_only_with_its_moment_fed_forward(monkeypatch, held_moment, departs):
    """docs/faults.md: on the outer glideslope (300 KEAS, 10,000 ft) the left upper body flap jammed
    at -45 deg at 1 s, detected 0.5 s later. With the held flap's moment fed forward through the
    linear onboard model the SMC/SMDO departs (body rate beyond 3 rad/s) within seconds; with it left
    to the autopilot's feedback the flight flies on."""
    from flightctl.control import make_autopilot
    from flightctl.flight import loop

    monkeypatch.setattr(loop, "make_allocator", lambda name: ConstrainedAllocator(held_moment=held_moment))
    sc = apply_overrides(load_scenario("jam-lower-body-flap"), [
        "seed=1001", "sim.t_max_s=8.0", "initial.x_rwy_ft=-33975.0", "initial.y_rwy_ft=0.0", "initial.h_rwy_ft=10000.0",
        "initial.psi_rwy_deg=0.0", "initial.keas_kt=300.0", "initial.gamma_deg=-20.0",
        "faults.0.surface=left_upper_body_flap", "faults.0.position_deg=-45.0", "faults.0.t_s=1.0"])
    r = fly(sc, make_autopilot("smc"), config=FlightConfig(allocator="constrained"))
    assert (r.summary["status"] == "diverged") == departs, r.summary["status"]
    after = r["t_s"] > 1.6
    assert np.all(r["left_upper_body_flap_pos_deg"][after] == -45.0)
    if not departs:
        assert np.max(np.abs(r["beta_deg"][after])) < 3.0


def test_the_reconfigured_solution_is_the_bounded_least_squares_optimum_of_the_rest():
    """With the jammed flap fixed, the other six solve min u'Hu - 2g'u in their box: no worse than
    scipy's bounded least squares on the same problem, and optimal by its KKT conditions."""
    from scipy.optimize import lsq_linear

    a = allocator(one_sided=False)
    a.set_failure(LL, "jam")
    a.set_surface_positions([0.0, 0.0, 0.0, 0.0, 45.0, 0.0, 0.0])
    h, g, lo, hi, x0, demand, bs = a.problem(-12.0, 6.0, 2.0, 10.0)
    assert lo[LL] == hi[LL] == 45.0 - x0[LL]
    u = np.array(a.allocate(-12.0, 6.0, 2.0, 10.0).commands_deg) - np.array(x0)
    assert u[LL] == lo[LL]
    free = [i for i in range(7) if i != LL]
    hm, gv, lo, hi = np.array(h), np.array(g), np.array(lo), np.array(hi)
    rhs = gv[free] - hm[free, LL] * u[LL]
    lmat = np.linalg.cholesky(hm[np.ix_(free, free)])  # u'Hu - 2g'u = |L'u - L^-1 rhs|^2 + const
    ref = lsq_linear(lmat.T, np.linalg.solve(lmat, rhs), bounds=(lo[free], hi[free]), method="bvls", tol=1e-14).x
    f = lambda z: float(z @ hm[np.ix_(free, free)] @ z - 2.0 * rhs @ z)  # noqa: E731
    assert f(u[free]) <= f(ref) + 1e-9 * max(1.0, abs(f(ref)))
    grad = 2.0 * (hm @ u - gv)
    for i in free:
        if u[i] <= lo[i] + 1e-9:
            assert grad[i] >= -1e-5
        elif u[i] >= hi[i] - 1e-9:
            assert grad[i] <= 1e-5
        else:
            assert abs(grad[i]) <= 1e-5


def test_loss_of_effectiveness_and_a_rate_limit_reach_the_allocation():
    a = allocator()
    a.set_failure(0, "loss_of_effectiveness", 0.5)
    a.set_failure(1, "loss_of_effectiveness", 0.5)
    _, _, _, _, _, _, bs_half = a.problem(-4.0, 0.0, 0.0, 0.0)
    _, _, _, _, _, _, bs = allocator().problem(-4.0, 0.0, 0.0, 0.0)
    for r in range(3):
        assert bs_half[r][0] == 0.5 * bs[r][0] and bs_half[r][1] == 0.5 * bs[r][1] and bs_half[r][6] == bs[r][6]
    b = allocator()
    b.set_dt(1.0 / 60.0)
    b.reset([0.0] * 4 + [20.0, 20.0, 0.0])
    b.set_failure(6, "rate_limit", 6.0)
    for _ in range(3):
        prev = list(b.result.commands_deg)
        cmds = b.allocate(0.0, 0.0, 25.0, 20.0).commands_deg
        assert abs(cmds[6] - prev[6]) <= 6.0 / 60.0 + 1e-12
    with pytest.raises(ValueError, match="kind = 'stuck' is not one of"):
        b.set_failure(0, "stuck")
    with pytest.raises(ValueError, match=r"out of range \[0, 1\]"):
        b.set_failure(0, "loss_of_effectiveness", 1.5)


def test_the_report_shows_the_faults_time_and_kind(jam_runs):
    from flightctl.analysis import report as R

    case = R.build_cases([jam_runs["constrained"]])[0]
    head, rows = R.table_faults(case)
    assert head == ["controller", "t (s)", "event", "what"]
    assert rows[0] == ["pid", "5.00", "fault", "fault: left_lower_body_flap jammed at +10.0 deg"]
    assert [r[1:3] for r in rows] == [["5.00", "fault"], ["5.50", "fault_detected"], ["5.50", "reconfigured"]]
    md = R.render_markdown([case], "t")
    assert "### Actuator faults (occurrence, detection, reallocation)" in md
    assert "| pid | 5.00 | fault | fault: left_lower_body_flap jammed at +10.0 deg |" in md
    plain = R.build_cases([fly(short(), PidAutopilot())])[0]
    assert R.table_faults(plain) is None and "Actuator faults" not in R.render_markdown([plain], "t")


# ------------------------------------------------------------------ the fault campaign


BODY_FLAPS = ("left_upper_body_flap", "right_upper_body_flap", "left_lower_body_flap", "right_lower_body_flap")


def jam_campaign(**kw):
    from flightctl.analysis.campaign import build_campaign

    spec = {"name": "jam", "scenarios": ["jam-lower-body-flap"], "controllers": ["pid"], "flights": 40, "seed": 7,
            "dispersions": {"faults.0.surface": {"dist": "choice", "values": list(BODY_FLAPS)},
                            "faults.0.position_frac": {"dist": "uniform", "low": 0.0, "high": 1.0},
                            "faults.0.t_s": {"dist": "uniform", "low": 0.0, "high": 300.0}}}
    spec.update(kw)
    return build_campaign(spec, "campaigns/jam.toml", preflight=False)


def test_a_campaign_disperses_which_surface_jams_where_in_its_travel_and_when():
    """The jammed surface and its position are drawn together: each flight's jam lies in its own
    flap's travel (upper -60..0 deg, lower 0..60 deg), at lo + frac (hi - lo)."""
    from flightctl.vehicle.surfaces import LIMITS_DEG, SURFACE_ORDER

    c = jam_campaign(allocator="constrained")
    seen = set()
    for i in range(c.flights):
        task, d = c.task("jam-lower-body-flap", "pid", i), c.draws(i)
        (f,) = task.scenario.faults
        lo, hi = LIMITS_DEG[SURFACE_ORDER.index(d["faults.0.surface"])]
        assert (f.surface, f.t_s, f.position_deg, f.detect_delay_s) == (d["faults.0.surface"], d["faults.0.t_s"], None, 0.5)
        assert f.value() == lo + d["faults.0.position_frac"] * (hi - lo) and lo <= f.value() <= hi
        assert task.allocator == "constrained"
        seen.add(f.surface)
    assert seen == set(BODY_FLAPS)
    # the surface alone cannot be dispersed: the scenario's +10 deg is outside an upper flap's travel
    from flightctl.analysis.campaign import CampaignError

    with pytest.raises(CampaignError) as e:
        jam_campaign(dispersions={"faults.0.surface": {"dist": "choice", "values": list(BODY_FLAPS)}})
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("campaigns/jam.toml: dispersions.faults.0.surface") and \
        "faults.0.position_deg = 10.0 is out of range [-60.0, 0.0] (left_upper_body_flap's limits)" in msg, msg


def test_a_campaign_flies_its_allocator_and_refuses_an_unknown_one():
    import dataclasses

    from flightctl.analysis.campaign import CampaignError, fly_task, outcome
    from flightctl.analysis.metrics import attach_metrics

    plain, constrained = jam_campaign(), jam_campaign(allocator="constrained")
    assert plain.allocator == "nasa" and plain.fingerprint() == jam_campaign(allocator="nasa").fingerprint()
    assert constrained.fingerprint() != plain.fingerprint()
    with pytest.raises(CampaignError, match=r"^campaigns/jam.toml: allocator = 'lsq' is not one of nasa, constrained$"):
        jam_campaign(allocator="lsq")
    rows = {}
    for c in (plain, constrained):
        task = c.task("jam-lower-body-flap", "pid", 0)
        task = dataclasses.replace(task, scenario=apply_overrides(task.scenario, ["sim.t_max_s=8.0", *JAM]))
        row = fly_task(task)
        direct = outcome(attach_metrics(fly(task.scenario, PidAutopilot(), config=FlightConfig(allocator=c.allocator))))
        assert {k: row[k] for k in direct if k not in ("wall_time_s", "host")} == \
            {k: v for k, v in direct.items() if k not in ("wall_time_s", "host")}
        rows[c.allocator] = row
    assert rows["nasa"]["rms_nz_g"] != rows["constrained"]["rms_nz_g"]  # the allocator was flown


def test_the_shipped_fault_campaigns_fly_the_same_jams_with_and_without_detection():
    import dataclasses

    from flightctl.analysis.campaign import load_campaign

    det, undet = load_campaign("body-flap-jam"), load_campaign("body-flap-jam-undetected")
    assert det.allocator == undet.allocator == "constrained" and det.controllers == undet.controllers == ("smc", "pid")
    for i in range(det.flights):
        a, b = det.task("jam-lower-body-flap", "smc", i).scenario, undet.task("jam-lower-body-flap", "smc", i).scenario
        assert a.faults[0].detect_delay_s == 0.5 and b.faults[0].detect_delay_s > b.sim.t_max_s  # never detected
        assert a.seed == b.seed and a.faults[0] == dataclasses.replace(b.faults[0], detect_delay_s=0.5)
