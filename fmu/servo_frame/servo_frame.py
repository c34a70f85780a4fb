"""A servo-controlled loading frame as a co-simulation FMU (FMI 2.0, built with pythonfmu).

The frame is the machine around the specimen FMU (``FdemSpecimen.fmu``): its input is
the specimen's ``axial_force`` (and ``platen_displacement``, the LVDT), its output the
``platen_velocity`` the specimen's top platen moves at over the next communication step.
Everything is per unit thickness, as the 2-D specimen is: forces in N/m, stiffnesses in
N/m per m of thickness (N/m2), the moving mass in kg per m of thickness.

Built into ``target/fmu/ServoFrame.fmu`` by ``scripts/pack-fmu.sh``
(``pythonfmu build -f fmu/servo_frame/servo_frame.py``). Pure Python (the standard
library only), so that the FMU runs in any Python 3 that loads it: the masters here are
fmpy and libcosim (``libcosimpy``), both in-process. The module imports without
pythonfmu too (then only :class:`Frame` and :class:`FrameParameters`, the physics and the
controller, are defined): the tests check them on a linear spring.

The model, one degree of freedom plus the actuator::

    actuator:  tau dv_a/dt = v_c - v_a          (first-order lag, tau = 1 / (2 pi f_a))
               dx_a/dt     = v_a
    platen:    m dv_p/dt   = k_f (x_a - u_p) + c_f (v_a - v_p) - F
               du_p/dt     = v_p

``x_a`` is the actuator's stroke, ``u_p`` the platen's travel (both positive towards the
specimen, zero at the start, where the frame carries no load), ``k_f`` the frame's
stiffness (columns, load cell, piston: the spring between the actuator and the platen),
``c_f = 2 zeta sqrt(k_f m)`` its damping, ``m`` the moving mass (piston and platen) and
``F`` the specimen's force, held over the step. A soft frame (small ``k_f``) stores
``F^2 / (2 k_f)`` and gives it to the specimen when the specimen softens faster than the
frame unloads (the post-peak slope steeper than ``-k_f``): the classic violent failure of
brittle rock in a soft machine.

The controller is digital: it samples ``F`` and ``u_p`` at each communication point and
holds its velocity command ``v_c`` (clamped to +-``max_velocity``) over the step:

* ``control_mode = 0`` stroke control: ``v_c = displacement_rate`` (a conventional
  machine: the actuator moves at a constant rate, the frame's compliance in series);
* ``1`` load control: PI on the force, target ``F*(t) = load_rate (t - t0)``:
  ``v_c = v_ff + Kp e + I``, ``e = F* - F``, ``I += Ki h e`` (frozen while ``v_c`` is
  clamped and ``e`` pushes further out), feedforward ``v_ff = load_rate /
  feedforward_stiffness``;
* ``2`` load control, then platen-displacement control from the first communication
  point where ``F >= switch_fraction * expected_peak_force`` (once, never back): the
  post-peak branch is followed as rock laboratories do;
* ``3`` platen-displacement control from the start.

Platen-displacement control is closed on the measured ``platen_displacement``:
``u*(t) = u_s + displacement_rate (t - t_s)`` from the switch (``t_s``, ``u_s``) and
``v_c = displacement_rate + displacement_kp (u* - u_p)``.

The output for the next step is the platen velocity that brings the specimen's platen to
where the frame's platen will be if it keeps its velocity: ``v_out = v_p + (u_p,frame -
u_cmd) / h``, with ``u_cmd`` the travel the frame has commanded so far (the specimen's
platen moves exactly ``v_out h`` per step); so the two platens never drift apart by more
than ``O(a h^2)``.

The state is integrated over each communication step with the classical Runge-Kutta
method in ``n`` equal substeps, ``n = ceil(h omega / 0.25)``, ``omega`` the fastest rate
of the frame (``sqrt(k_f / m)``, ``1 / tau``, ``c_f / m``, and ``1 / tau_p`` with a cell).

**The triaxial cell** (``confining_pressure_target = p_c > 0``; 0, the default, is a
uniaxial frame and changes nothing above). The cell's pump follows the demand ``p_d(t) = min(p_c,
confining_rate (t - t0))`` with a first-order lag ``tau_p = 1 / (2 pi f_p)``::

    tau_p dp/dt = p_d - p

and the output ``confining_pressure`` (connect it to the specimen's input of that name)
is ``p`` at each communication point, held by the specimen over the step. A confined test
starts with the hydrostatic stage (``control_phase`` 3): whatever the mode, the load loop
holds the axial force on ``W p`` (``W = specimen_width``: the axial stress equals the
cell pressure), with the feedforward ``W dp/dt / feedforward_stiffness``. It ends at the
first communication point ``t_d`` where ``p >= (1 - 1e-3) p_c``; from then on the mode's
programme runs as above with its origin moved to ``t_d``, the measured travel ``u_d`` and
the force ``F_d = W p_c``: load target ``F_d + load_rate (t - t_d)``, mode 2's switch at
``F - F_d >= switch_fraction * expected_peak_force`` (so ``expected_peak_force`` is the
expected peak of the deviatoric force), displacement target ``u_d + displacement_rate
(t - t_d)``. The output ``deviatoric_start_time`` is ``t_d`` (``t0`` without a cell, -1
during the stage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

STROKE, LOAD, LOAD_THEN_DISPLACEMENT, DISPLACEMENT = 0, 1, 2, 3
CONTROL_MODES = {
    STROKE: "stroke control",
    LOAD: "load control",
    LOAD_THEN_DISPLACEMENT: "load then platen-displacement control",
    DISPLACEMENT: "platen-displacement control",
}
#: ``control_phase`` output: what the controller does over the current step.
PHASE_LOAD, PHASE_DISPLACEMENT, PHASE_STROKE, PHASE_HYDROSTATIC = 0, 1, 2, 3
#: the hydrostatic stage ends when the cell pressure is within this fraction of its target
HYDROSTATIC_END = 1e-3

#: largest ``h omega`` of one Runge-Kutta substep
SUBSTEP_H_OMEGA = 0.25
#: most substeps one communication step may take (a step that needs more is refused)
MAX_SUBSTEPS = 100_000


class FrameError(ValueError):
    """A bad parameter, input or call; the message names it."""


@dataclass
class FrameParameters:
    """The frame's parameters, with their start values (the FMU's): a machine for the
    shipped 60 x 120 mm UCS specimen (``cases/ucs.toml``), per metre of thickness.

    The defaults (reasoned in ``docs/servo-frame.md``): a stiff frame, 1.5e11 N/m2, 5.5
    times the specimen's ``E W / H`` of 2.75e10 N/m2; 300 kg/m of moving mass (18 kg
    over a 60 mm thick specimen) and a damping ratio of 0.7; 5 kHz actuator; load rate
    3e9 N/(m s) (50 GPa/s on the 60 mm width); the switch at 60 % of 1.2e7 N/m (200
    MPa); both loops' gains for a 500 Hz crossover. No cell (``confining_pressure_target`` 0);
    with one, a pump of 5 kHz ramping at 1e10 Pa/s (10 MPa in 1 ms: slow enough for the
    500 Hz load loop to hold the axial stress on the cell pressure within 5 %; at 5e10
    Pa/s, the rate at which the specimen's own hydrostatic stage closes at 0.1 m/s, the
    loop overshoots by 19 %) on the 60 mm width."""

    control_mode: int = LOAD_THEN_DISPLACEMENT
    displacement_rate: float = 0.1
    load_rate: float = 3.0e9
    expected_peak_force: float = 1.2e7
    switch_fraction: float = 0.6
    load_kp: float = 1.57e-7
    load_ki: float = 1.23e-4
    feedforward_stiffness: float = 2.3e10
    displacement_kp: float = 3.1e3
    displacement_ki: float = 2.5e6
    actuator_bandwidth: float = 5000.0
    max_velocity: float = 1.0
    frame_stiffness: float = 1.5e11
    platen_mass: float = 300.0
    frame_damping_ratio: float = 0.7
    confining_pressure_target: float = 0.0
    confining_rate: float = 1.0e10
    pressure_bandwidth: float = 5000.0
    specimen_width: float = 0.06

    def problems(self) -> list[str]:
        """Every bad value, each message naming its parameter (empty: all good)."""
        out: list[str] = []
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "control_mode":
                if isinstance(v, bool) or not isinstance(v, int) or v not in CONTROL_MODES:
                    modes = ", ".join(f"{k} {n}" for k, n in CONTROL_MODES.items())
                    out.append(f"control_mode = {v!r}: must be one of {modes}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                out.append(f"{f.name} = {v!r}: must be a finite number")
        if out:
            return out

        def positive(name: str, why: str = "") -> None:
            if not getattr(self, name) > 0:
                out.append(f"{name} = {getattr(self, name)!r}: must be > 0{why}")

        def non_negative(name: str) -> None:
            if not getattr(self, name) >= 0:
                out.append(f"{name} = {getattr(self, name)!r}: must be >= 0")

        mode = self.control_mode
        if mode in (STROKE, LOAD_THEN_DISPLACEMENT, DISPLACEMENT):
            positive("displacement_rate", f" in control_mode {mode} ({CONTROL_MODES[mode]})")
        if mode in (LOAD, LOAD_THEN_DISPLACEMENT):
            positive("load_rate", f" in control_mode {mode} ({CONTROL_MODES[mode]})")
        if mode == LOAD_THEN_DISPLACEMENT:
            positive("expected_peak_force", " in control_mode 2 (the switch is a fraction of it)")
            if not 0 < self.switch_fraction <= 1:
                out.append(f"switch_fraction = {self.switch_fraction!r}: must be in (0, 1]")
        for name in ("load_kp", "load_ki", "feedforward_stiffness", "displacement_kp",
                     "displacement_ki", "frame_damping_ratio"):
            non_negative(name)
        for name in ("actuator_bandwidth", "max_velocity", "frame_stiffness", "platen_mass"):
            positive(name)
        non_negative("confining_pressure_target")
        if self.confining_pressure_target > 0:
            for name in ("confining_rate", "pressure_bandwidth", "specimen_width"):
                positive(name, " with a cell (confining_pressure_target > 0)")
        return out


class Frame:
    """The frame's physics and controller, free of FMI: :meth:`start`, then one
    :meth:`step` per communication step. The attributes after a call are the outputs at
    the time reached."""

    def __init__(self, p: FrameParameters):
        bad = p.problems()
        if bad:
            raise FrameError("bad frame parameter: " + "; ".join(bad))
        self.p = p
        self.tau = 1.0 / (2.0 * math.pi * p.actuator_bandwidth)
        self.damping = 2.0 * p.frame_damping_ratio * math.sqrt(p.frame_stiffness * p.platen_mass)
        self.omega = max(math.sqrt(p.frame_stiffness / p.platen_mass), 1.0 / self.tau,
                         self.damping / p.platen_mass)
        self.cell = p.confining_pressure_target > 0
        self.tau_p = 1.0 / (2.0 * math.pi * p.pressure_bandwidth) if self.cell else 0.0
        if self.cell:
            self.omega = max(self.omega, 1.0 / self.tau_p)
        self.t0 = 0.0
        self.t = 0.0
        # state
        self.stroke = 0.0  # x_a [m]
        self.actuator_velocity = 0.0  # v_a [m/s]
        self.platen_position = 0.0  # u_p of the frame's platen [m]
        self.platen_speed = 0.0  # v_p [m/s]
        self.integral = 0.0  # I of the load or displacement loop [m/s]
        self.commanded_displacement = 0.0  # u_cmd: the sum of platen_velocity * h [m]
        # outputs
        self.platen_velocity = 0.0
        self.velocity_command = 0.0
        self.phase = PHASE_HYDROSTATIC if self.cell else self._programme_phase()
        # the origin of the mode's programme: the deviatoric stage's start (time, travel,
        # force), the frame's start without a cell
        self.t_d = 0.0
        self.u_d = 0.0
        self.force_offset = 0.0
        self.deviatoric_start_time = -1.0
        self.confining_pressure = 0.0  # p: the cell pressure [Pa]
        self.switch_time = -1.0
        self.switch_displacement = 0.0
        self.target_force = 0.0
        self.target_displacement = 0.0
        self.measured_force = 0.0
        self.measured_displacement = 0.0
        self.started = False

    def _programme_phase(self) -> int:
        mode = self.p.control_mode
        return PHASE_STROKE if mode == STROKE else (
            PHASE_DISPLACEMENT if mode == DISPLACEMENT else PHASE_LOAD)

    def pressure_demand(self, t: float) -> float:
        """The pump's demand at ``t`` [Pa] (0 without a cell)."""
        if not self.cell:
            return 0.0
        return min(self.p.confining_pressure_target, self.p.confining_rate * (t - self.t0))

    # -- outputs derived from the state ---------------------------------------------
    @property
    def frame_force(self) -> float:
        """Force in the frame's spring and damper [N/m] (on the platen)."""
        return (self.p.frame_stiffness * (self.stroke - self.platen_position)
                + self.damping * (self.actuator_velocity - self.platen_speed))

    @property
    def frame_energy(self) -> float:
        """Elastic energy stored in the frame's spring [J/m]."""
        d = self.stroke - self.platen_position
        return 0.5 * self.p.frame_stiffness * d * d

    @property
    def platen_kinetic_energy(self) -> float:
        """Kinetic energy of the moving mass [J/m]."""
        return 0.5 * self.p.platen_mass * self.platen_speed * self.platen_speed

    # -- the two calls ---------------------------------------------------------------
    def start(self, t0: float) -> None:
        """Set the time of the start; the outputs are those of an unloaded frame at rest
        (platen velocity 0 over the first step)."""
        if not math.isfinite(t0):
            raise FrameError(f"start time = {t0!r}: must be finite")
        self.t0 = self.t = float(t0)
        if not self.cell:
            self.t_d = self.deviatoric_start_time = self.t0
        self.started = True

    def step(self, t: float, h: float, force: float, displacement: float) -> None:
        """Advance from ``t`` to ``t + h`` with the specimen's ``force`` [N/m] and
        ``displacement`` [m] (its outputs at ``t``)."""
        if not self.started:
            raise FrameError("step before start")
        for name, v in (("communication point", t), ("step size", h),
                        ("input axial_force", force),
                        ("input platen_displacement", displacement)):
            if not math.isfinite(v):
                raise FrameError(f"{name} = {v!r}: must be finite")
        if not h > 0:
            raise FrameError(f"step size = {h!r}: must be > 0")
        if abs(t - self.t) > 1e-9 * max(1.0, abs(t)) + 1e-12:
            raise FrameError(f"communication point {t!r} s is not the frame's time "
                             f"{self.t!r} s (steps must follow each other)")
        n = max(1, math.ceil(h * self.omega / SUBSTEP_H_OMEGA))
        if n > MAX_SUBSTEPS:
            raise FrameError(f"step size = {h!r} s needs {n} substeps of the frame "
                             f"(omega = {self.omega:.4g} rad/s), more than {MAX_SUBSTEPS}")
        self.measured_force = force
        self.measured_displacement = displacement
        v_c = self._command(t, h, force, displacement)
        self.velocity_command = v_c
        self._integrate(h, n, v_c, force)
        if self.cell:
            self._integrate_pressure(t, h, n)
        self.commanded_displacement += self.platen_velocity * h
        self.t = t + h
        self._targets(self.t)
        # the platen velocity of the next step: the frame's, plus what brings the
        # specimen's platen back onto the frame's
        self.platen_velocity = (self.platen_speed
                                + (self.platen_position - self.commanded_displacement) / h)

    # -- internals ---------------------------------------------------------------------
    def _command(self, t: float, h: float, force: float, displacement: float) -> float:
        p = self.p
        if (self.phase == PHASE_HYDROSTATIC
                and self.confining_pressure >= (1.0 - HYDROSTATIC_END) * p.confining_pressure_target):
            # the cell is at its pressure: the deviatoric stage starts here
            self.phase = self._programme_phase()
            self.t_d = self.deviatoric_start_time = t
            self.u_d = displacement
            self.force_offset = p.specimen_width * p.confining_pressure_target
            self.integral = 0.0
        if self.phase == PHASE_HYDROSTATIC:
            w = p.specimen_width
            rate = (self.pressure_demand(t) - self.confining_pressure) / self.tau_p
            e = w * self.confining_pressure - force
            ff = w * rate / p.feedforward_stiffness if p.feedforward_stiffness > 0 else 0.0
            return self._pi(ff, p.load_kp, p.load_ki, e, h)
        if (p.control_mode == LOAD_THEN_DISPLACEMENT and self.phase == PHASE_LOAD
                and force - self.force_offset >= p.switch_fraction * p.expected_peak_force):
            self.phase = PHASE_DISPLACEMENT
            self.switch_time = t
            self.switch_displacement = displacement
            self.integral = 0.0
        if self.phase == PHASE_STROKE:
            return _clamp(p.displacement_rate, p.max_velocity)
        if self.phase == PHASE_DISPLACEMENT:
            e = self._displacement_target(t) - displacement
            return self._pi(p.displacement_rate, p.displacement_kp, p.displacement_ki, e, h)
        e = self.force_offset + p.load_rate * (t - self.t_d) - force
        ff = p.load_rate / p.feedforward_stiffness if p.feedforward_stiffness > 0 else 0.0
        return self._pi(ff, p.load_kp, p.load_ki, e, h)

    def _pi(self, ff: float, kp: float, ki: float, e: float, h: float) -> float:
        """Feedforward + PI on the error ``e``, clamped to +-max_velocity; the integral
        is frozen while the command is clamped and ``e`` pushes it further out."""
        limit = self.p.max_velocity
        raw = ff + kp * e + self.integral
        if not ((raw > limit and e > 0) or (raw < -limit and e < 0)):
            self.integral += ki * h * e
        return _clamp(raw, limit)

    def _displacement_target(self, t: float) -> float:
        if self.switch_time >= 0:
            return self.switch_displacement + self.p.displacement_rate * (t - self.switch_time)
        return self.u_d + self.p.displacement_rate * (t - self.t_d)

    def _targets(self, t: float) -> None:
        """The targets at ``t`` of the phase in force: what the specimen's outputs at
        ``t`` are compared with."""
        if self.phase == PHASE_HYDROSTATIC:
            self.target_force = self.p.specimen_width * self.confining_pressure
        elif self.phase == PHASE_LOAD:
            self.target_force = self.force_offset + self.p.load_rate * (t - self.t_d)
        else:
            self.target_displacement = self._displacement_target(t)

    def _rates(self, s: tuple[float, float, float, float], v_c: float, force: float):
        x, va, u, vp = s
        p = self.p
        acc = (p.frame_stiffness * (x - u) + self.damping * (va - vp) - force) / p.platen_mass
        return (va, (v_c - va) / self.tau, vp, acc)

    def _integrate(self, h: float, n: int, v_c: float, force: float) -> None:
        s = (self.stroke, self.actuator_velocity, self.platen_position, self.platen_speed)
        dt = h / n
        for _ in range(n):
            k1 = self._rates(s, v_c, force)
            k2 = self._rates(tuple(a + 0.5 * dt * b for a, b in zip(s, k1)), v_c, force)
            k3 = self._rates(tuple(a + 0.5 * dt * b for a, b in zip(s, k2)), v_c, force)
            k4 = self._rates(tuple(a + dt * b for a, b in zip(s, k3)), v_c, force)
            s = tuple(a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                      for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))
        self.stroke, self.actuator_velocity, self.platen_position, self.platen_speed = s


    def _integrate_pressure(self, t: float, h: float, n: int) -> None:
        """The cell pressure from ``t`` to ``t + h``: RK4 on ``tau_p dp/dt = p_d - p``
        in the mechanics' ``n`` substeps."""
        p, dt, tau = self.confining_pressure, h / n, self.tau_p
        for i in range(n):
            ts = t + i * dt

            def rate(tt: float, pp: float) -> float:
                return (self.pressure_demand(tt) - pp) / tau

            k1 = rate(ts, p)
            k2 = rate(ts + 0.5 * dt, p + 0.5 * dt * k1)
            k3 = rate(ts + 0.5 * dt, p + 0.5 * dt * k2)
            k4 = rate(ts + dt, p + dt * k3)
            p += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.confining_pressure = p


def _clamp(v: float, limit: float) -> float:
    return min(max(v, -limit), limit)


# -- the FMU ---------------------------------------------------------------------------
try:  # pythonfmu is there when the FMU is built and inside the FMU (its resources)
    from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
    from pythonfmu.enums import Fmi2Status
except ImportError:  # the model above is usable (and tested) without it
    Fmi2Slave = None

#: (name, description) of every parameter, in model-description order; the start
#: values are FrameParameters' defaults.
PARAMETERS = (
    ("control_mode", "0 stroke control (the actuator at displacement_rate), 1 load control "
                     "(PI on axial_force at load_rate), 2 load control then platen-displacement "
                     "control from switch_fraction * expected_peak_force, 3 platen-displacement "
                     "control"),
    ("displacement_rate", "[m/s] rate of the stroke (mode 0) or of the platen-displacement "
                          "target (modes 2, 3); > 0 in those modes"),
    ("load_rate", "[N/(m s)] rate of the force target F* = load_rate t (modes 1, 2); "
                  "per unit thickness, 3e9 = 50 GPa/s on a 60 mm wide specimen"),
    ("expected_peak_force", "[N/m] the specimen's expected peak force (mode 2's switch)"),
    ("switch_fraction", "[1] mode 2 switches once the force reaches this fraction of "
                        "expected_peak_force; in (0, 1]"),
    ("load_kp", "[(m/s)/(N/m)] proportional gain of the load loop"),
    ("load_ki", "[(m/s)/(N/m s)] integral gain of the load loop"),
    ("feedforward_stiffness", "[N/m2] the load loop's model of dF/dx (specimen and frame "
                              "in series): feedforward load_rate / it; 0 = no feedforward"),
    ("displacement_kp", "[1/s] proportional gain of the platen-displacement loop"),
    ("displacement_ki", "[1/s2] integral gain of the platen-displacement loop"),
    ("actuator_bandwidth", "[Hz] the actuator follows the velocity command with a "
                           "first-order lag of time constant 1 / (2 pi f)"),
    ("max_velocity", "[m/s] the actuator's velocity command is clamped to +- this"),
    ("frame_stiffness", "[N/m2] stiffness of the frame between the actuator and the "
                        "platen, per m of thickness"),
    ("platen_mass", "[kg/m] moving mass (piston and platen) per m of thickness"),
    ("frame_damping_ratio", "[1] damping of the frame's spring, a fraction of "
                            "2 sqrt(frame_stiffness platen_mass)"),
    ("confining_pressure_target", "[Pa] the triaxial cell's pressure target, >= 0; 0 = no cell "
                           "(a uniaxial frame); > 0: the hydrostatic stage first, then the "
                           "mode's programme from its end"),
    ("confining_rate", "[Pa/s] the cell pump's ramp rate to confining_pressure_target"),
    ("pressure_bandwidth", "[Hz] the cell pressure follows the pump's demand with a "
                           "first-order lag of time constant 1 / (2 pi f)"),
    ("specimen_width", "[m] the specimen's width: the hydrostatic stage holds the axial "
                       "force on width * cell pressure"),
)

if Fmi2Slave is not None:

    class ServoFrame(Fmi2Slave):
        """The loading frame: see the module's docstring (``servo_frame.py``)."""

        author = "fdem developers"
        description = ("Servo-controlled loading frame for FdemSpecimen: stroke, load or "
                       "platen-displacement control with a load-to-displacement switch, "
                       "actuator lag, frame stiffness and moving mass (per unit thickness)")
        modelName = "ServoFrame"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            defaults = FrameParameters()
            self._params = {f.name: getattr(defaults, f.name) for f in fields(defaults)}
            self._frame: Frame | None = None
            self.axial_force = 0.0
            self.platen_displacement = 0.0
            self.register_variable(Real(
                "axial_force", causality=Fmi2Causality.input,
                description="[N/m] the specimen's axial_force (compression positive)"))
            self.register_variable(Real(
                "platen_displacement", causality=Fmi2Causality.input,
                description="[m] the specimen's platen_displacement (the LVDT of the "
                            "platen-displacement loop)"))
            for name, desc in PARAMETERS:
                kind = Integer if name == "control_mode" else Real
                self.register_variable(kind(
                    name, causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed, description=desc,
                    getter=(lambda n=name: self._params[n]),
                    setter=(lambda v, n=name: self._set_parameter(n, v))))
            outputs = (
                ("platen_velocity", Real, "[m/s] the velocity of the specimen's platen over "
                                          "the next step: connect to its platen_velocity"),
                ("velocity_command", Real, "[m/s] the controller's actuator velocity "
                                           "command over the last step"),
                ("control_phase", Integer, "0 load control, 1 platen-displacement "
                                           "control, 2 stroke control, 3 the hydrostatic "
                                           "stage of a confined test"),
                ("confining_pressure", Real, "[Pa] the cell pressure over the next step: "
                                             "connect to the specimen's confining_pressure"),
                ("deviatoric_start_time", Real, "[s] when the deviatoric stage started "
                                                "(the start time without a cell); -1 "
                                                "during the hydrostatic stage"),
                ("switch_time", Real, "[s] when mode 2 switched to displacement "
                                      "control; -1 before"),
                ("target_force", Real, "[N/m] the load target at the frame's time (what "
                                       "the specimen's axial_force then is compared with)"),
                ("target_displacement", Real, "[m] the displacement target at the frame's "
                                              "time (modes 0, 2, 3)"),
                ("measured_force", Real, "[N/m] the axial_force the controller sampled at "
                                         "the start of the last step"),
                ("stroke", Real, "[m] the actuator's travel"),
                ("actuator_velocity", Real, "[m/s] the actuator's velocity"),
                ("frame_force", Real, "[N/m] the force of the frame's spring and damper"),
                ("frame_energy", Real, "[J/m] elastic energy stored in the frame"),
                ("platen_kinetic_energy", Real, "[J/m] kinetic energy of the moving mass"),
            )
            for name, kind, desc in outputs:
                # initial exact, with the start values of a frame at rest (0, and -1 for
                # switch_time): the model description then needs no InitialUnknowns,
                # which pythonfmu does not write
                self.register_variable(kind(
                    name, causality=Fmi2Causality.output, description=desc,
                    initial=Fmi2Initial.exact,
                    variability=(Fmi2Variability.discrete if kind is Integer
                                 else Fmi2Variability.continuous),
                    getter=(lambda n=name: self._output(n))))

        # -- variables -----------------------------------------------------------------
        def _set_parameter(self, name: str, value) -> None:
            if self._frame is not None:
                raise FrameError(f"parameter {name} is fixed: it cannot change after "
                                 f"initialization (set it before fmi2ExitInitializationMode)")
            self._params[name] = value

        def _output(self, name: str):
            f = self._frame
            if f is None:
                if name in ("switch_time", "deviatoric_start_time"):
                    return -1.0
                return 0 if name == "control_phase" else 0.0
            if name == "control_phase":
                return f.phase
            return float(getattr(f, name))

        # -- FMI calls -------------------------------------------------------------------
        def setup_experiment(self, start_time, stop_time, tolerance):
            self._start = float(start_time)

        def exit_initialization_mode(self):
            params = FrameParameters(**self._params)
            frame = Frame(params)  # raises FrameError naming every bad parameter
            frame.start(getattr(self, "_start", 0.0))
            self._frame = frame
            self.log(f"ServoFrame: {CONTROL_MODES[params.control_mode]}, frame stiffness "
                     f"{params.frame_stiffness:g} N/m2, moving mass {params.platen_mass:g} "
                     f"kg/m, actuator {params.actuator_bandwidth:g} Hz", Fmi2Status.ok)

        def do_step(self, current_time, step_size):
            if self._frame is None:
                raise FrameError("doStep before initialization")
            self._frame.step(current_time, step_size, self.axial_force,
                             self.platen_displacement)
            return True

