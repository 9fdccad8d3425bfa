"""Parameter records of the PPR arm, its motors, the joint limits and the controllers.

Every default names its source (the paper, NOTES.md, the maxon catalogue) or says
"estimate". SI units throughout.
"""

from typing import Annotated, Literal

from pydantic import Discriminator, Tag, field_validator, model_validator

from mtbsim.control.cascade import GAIN_NAMES, PAPER_GAINS_I, PAPER_GAINS_II
from mtbsim.model.field_params import Magnet
from mtbsim.model.guidance_params import PathReference, TargetReference
from mtbsim.model.records import Quantity, Record

GAIN_SETS = {"paper-i": PAPER_GAINS_I, "paper-ii": PAPER_GAINS_II}
"""The two printed gain sets of the paper (Section III)."""


class Motor(Record):
    """A geared DC motor (default: maxon EC 45 flat, 50 W, 48 V winding; NOTES)."""

    resistance: Quantity("resistance", gt=0) = 3.61
    """Terminal resistance, Ohm (maxon catalogue)."""
    inductance: Quantity("inductance", gt=0) = 1.73e-3
    """Terminal inductance, H (maxon catalogue)."""
    torque_constant: Quantity("torque_constant", gt=0) = 78.6e-3
    """Torque constant K_t, N m/A (maxon catalogue)."""
    speed_constant: Quantity("frequency", gt=0) = 121.0 / 60.0
    """Speed constant k_n, rev/s per volt (maxon catalogue: 121 rpm/V); the back-EMF
    constant is K_b = 1 / (2 pi k_n) V s/rad."""
    rotor_inertia: Quantity("moment_of_inertia", gt=0) = 135e-7
    """Rotor inertia, kg m^2 (maxon catalogue: 135 g cm^2)."""
    gear_ratio: float = 66.0
    """Gear reduction r (paper: 1:66)."""

    @property
    def back_emf_constant(self) -> float:
        """K_b, V s/rad."""
        return 1.0 / (2.0 * 3.141592653589793 * self.speed_constant)


class Limits(Record):
    """Joint limits set by the swimmer, eqs. (10)-(12), as penalty spring-dampers."""

    enabled: bool = True
    youngs_modulus: Quantity("pressure", gt=0) = 68.9e9
    """E of the aluminium links and gears, Pa (NOTES)."""
    poisson_ratio: float = 0.33
    """nu of aluminium (NOTES)."""
    damping_ratio: float = 2.0
    """xi of the overdamped contact (paper: xi = 2)."""
    lead_distance: Quantity("length", ge=0) = 0.0
    """Allowed lead of the prismatic joints past the swimmer's coordinate, m
    (0: the literal reading of eqs. 10-11)."""
    damping: Literal["growing", "always"] = "always"
    """When the limit damper acts: "growing", only while the penetration grows (the
    paper's condition, as in eq. 7), or "always" while the limit is active. The limit
    mode is held over each control step, far longer than 1/omega_n; with "growing" a
    joint that enters the limit during a step can be launched back by the spring's
    unreleased energy, so "always" (an inelastic stop) is the default (docs/model.md)."""
    side: Literal["joint", "swimmer"] = "joint"
    """Side of the limit: "joint" takes sgn(q) as printed in eqs. (10)-(12),
    "swimmer" takes sgn(q_sw) (no force jump when q crosses zero)."""
    lead_angle: Quantity("angle", ge=0) = 0.0873
    """Allowed lead Delta of the magnet's yaw past the swimmer's heading, rad.
    0 is the literal reading of eq. (12), which deadlocks the heading loop (NOTES,
    docs/model.md); the default 5 deg is an estimate (see docs/model.md)."""

    @model_validator(mode="after")
    def _check(self):
        if not 0.0 <= self.poisson_ratio < 0.5:
            raise ValueError("poisson_ratio must be in [0, 0.5)")
        if self.damping_ratio <= 0.0:
            raise ValueError("damping_ratio must be positive")
        return self


class Arm(Record):
    """The PPR arm of Table I carrying the magnet."""

    link_mass_1: Quantity("mass", gt=0) = 2.025
    """Mass of link 1, kg: aluminium 5 x 5 x 30 cm, 2.70 g/cm^3 (paper, NOTES)."""
    link_mass_2: Quantity("mass", gt=0) = 2.025
    """Mass of link 2, kg (as link 1)."""
    magnet_height: Quantity("length", gt=0) = 0.02
    """Height of the magnet centre above the swimmer's plane, m (paper: 2 cm; the
    DH offset d of link 3 in Table I)."""
    kappa: Quantity("length", gt=0) = 0.02
    """Linear-to-angular conversion of the prismatic drives d = kappa theta, m
    (paper: 2 cm)."""
    rotor_inertia: bool = False
    """Include the motors' rotor inertia (reflected through the gears) in D; the
    paper leaves it out (False reproduces the paper)."""
    motor: Motor = Motor()
    limits: Limits = Limits()
    magnet: Magnet = Magnet()
    """The magnet, link 3 (its moment of inertia about the vertical is I_3z)."""


class Gains(Record):
    """The eleven coefficients of the controllers, eqs. (13)-(16) (NOTES order).

    In a scenario file: a table of the eleven names, a list of eleven numbers in this
    order, or the name of a printed set ("paper-i", "paper-ii").
    """

    K_p31: float
    K_p32: float
    K_ia32: float
    K_p33: float
    K_ia33: float
    K_px: float
    K_iax: float
    K_py: float
    K_iay: float
    K_dx: float
    K_dy: float

    @model_validator(mode="before")
    @classmethod
    def _from_list_or_name(cls, value):
        names = list(cls.model_fields)
        if isinstance(value, str):
            if value not in GAIN_SETS:
                raise ValueError(f"unknown gain set {value!r} (known: {', '.join(GAIN_SETS)})")
            value = GAIN_SETS[value]
        if isinstance(value, list | tuple):
            if len(value) != len(names):
                raise ValueError(f"expected {len(names)} coefficients "
                                 f"({', '.join(GAIN_NAMES)}), got {len(value)}")
            value = dict(zip(names, value, strict=True))
        return value

    @model_validator(mode="after")
    def _check(self):
        for name, value in self:
            if not value >= 0.0 or value == float("inf"):
                raise ValueError(f"{name} must be a finite number >= 0")
        return self

    def as_tuple(self) -> tuple[float, ...]:
        """The coefficients in the order of ``mtbsim.control.cascade.GAIN_NAMES``."""
        return tuple(getattr(self, n) for n in type(self).model_fields)


class Reference(Record):
    """Heading reference theta_ref(t) of the yaw cascade."""

    kind: Literal["sine", "step", "ramp", "table"] = "sine"
    amplitude: Quantity("angle") = 0.08726646259971647
    """sine: amplitude, rad (paper: pi/36)."""
    frequency: Quantity("frequency", ge=0) = 0.25
    """sine: frequency, Hz (paper: sin(0.5 pi t), i.e. 0.25 Hz)."""
    phase: Quantity("angle") = 0.0
    """sine: phase, rad."""
    offset: Quantity("angle") = 0.0
    """sine: offset, rad."""
    time: Quantity("time", ge=0) = 0.0
    """step: switching time, s; ramp: start time, s."""
    value: Quantity("angle") = 0.0
    """step: angle after the step, rad."""
    rate: Quantity("angular_rate") = 0.0
    """ramp: rate, rad/s."""
    final: Quantity("angle") | None = None
    """ramp: angle at which the ramp holds, rad (none: unbounded)."""
    times: tuple[Quantity("time", ge=0), ...] = ()
    """table: strictly increasing times, s."""
    angles: tuple[Quantity("angle"), ...] = ()
    """table: angles at ``times``, rad."""

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "table":
            if len(self.times) < 1 or len(self.times) != len(self.angles):
                raise ValueError("times and angles must have the same, non-zero length")
            if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
                raise ValueError("times must be strictly increasing")
        return self


# --- rig reference kinds (path, target; docs/rig.md) -------------------------------
def _reference_tag(value) -> str:
    kind = value.get("kind", "sine") if isinstance(value, dict) else value.kind
    return kind if kind in ("path", "target") else "time"


AnyReference = Annotated[
    Annotated[Reference, Tag("time")] | Annotated[PathReference, Tag("path")]
    | Annotated[TargetReference, Tag("target")],
    Discriminator(_reference_tag),
]
"""A heading reference: a function of time (``Reference``) or guidance on a path or
a target (``mtbsim.model.guidance_params``)."""
# ------------------------------------------------------------------------------------


class Control(Record):
    """Controllers and PWM drive, eqs. (13)-(17)."""

    gains: Gains
    reference: AnyReference = Reference()
    pwm_frequency: Quantity("frequency", gt=0) = 5000.0
    """Carrier frequency f_PWM, Hz (paper: 5 kHz)."""
    supply_voltage: Quantity("voltage", gt=0) = 48.0
    """Amplified PWM voltage, V (paper: +-48 V)."""
    tau_max: float = 100.0
    """Control output at which the duty saturates (paper: 100)."""
    pwm_mode: Literal["continuous", "latched"] = "continuous"
    """continuous: the paper's comparison of eq. (17); latched: the duty is read once
    per carrier period, like a real drive."""
    derivative_filter: Quantity("time", ge=0) = 0.0
    """Time constant of a first-order filter on the x/y derivative terms, s
    (0: the literal, unfiltered derivative)."""
    sample_time: Quantity("time", gt=0) = 5e-5
    """Step of the controllers and of the exact motor propagation, s (the swimmer
    step ``simulation.dt`` must be a whole multiple of it). Default: a quarter of
    the PWM period."""

    @field_validator("tau_max")
    @classmethod
    def _positive(cls, value):
        if not value > 0.0:
            raise ValueError("must be positive")
        return value
