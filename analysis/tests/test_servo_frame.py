"""The servo frame's model (fmu/servo_frame/servo_frame.py) on a linear spring specimen,
against hand-computed numbers; no FMU, no master (test_servo_frame_cosim.py runs the
FMU in libcosim and fmpy).

The spring stands for the specimen FMU: its platen moves at the frame's output velocity
over each step (exactly what FdemSpecimen does), its force is ``K u``, and the two are
coupled as libcosim's fixedStep algorithm couples FMUs (both step from ``t_k`` with
the values of ``t_k``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "fmu" / "servo_frame"))
import servo_frame as sf  # noqa: E402

K = 2.75e10  # N/m2: E W / H of the 60 x 120 mm, 55 GPa specimen
H = 1e-5


def couple(frame: sf.Frame, steps: int, stiffness: float = K, h: float = H):
    """Run the frame on a spring; yields (t, force, displacement) after each step."""
    frame.start(0.0)
    u = force = 0.0
    for k in range(steps):
        v = frame.platen_velocity
        frame.step(k * h, h, force, u)
        u += v * h
        force = stiffness * u
        yield (k + 1) * h, force, u


def test_stroke_control_ramp_matches_the_steady_state_solution():
    """Stroke control at rate r: after the start-up the platen travel is the particular
    solution of m u'' = k_f (x - u) + c (x' - u') - K u with x = r (t - tau):
    u = A (t - tau) + B, A = k_f r / (k_f + K), B = c (r - A) / (k_f + K)."""
    p = sf.FrameParameters(control_mode=sf.STROKE, displacement_rate=0.1)
    f = sf.Frame(p)
    *_, (t, force, u) = couple(f, 600)  # 6 ms: 20 periods of the frame's mode
    kf, r = p.frame_stiffness, p.displacement_rate
    c = 2 * p.frame_damping_ratio * math.sqrt(kf * p.platen_mass)
    tau = 1 / (2 * math.pi * p.actuator_bandwidth)
    a = kf * r / (kf + K)
    b = c * (r - a) / (kf + K)
    # the spring sees the platen one step late (the coupling) and moves at the
    # step-held velocity: half a step of lag, A h / 2
    expected = a * (t - tau) + b - a * H / 2
    assert u == pytest.approx(expected, rel=2e-3)
    assert f.stroke == pytest.approx(r * (t - tau), rel=1e-3)
    # the frame carries the specimen's force, in its spring and its damper (which
    # the steady ramp stretches at r - A): F = k_f d + c (r - A)
    assert f.frame_force == pytest.approx(force, rel=5e-3)
    d = (force - c * (r - a)) / kf
    assert f.frame_energy == pytest.approx(0.5 * kf * d * d, rel=1e-2)


def test_load_control_tracks_its_ramp():
    p = sf.FrameParameters(control_mode=sf.LOAD, feedforward_stiffness=K * 1.5e11 / (K + 1.5e11))
    f = sf.Frame(p)
    errs = []
    for t, force, _ in couple(f, 300):
        if t >= 5e-4:
            assert f.target_force == pytest.approx(p.load_rate * t, rel=1e-12)
            errs.append(abs(force - f.target_force) / f.target_force)
    # the spring's force against the target at the same time, after 0.5 ms
    assert max(errs) < 5e-3
    assert f.phase == sf.PHASE_LOAD and f.switch_time == -1.0


def test_the_switch_happens_once_at_its_fraction_and_displacement_follows():
    p = sf.FrameParameters(control_mode=sf.LOAD_THEN_DISPLACEMENT, expected_peak_force=1e7,
                           switch_fraction=0.5, displacement_rate=0.05)
    f = sf.Frame(p)
    phases, prev_force, switch_force = [], 0.0, None
    for t, force, u in couple(f, 600):
        if f.phase == sf.PHASE_DISPLACEMENT and switch_force is None:
            switch_force = f.measured_force
            assert prev_force < 5e6 <= switch_force  # the first sample past 50 % of 1e7
            assert f.switch_time == pytest.approx(t - H, abs=1e-12)
            assert f.switch_displacement == f.measured_displacement
        prev_force = f.measured_force
        phases.append(f.phase)
        last = (t, u)
    changes = sum(1 for a, b in zip(phases, phases[1:]) if a != b)
    assert changes == 1
    t, u = last
    # PI with the rate as feedforward: the platen on its ramp within 0.5 um at the end
    assert u == pytest.approx(f.switch_displacement + 0.05 * (t - f.switch_time), abs=5e-7)
    assert f.target_displacement == pytest.approx(
        f.switch_displacement + 0.05 * (t - f.switch_time), rel=1e-12)


def test_the_specimens_platen_stays_on_the_frames():
    f = sf.Frame(sf.FrameParameters(control_mode=sf.STROKE, frame_stiffness=1.5e10))
    gaps = [abs(u - f.platen_position) for _, _, u in couple(f, 400)]
    # the specimen's platen moves at the frame's velocity held over a step: it may lag
    # the frame's by a h^2 / 2 (30 nm in the start-up's accelerations, against 35 um
    # of travel) and never drifts further
    assert max(gaps) < 1e-7
    assert max(gaps[-100:]) < 1e-9


def test_load_control_runs_away_when_the_specimen_cannot_carry_more():
    """A specimen whose force stops growing (an ideal plastic spring): the load loop's
    integral drives the actuator to max_velocity, the sudden failure of load control."""
    p = sf.FrameParameters(control_mode=sf.LOAD, max_velocity=0.5)
    f = sf.Frame(p)
    f.start(0.0)
    u = force = 0.0
    for k in range(600):
        v = f.platen_velocity
        f.step(k * H, H, force, u)
        u += v * H
        force = min(K * u, 3e6)
    assert f.velocity_command == pytest.approx(0.5)
    assert f.platen_velocity > 0.4


def _cell_pressure(t: float, p: sf.FrameParameters, tau: float) -> float:
    """The first-order lag's exact response to the pump's ramp, capped at p_c at T =
    p_c / rate: p = r (t - tau (1 - exp(-t / tau))) before T, then p_c - (p_c - p(T))
    exp(-(t - T) / tau)."""
    r, pc = p.confining_rate, p.confining_pressure_target
    big_t = pc / r
    if t <= big_t:
        return r * (t - tau * (1.0 - math.exp(-t / tau)))
    return pc - (pc - _cell_pressure(big_t, p, tau)) * math.exp(-(t - big_t) / tau)


def test_the_cell_runs_its_hydrostatic_stage_then_the_load_ramp_from_its_end():
    """A cell at 10 MPa (10 MPa/ms, 5 kHz pump) and load control at 3e9 N/(m s) on the
    spring: the cell pressure follows the lag's exact response within 1e-4 of p_c; the
    stage ends at the first communication point where p >= 0.999 p_c (by hand: 1 ms of
    ramp, then tau ln(1000 (p_c - p(T)) / p_c)); the axial stress holds on the cell
    pressure within 5 % of p_c after 0.1 ms; then the load target starts from W p_c at
    the stage's end and is tracked within 0.5 % after 0.5 ms."""
    p = sf.FrameParameters(control_mode=sf.LOAD, confining_pressure_target=10e6,
                           feedforward_stiffness=K * 1.5e11 / (K + 1.5e11))
    f = sf.Frame(p)
    tau = 1.0 / (2 * math.pi * p.pressure_bandwidth)
    gap_at_ramp_end = p.confining_pressure_target - _cell_pressure(1e-3, p, tau)
    t_end = 1e-3 + tau * math.log(1000 * gap_at_ramp_end / p.confining_pressure_target)
    hold, track, phases = [], [], []
    for t, force, _ in couple(f, 400):
        phases.append(f.phase)
        assert f.confining_pressure == pytest.approx(_cell_pressure(t, p, tau), abs=1e3)
        if f.phase == sf.PHASE_HYDROSTATIC:
            assert f.deviatoric_start_time == -1.0
            if t > 1e-4:
                hold.append(abs(force / p.specimen_width - f.confining_pressure))
        else:
            t_d = f.deviatoric_start_time
            assert f.target_force == pytest.approx(
                p.specimen_width * 10e6 + p.load_rate * (t - t_d), rel=1e-12)
            if t >= t_d + 5e-4:
                track.append(abs(force - f.target_force) / f.target_force)
    assert phases[0] == sf.PHASE_HYDROSTATIC and phases[-1] == sf.PHASE_LOAD
    assert sum(1 for a, b in zip(phases, phases[1:]) if a != b) == 1
    assert t_end <= f.deviatoric_start_time < t_end + H + 1e-12
    assert max(hold) < 0.05 * p.confining_pressure_target
    assert len(track) > 100 and max(track) < 5e-3


def test_a_cell_under_mode_2_switches_on_the_deviatoric_force():
    """Mode 2 with a 20 MPa cell: the switch comes at the first sample where the force
    less W p_c reaches switch_fraction * expected_peak_force, and the displacement
    target then starts from the switch."""
    p = sf.FrameParameters(control_mode=sf.LOAD_THEN_DISPLACEMENT, confining_pressure_target=20e6,
                           expected_peak_force=6e6, switch_fraction=0.5)
    f = sf.Frame(p)
    offset = p.specimen_width * 20e6
    prev = None
    for t, force, u in couple(f, 600):
        if f.phase == sf.PHASE_DISPLACEMENT:
            assert prev is not None and prev < 3e6 <= f.measured_force - offset
            break
        prev = f.measured_force - offset
    else:
        pytest.fail("no switch in 6 ms")
    assert f.switch_time > f.deviatoric_start_time > 0


def test_without_a_cell_the_pressure_stays_zero():
    f = sf.Frame(sf.FrameParameters())
    for _ in couple(f, 20):
        assert f.confining_pressure == 0.0 and f.phase == sf.PHASE_LOAD
    assert f.deviatoric_start_time == 0.0


@pytest.mark.parametrize("change, name", [
    ({"confining_pressure_target": -1e6}, "confining_pressure_target"),
    ({"confining_pressure_target": float("nan")}, "confining_pressure_target"),
    ({"confining_pressure_target": 1e6, "confining_rate": 0.0}, "confining_rate"),
    ({"confining_pressure_target": 1e6, "pressure_bandwidth": -5.0}, "pressure_bandwidth"),
    ({"confining_pressure_target": 1e6, "specimen_width": 0.0}, "specimen_width"),
    ({"frame_stiffness": -1.0}, "frame_stiffness"),
    ({"frame_stiffness": 0.0}, "frame_stiffness"),
    ({"platen_mass": float("nan")}, "platen_mass"),
    ({"control_mode": 7}, "control_mode"),
    ({"control_mode": 1.0}, "control_mode"),
    ({"switch_fraction": 1.5}, "switch_fraction"),
    ({"load_kp": -1e-7}, "load_kp"),
    ({"actuator_bandwidth": float("inf")}, "actuator_bandwidth"),
    ({"control_mode": 0, "displacement_rate": 0.0}, "displacement_rate"),
    ({"control_mode": 1, "load_rate": -3e9}, "load_rate"),
])
def test_bad_parameters_are_refused_with_their_names(change, name):
    p = sf.FrameParameters(**change)
    assert any(m.startswith(name) for m in p.problems())
    with pytest.raises(sf.FrameError, match=name):
        sf.Frame(p)


def test_a_mode_only_checks_what_it_uses():
    # load control does not use displacement_rate; stroke control does not use load_rate
    assert sf.FrameParameters(control_mode=1, displacement_rate=0.0).problems() == []
    assert sf.FrameParameters(control_mode=0, load_rate=0.0).problems() == []
    assert sf.FrameParameters().problems() == []


@pytest.mark.parametrize("args, what", [
    ((0.0, H, float("nan"), 0.0), "axial_force"),
    ((0.0, H, 0.0, float("inf")), "platen_displacement"),
    ((0.0, -H, 0.0, 0.0), "step size"),
    ((0.0, 0.0, 0.0, 0.0), "step size"),
    ((1.0, H, 0.0, 0.0), "communication point"),
    ((0.0, 1e3, 0.0, 0.0), "substeps"),
])
def test_bad_inputs_and_calls_are_refused_with_names(args, what):
    f = sf.Frame(sf.FrameParameters())
    f.start(0.0)
    with pytest.raises(sf.FrameError, match=what):
        f.step(*args)
    # nothing moved
    assert f.t == 0.0 and f.stroke == 0.0 and f.platen_velocity == 0.0


def test_step_before_start_is_refused():
    with pytest.raises(sf.FrameError, match="before start"):
        sf.Frame(sf.FrameParameters()).step(0.0, H, 0.0, 0.0)
