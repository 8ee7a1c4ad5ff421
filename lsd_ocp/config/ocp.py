"""Schema of the ``transient:`` section of a track file (the minimum-time OCP of Chapter 7).

The driver and actuator limits of thesis Table 7.1 (load lag, power, rate and steering limits,
torque split) are **not** repeated here: they belong to the car and come from its ``limits``
section (:class:`lsd_ocp.config.vehicle.Limits`).  This section only holds the transcription
(mesh, collocation), the differential mode, the boundary conditions, the smoothing and
homotopy settings and the IPOPT options.  Every value is SI.
"""

from __future__ import annotations

import itertools
from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, field_validator

from lsd_ocp.config._base import Bounded, BoundedInt, StrictModel

#: Mesh steps [m] of ``mesh_sequence: auto`` for open tracks (False) and closed circuits (True):
#: the coarsest is solved cold from the guess, each finer one warm-started from the previous
#: (docs/ocp.md: 90-degree bend at 0.5 m and Brands Hatch at 3 m).
AUTO_MESH_LEVELS = {False: (8.0, 4.0, 2.0), True: (24.0, 12.0, 6.0)}


#: ``mesh_sequence``: a list of mesh steps [m] or ``"auto"``, chosen by the value's type so that
#: a bad list element gives one error (not one per union member).  The tags contain "[", which
#: the loader drops from error locations (a union member's name).
MeshSequence = Annotated[
    Annotated[list[Bounded(0.01, 1000.0, "m")], Tag("list[float]")]
    | Annotated[Literal["auto"], Tag("literal['auto']")],
    Discriminator(lambda v: "literal['auto']" if isinstance(v, str) else "list[float]"),
]


class IpoptSettings(StrictModel):
    """IPOPT options used by the transient solve (exact Hessian always)."""

    max_iter: BoundedInt(1, 1_000_000) = Field(3000, description="iteration limit")
    tol: Bounded(1e-14, 1.0, "1") = Field(
        1e-6, description="IPOPT convergence tolerance (scaled NLP error)"
    )
    acceptable_tol: Bounded(1e-14, 1.0e3, "1") = Field(
        1e-4, description="IPOPT 'acceptable' tolerance"
    )
    acceptable_obj_change_tol: Bounded(1e-14, 1.0e20, "1") = Field(
        1e-6,
        description="IPOPT stops at an 'acceptable' point only once the relative objective "
        "change per iteration is below this (IPOPT's default 1e20 let a warm-started 0.5 m "
        "bend stop 2 % above its optimum)",
    )
    warm_start_mu_init: Bounded(1e-14, 1.0e3, "1") = Field(
        1e-8,
        description="initial barrier parameter of a primal-dual warm start (the finer mesh of "
        "a mesh sequence, the optimal or passive LSD after the locked axle, homotopy steps; "
        "ocp/warm.py)",
    )
    mu_strategy: Literal["adaptive", "monotone"] = Field(
        "monotone",
        description="barrier update (monotone took half the iterations of adaptive on the bend "
        "here, docs/ocp.md)",
    )
    linear_solver: Literal["mumps", "ma27", "ma57", "ma86", "ma97", "spral"] = Field(
        "mumps",
        description="sparse linear solver: MUMPS (default) and SPRAL ship with CasADi; the "
        "HSL solvers ma27/ma57/ma86/ma97 need the licensed HSL library (see hsllib)",
    )
    hsllib: str | None = Field(
        None,
        description="absolute path of the HSL library (libhsl.so / libcoinhsl.so) that IPOPT "
        "loads for the ma* linear solvers; default: IPOPT's search of the library path",
    )
    print_level: BoundedInt(0, 12) = Field(0, description="IPOPT print level")
    print_timing_statistics: bool = Field(False, description="IPOPT timing table at the end")


class TransientSettings(StrictModel):
    """The transient minimum-time problem (direct collocation in the distance domain)."""

    step: Bounded(0.01, 100.0, "m") | None = Field(
        None,
        description="fixed uniform mesh step along the centreline [m] (with the coarser "
        "mesh_sequence levels first); default 0.5 m on open tracks (manoeuvres) and 3 m on "
        "closed circuits; not used when 'accuracy' is set",
    )
    accuracy: Bounded(1e-8, 0.1, "1") | None = Field(
        None,
        description="relative tolerance on the lap time that chooses the mesh instead of "
        "'step' (error-controlled mesh, e.g. 1e-4): the coarsest mesh level is solved, the "
        "lap-time error of each interval estimated, intervals split where it is large and "
        "merged where it is far below, and the problem re-solved warm until the estimated "
        "lap-time error is below accuracy x lap time (ocp/mesh.py, docs/ocp.md); null "
        "(default): the fixed mesh of 'step'",
    )
    mesh_stages: BoundedInt(1, 20) = Field(
        8,
        description="accuracy-driven mesh: at most this many refined meshes after the first; "
        "a lap whose estimated error is still above the tolerance then is flagged "
        "(accuracy_met false) and the CLI exits 1 (the check on the halved mesh counts as one)",
    )
    degree: BoundedInt(1, 9) = Field(3, description="collocation polynomial degree")
    scheme: Literal["radau", "legendre"] = Field(
        "radau", description="collocation points (Radau IIA is L-stable: stiff wheel dynamics)"
    )
    diff: Literal["car", "open", "locked", "optimal", "passive"] = Field(
        "car",
        description="differential mode: 'car' takes the car's differential (open -> open, "
        "locked -> exact locked axle, anything else -> passive model with its lag); "
        "'optimal' makes the bias magnitude a control (Eq 7.13-7.14)",
    )
    max_bias: Bounded(1.0, 1.0e6, "Nm") = Field(
        4000.0,
        description="optimal mode: upper bound of |T_bias| = |T_left - T_right| [Nm] "
        "(lsd-ocp default, above any bias the driven tyres can react)",
    )
    max_wheel_torque: Bounded(1.0, 1.0e6, "Nm") = Field(
        15000.0,
        description="|gamma_t| bound [Nm] (lsd-ocp default; only keeps iterates finite, the "
        "tyres and the power limit are the real limits)",
    )
    min_speed: Bounded(0.1, 100.0, "m/s") = Field(
        5.0, description="lower bound of U [m/s] (the model assumes forward driving)"
    )
    initial: Literal["free", "given"] = Field(
        "free",
        description="open tracks: 'free' leaves the initial state free (Eq 7.31) except that "
        "the loads start at their quasi-static values; 'given' also fixes U = initial_speed, "
        "V = r = psi = 0 and n = initial_offset",
    )
    initial_speed: Bounded(0.1, 150.0, "m/s") | None = Field(
        None, description="'given' start: U(0) [m/s]; default: the initial guess's start speed"
    )
    initial_offset: Bounded(-100.0, 100.0, "m") = Field(
        0.0, description="'given' start: n(0) [m], + right"
    )
    guess: Literal["qss", "qss_line", "simple"] = Field(
        "qss",
        description="initial guess: the QSS lap over the car's GG-V map on the centreline "
        "('qss') or on a minimum-curvature line ('qss_line'), or a point-mass speed profile on "
        "the centreline ('simple')",
    )
    warm_start: Literal["locked", "none"] = Field(
        "locked",
        description="optimal mode: solve the exactly locked axle first and start from it (with "
        "the wheel-speed split that reproduces its bias), so the optimal LSD starts no slower "
        "than locked; 'none' starts from the guess",
    )
    clutch_law: Literal["stick_slip", "tanh"] = Field(
        "stick_slip",
        description="optimal and passive modes: 'stick_slip' applies the bias that keeps the "
        "driven wheels together, clipped at the clutch capacity (stiffness J_w / 10 ms; "
        "ocp/problem.py stick_slip_bias); 'tanh' the regularised Coulomb law -T_cap "
        "tanh(dw / eps_dw), whose stiffness made IPOPT take 5-10x more iterations (docs/ocp.md)",
    )
    eps_dw: Bounded(1e-6, 100.0, "rad/s") = Field(
        0.05,
        description="clutch_law 'tanh', optimal mode: width of the sign law T_bias = -T_mag "
        "tanh(dw / eps_dw) "
        "[rad/s] (Eq 7.14; as lsd_ocp/smooth.py EPS_DW)",
    )
    homotopy_eps_dw: list[Bounded(1e-6, 100.0, "rad/s")] = Field(
        default_factory=list,
        description="optimal mode: wider eps_dw values [rad/s] solved first, each warm-starting "
        "the next (empty: solve at eps_dw directly)",
    )
    homotopy_friction: list[Bounded(0.05, 2.0, "1")] = Field(
        default_factory=list,
        description="road friction scales solved before the target one, each warm-starting the "
        "next (empty: none)",
    )
    regularisation: Bounded(0.0, 1000.0, "1") = Field(
        1e-4,
        description="weight of the mean squared scaled control rates added to the normalised "
        "lap time (damps chattering of the rate controls; 0 disables)",
    )
    nominal_time: Bounded(1e-3, 1.0e5, "s") | None = Field(
        None, description="time that normalises the objective [s]; default: the guess's time"
    )
    mesh_sequence: MeshSequence = Field(
        "auto",
        description="coarser mesh steps [m] solved first, each solution and its multipliers "
        "interpolated onto the next mesh as a primal-dual warm start (ocp/warm.py); 'auto': "
        "the levels of AUTO_MESH_LEVELS (open tracks 8, 4 and 2 m, closed circuits 24, 12 and 6 m) "
        "that are at least twice the step; [] solves on 'step' directly",
    )
    derivatives: Literal["auto", "jit", "virtual", "expand"] = Field(
        "auto",
        description="how the NLP and its derivatives are evaluated: 'jit' compiles the point "
        "model and its derivatives with the system C compiler (fastest iterations, a few "
        "seconds of compiling per differential mode); 'virtual' evaluates the mapped point "
        "model in CasADi's virtual machine (no compiler needed, slower derivatives); 'expand' "
        "expands the whole NLP to one SX graph (fast, but build time and memory grow with the "
        "mesh); 'auto' is 'jit' when a C compiler is found, else 'virtual' (docs/ocp.md)",
    )
    threads: BoundedInt(1, 64) = Field(
        1,
        description="threads that evaluate the mapped point model (IPOPT and MUMPS stay "
        "serial); more than 1 helps only when cores are free",
    )
    ipopt: IpoptSettings = Field(default_factory=IpoptSettings)

    @field_validator("mesh_sequence")
    @classmethod
    def _coarse_first(cls, v: list[float] | str) -> list[float] | str:
        if isinstance(v, str):
            return v
        if len(v) > 5:
            raise ValueError(f"at most 5 mesh steps, got {len(v)}")
        if any(b >= a for a, b in itertools.pairwise(v)):
            raise ValueError(f"must be decreasing (coarsest first), got {v}")
        return v

    @field_validator("homotopy_eps_dw", "homotopy_friction")
    @classmethod
    def _short(cls, v: list[float]) -> list[float]:
        if len(v) > 10:
            raise ValueError(f"at most 10 homotopy steps, got {len(v)}")
        return v

    def coarse_steps(self, closed: bool) -> list[float]:
        """The mesh steps [m] solved before ``mesh_step(closed)``, coarsest first."""
        step = self.mesh_step(closed)
        if self.mesh_sequence == "auto":
            return [h for h in AUTO_MESH_LEVELS[bool(closed)] if h >= 2.0 * step]
        return [h for h in self.mesh_sequence if h > step]

    @property
    def adaptive(self) -> bool:
        """The mesh is chosen by ``accuracy`` (set)."""
        return self.accuracy is not None

    def mesh_step(self, closed: bool) -> float:
        """The mesh step [m]: ``step`` or the default for an open / closed track."""
        if self.step is not None:
            return float(self.step)
        return 3.0 if closed else 0.5
