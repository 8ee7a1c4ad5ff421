"""Car and differential quantities as named parameters of the transient OCP (issue 17 item 1).

The Chapter 7 model (:func:`lsd_ocp.models.transient.build_transient_vehicle`) and, in the
passive mode, the differential (:func:`lsd_ocp.models.differential.build_differential`) take
the quantities of :data:`TABLE` as symbols; :func:`lsd_ocp.ocp.problem.build_ocp_model` appends
them to the model's :class:`~lsd_ocp.models.parameters.ParameterLayout` after ``friction`` and
``eps_dw``.  So one built model, NLP and IPOPT solver serve every car that differs only in
these values: the strategy (:mod:`lsd_ocp.ocp.strategy`) keys its model cache on the car
*without* them (:func:`structure_key`) and sets them from the car before each solve.

Names and units
---------------
Each parameter is named by the car file's key path and its NLP entry is the value in the unit
of that key (``vehicle.mass`` in kg, ``differential.ramp_angle_drive_deg`` in degrees): the
names that ``Car.with_values`` and the sweep files use, so a lap-time derivative with respect
to the entry (:mod:`lsd_ocp.ocp.sensitivity`) is in s per unit of the key.  ``CarParameter.to_si``
gives the SI quantity that enters the model.  ``scale`` is a typical magnitude (a power of two)
for when a parameter becomes a decision variable; the parameter vector itself is not scaled
(IPOPT does not iterate on it).

=========================================  =======  ======  ==================================
name (car key path)                        unit     scale   SI value in the model
=========================================  =======  ======  ==================================
``vehicle.mass``                           kg       1024    m (Eq 4.1-4.11)
``vehicle.cg_height``                      m        0.5     h_g (Eq 4.5-4.7)
``vehicle.yaw_inertia``                    kg m^2   2048    I_zz (Eq 4.3)
``vehicle.a``                              m        1       a; b = (a + b)_car - a: the CG
                                                            moves with the wheelbase kept
``vehicle.roll_distribution_front``        1        1       R_sf; R_sr = (R_sf + R_sr)_car - R_sf
``brakes.front_bias``                      1        1       B_f, k_brake = 1 - B_f (Sec 7.1.1);
                                                            1 - limits.brake_split_rear if set
``limits.drive_split_rear``                1        1       k_p on drive (Eq 7.2-7.3)
``limits.max_power``                       W        262144  P_max (Eq 7.12): the power scale
``differential.ramp_angle_drive_deg``      deg      64      theta_rd = deg pi / 180 (Eq 3.43)
``differential.ramp_angle_coast_deg``      deg      64      theta_rc
``differential.positive_preload``          Nm       128     T_pp (a torque, or Eq 3.49 from
                                                            clicks, resolved from the car)
``differential.negative_preload_drive``    Nm       128     T_np drive (Eq 3.51 from clicks)
``differential.negative_preload_coast``    Nm       128     T_np coast
``differential.friction_faces``            1        16      z_f as a real number (Eq 3.43)
``differential.clutch_inner_radius_mm``    mm       64      r_c1 = mm 1e-3
``differential.clutch_outer_radius_mm``    mm       64      r_c2 = mm 1e-3
``differential.shear_faces``               1        32      z_s of a viscous coupling (Eq 3.66)
``differential.base_viscosity_kSt``        kSt      256     nu_0 = kSt 1e-3 m^2/s (Eq 3.56)
=========================================  =======  ======  ==================================

The plate rows apply to a ``plate`` differential, the last two to a ``viscous`` one; a
``vcp`` names them ``differential.plate.<key>`` and ``differential.viscous.<key>``.  The
differential rows exist in the passive mode only (the other modes do not use the car's
differential).  The open mode has none of them (:data:`CONSTANT_MODES`): its car quantities
stay constants of the model, and a change of one builds a new open model.  The road friction
scale ``friction`` (λμ, Sec 7.3.1) was a parameter before and stays one, in every mode
(:data:`lsd_ocp.ocp.parameters.MODEL_PARAMETERS`).

A model built for one car is *bound* to it (its ``transient.car``, the layout's default values,
the torque split and ``max_power`` that the guess and the result read); :func:`bind` rebinds a
cached model to another car of the same :func:`structure_key`, so that the NLP graphs and IPOPT
solvers, which are cached per model object, are reused.

What still keys the model (a change rebuilds it): everything else in the car, and the
quantities these rows keep fixed: the wheelbase ``a + b``, the roll-stiffness sum, and the
*scale mass* of the load states' NLP scaling and bounds (:func:`scale_mass`: the mass rounded to
1200 kg times a power of two, so cars within a factor sqrt 2 of 1200 kg share it).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca

from lsd_ocp.models.parameters import ParameterLayout
from lsd_ocp.models.transient import TransientParams, transient_params
from lsd_ocp.ocp.parameters import MODEL_PARAMETERS

__all__ = [
    "CAR_PARAMETERS",
    "CONSTANT_MODES",
    "TABLE",
    "CarParameter",
    "bind",
    "car_parameters",
    "check_names",
    "model_fields",
    "model_layout",
    "model_rows",
    "model_symbols",
    "parameter_names",
    "parameter_values",
    "reference_mass",
    "scale_mass",
    "structure_key",
]


@dataclass(frozen=True)
class CarParameter:
    """One named car parameter of the transient OCP.

    Attributes
    ----------
    name : str
        The car key path, also the NLP parameter name (e.g. ``vehicle.mass``).
    unit : str
        Unit of the value (the key's unit: SI unless the key has a unit suffix).
    scale : float
        A typical magnitude (a power of two) of the value, for scaling it where it becomes a
        decision variable; the NLP entry is the value itself.
    model : str
        ``"vehicle"`` (a name of :data:`~lsd_ocp.models.transient.TRANSIENT_PARAMETERS`) or
        ``"diff"`` (of :data:`~lsd_ocp.models.differential.DIFF_PARAMETERS`).
    field : str
        The model quantity (SI) it sets.
    factor : float
        ``SI = value * factor`` (pi / 180 for degrees, 1e-3 for mm and kSt, else 1).
    description : str
        What it is, with the thesis equation.
    """

    name: str
    unit: str
    scale: float
    model: str
    field: str
    factor: float
    description: str

    def to_si(self, value: Any) -> Any:
        """The SI model quantity of ``value`` (number or symbol, in :attr:`unit`)."""
        return value if self.factor == 1.0 else value * self.factor


_DEG = math.pi / 180.0  # the factor of math.radians, so that the radians are the config's

_VEHICLE = (
    CarParameter("vehicle.mass", "kg", 1024.0, "vehicle", "m", 1.0,
                 "total mass m (Eq 4.1-4.11)"),
    CarParameter("vehicle.cg_height", "m", 0.5, "vehicle", "h_g", 1.0,
                 "CG height h_g (load transfer, Eq 4.5-4.7)"),
    CarParameter("vehicle.yaw_inertia", "kg m^2", 2048.0, "vehicle", "I_zz", 1.0,
                 "yaw inertia I_zz (Eq 4.3)"),
    CarParameter("vehicle.a", "m", 1.0, "vehicle", "a", 1.0,
                 "front axle to CG a, wheelbase a + b kept (weight distribution)"),
    CarParameter("vehicle.roll_distribution_front", "1", 1.0, "vehicle", "R_sf", 1.0,
                 "front roll-stiffness share R_sf, the sum R_sf + R_sr kept (Eq 4.6-4.7)"),
    CarParameter("brakes.front_bias", "1", 1.0, "vehicle", "B_f", 1.0,
                 "front brake balance B_f: k_p on braking = 1 - B_f (Sec 7.1.1)"),
    CarParameter("limits.drive_split_rear", "1", 1.0, "vehicle", "k_drive", 1.0,
                 "rear share of gamma_t on drive k_p (Eq 7.2-7.3)"),
    CarParameter("limits.max_power", "W", 262144.0, "vehicle", "P_max", 1.0,
                 "power limit P_max at the wheels (Eq 7.12), the engine power scale"),
)
_PLATE = (
    ("ramp_angle_drive_deg", "deg", 64.0, "ramp_angle_drive", _DEG,
     "drive ramp angle theta_rd (Eq 3.37, 3.43)"),
    ("ramp_angle_coast_deg", "deg", 64.0, "ramp_angle_coast", _DEG,
     "coast ramp angle theta_rc (Eq 3.37, 3.43)"),
    ("positive_preload", "Nm", 128.0, "preload_torque", 1.0,
     "static positive preload T_pp, resolved torque (Eq 3.5, 3.49)"),
    ("negative_preload_drive", "Nm", 128.0, "negative_preload_drive", 1.0,
     "drive-ramp negative preload T_np, resolved torque (Eq 3.12, 3.51)"),
    ("negative_preload_coast", "Nm", 128.0, "negative_preload_coast", 1.0,
     "coast-ramp negative preload T_np, resolved torque (Eq 3.12, 3.51)"),
    ("friction_faces", "1", 16.0, "friction_faces", 1.0,
     "number of friction faces z_f, as a real number (Eq 3.43)"),
    ("clutch_inner_radius_mm", "mm", 64.0, "clutch_inner_radius", 1e-3,
     "clutch inner radius r_c1 (Eq 3.41, 3.43)"),
    ("clutch_outer_radius_mm", "mm", 64.0, "clutch_outer_radius", 1e-3,
     "clutch outer radius r_c2 (Eq 3.41, 3.43)"),
)
_VISCOUS = (
    ("shear_faces", "1", 32.0, "shear_faces", 1.0,
     "number of shear surfaces z_s, as a real number (Eq 3.66)"),
    ("base_viscosity_kSt", "kSt", 256.0, "base_viscosity", 1e-3,
     "base kinematic viscosity nu_0 (Eq 3.56)"),
)


def _diff_rows(kind: str) -> tuple[CarParameter, ...]:
    rows: list[CarParameter] = []
    groups = {"plate": (("", "", _PLATE),), "viscous": (("", "", _VISCOUS),),
              "vcp": (("plate.", "plate.", _PLATE), ("viscous.", "viscous.", _VISCOUS))}
    for key_prefix, field_prefix, group in groups.get(kind, ()):
        for key, unit, scale, fld, factor, text in group:
            rows.append(CarParameter(f"differential.{key_prefix}{key}", unit, scale, "diff",
                                     f"{field_prefix}{fld}", factor, text))
    return tuple(rows)


#: Every named car parameter, per differential type (``"none"``: the vehicle rows only).
TABLE: dict[str, tuple[CarParameter, ...]] = {
    "none": _VEHICLE,
    **{kind: _VEHICLE + _diff_rows(kind) for kind in ("plate", "viscous", "vcp")},
}


#: Every named car parameter by name (all differential types), e.g. for its unit.
CAR_PARAMETERS: dict[str, CarParameter] = {
    p.name: p for rows in TABLE.values() for p in rows}


#: OCP modes whose model keeps the car's quantities as constants (no named car parameters; a
#: change of them builds a new model).  The open mode: its lap on the 2 m bend is a knife-edge
#: between nearby local optima (7.12317 s, 7.12319 s, 7.12331 s from changes of the last bit
#: of the arithmetic, e.g. of I_zz by 1 ulp), so the model's arithmetic is kept bit for bit
#: as it was, which the recorded lap time of tests/test_api_lap.py needs.
CONSTANT_MODES = ("open",)


def _config(car: Any) -> Any:
    """The :class:`~lsd_ocp.config.car.CarConfig` of ``car`` (a config or an API ``Car``)."""
    return getattr(car, "config", car)


def car_parameters(car: Any, mode: str = "passive") -> tuple[CarParameter, ...]:
    """The named parameters of ``car``'s transient OCP in ``mode``, in layout order: the
    vehicle rows, then (passive mode, plate / viscous / VCP differential) the differential's.
    None in the open mode (:data:`CONSTANT_MODES`: its car quantities stay constants)."""
    if mode in CONSTANT_MODES:
        return ()
    cfg = _config(car)
    kind = cfg.differential.type if mode == "passive" else "none"
    return TABLE.get(kind, _VEHICLE)


def parameter_names(car: Any, mode: str = "passive") -> tuple[str, ...]:
    """The names of :func:`car_parameters`."""
    return tuple(p.name for p in car_parameters(car, mode))


def _plate_value(cfg: Any, key: str) -> float:
    if key == "positive_preload":
        return float(cfg.preload_torque())
    if key in ("negative_preload_drive", "negative_preload_coast"):
        return float(cfg.negative_preload(key.removeprefix("negative_preload_")))
    return float(getattr(cfg, key))


def _value(cfg: Any, name: str) -> float:
    head, _, rest = name.partition(".")
    if head == "vehicle":
        return float(getattr(cfg.vehicle, rest))
    if name == "brakes.front_bias":
        bsr = cfg.limits.brake_split_rear
        return float(cfg.brakes.front_bias if bsr is None else 1.0 - bsr)
    if head == "limits":
        return float(getattr(cfg.limits, rest))
    diff = cfg.differential
    if diff.type == "vcp":
        part, _, rest = rest.partition(".")
        diff = getattr(diff, part)
    return _plate_value(diff, rest) if hasattr(diff, "preload_torque") else float(
        getattr(diff, rest))


def parameter_values(car: Any, mode: str = "passive") -> dict[str, float]:
    """``{name: value}`` of ``car``'s named parameters, in the table's units (the car's own
    values; the preloads resolved to torques, Eq 3.49 / 3.51 for clicks).

    Parameters
    ----------
    car : CarConfig or Car
        The car.
    mode : str
        OCP mode: the differential's rows only in the passive mode.
    """
    cfg = _config(car)
    return {p.name: _value(cfg, p.name) for p in car_parameters(cfg, mode)}


def scale_mass(mass: float) -> float:
    """The mass [kg] of the load states' NLP scaling ``m g / 4`` and bounds ``4 m g``: 1200 kg
    (thesis Table D.2) times the power of two nearest to ``mass / 1200``, so a car's mass
    change within a factor of sqrt 2 keeps the NLP (and its solver) as it is."""
    return 1200.0 * 2.0 ** round(math.log2(float(mass) / 1200.0))


def structure_key(car: Any, mode: str) -> str:
    """JSON of ``car`` without its named parameters (and, outside the passive mode, without
    the differential, which only the passive mode uses), plus what those rows keep fixed
    (wheelbase, roll-stiffness sum, :func:`scale_mass`): equal keys share one OCP model."""
    cfg = _config(car)
    data = json.loads(cfg.model_dump_json())
    rows = car_parameters(cfg, mode)
    names = {p.name for p in rows}
    for p in rows:
        if p.model == "vehicle":
            section, key = p.name.split(".")
            data[section].pop(key, None)
    ch = cfg.vehicle
    fixed: dict[str, float] = {}
    if "vehicle.a" in names:  # b follows a (wheelbase kept)
        data["vehicle"].pop("b", None)
        data["vehicle"].pop("wheelbase", None)
        fixed["wheelbase"] = ch.a + ch.b
    if "vehicle.roll_distribution_front" in names:  # R_sr follows R_sf (sum kept)
        data["vehicle"].pop("roll_distribution_rear", None)
        fixed["roll_sum"] = ch.roll_distribution_front + ch.roll_distribution_rear
    if "brakes.front_bias" in names:  # the parameter is 1 - brake_split_rear when that is set
        data["limits"].pop("brake_split_rear", None)
    if "vehicle.mass" in names:
        fixed["scale_mass"] = scale_mass(ch.mass)
    if mode != "passive":
        data.pop("differential", None)
    else:
        diff = data["differential"]
        for p in rows:
            if p.model != "diff":
                continue
            node, path = diff, p.name.split(".")[1:]
            for part in path[:-1]:
                node = node[part]
            node.pop(path[-1], None)
    data["_fixed"] = fixed
    return json.dumps(data, sort_keys=True)


def check_names(names: Mapping[str, Any] | Any, car: Any, mode: str = "passive") -> None:
    """Raise ValueError naming the first of ``names`` that is not a parameter of ``car``."""
    known = parameter_names(car, mode)
    for n in names:
        if n not in known:
            raise ValueError(f"{n}: not a named car parameter of this transient problem "
                             f"(it has {', '.join(known)})")


# --------------------------------------------------------------------------------------------
# The OCP model's side: which quantities are symbols, their layout, their symbols, rebinding
# --------------------------------------------------------------------------------------------
def model_fields(car: Any, mode: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The model quantities (SI field names) of ``car``'s named parameters in ``mode``:
    ``(vehicle fields, differential fields)`` for the ``parameters`` arguments of
    :func:`~lsd_ocp.models.transient.build_transient_vehicle` and
    :func:`~lsd_ocp.models.differential.build_differential`."""
    rows = car_parameters(car, mode)
    return (tuple(p.field for p in rows if p.model == "vehicle"),
            tuple(p.field for p in rows if p.model == "diff"))


def model_rows(tm: Any, diff: Any = None) -> tuple[CarParameter, ...]:
    """The rows of :data:`TABLE` whose quantities are symbols of the vehicle model ``tm``
    (``tm.parameter_names``) or of the differential model ``diff`` (``diff.p_names``), in
    table order; empty for models built without parameters."""
    v_fields = tuple(getattr(tm, "parameter_names", ()))
    d_fields = tuple(getattr(diff, "p_names", ())) if diff is not None else ()
    kind = diff.kind if d_fields else "none"
    rows = tuple(p for p in TABLE.get(kind, _VEHICLE)
                 if p.field in (v_fields if p.model == "vehicle" else d_fields))
    covered = {(p.model, p.field) for p in rows}
    lost = [f for f in v_fields if ("vehicle", f) not in covered] + [
        f for f in d_fields if ("diff", f) not in covered]
    if lost:
        raise ValueError(f"model quantities without a named car parameter: {', '.join(lost)}")
    return rows


def model_layout(tm: Any, diff: Any = None) -> ParameterLayout:
    """The OCP model Functions' parameter layout: :data:`MODEL_PARAMETERS` followed by the
    named car parameters of :func:`model_rows` (one entry each), with the values of the car
    ``tm`` is built from as the layout's defaults (:func:`bind` updates them in place).
    Without car parameters it is :data:`MODEL_PARAMETERS` itself."""
    rows = model_rows(tm, diff)
    if not rows:
        return MODEL_PARAMETERS
    cfg = _config(tm.car)
    defaults = {p.name: _value(cfg, p.name) for p in rows}
    return MODEL_PARAMETERS.extended(*((p.name, 1) for p in rows), defaults=defaults)


def model_symbols(layout: ParameterLayout, tm: Any, diff: Any,
                  params: Any) -> tuple[TransientParams, dict[str, Any], dict[str, Any]]:
    """The car quantities of the symbolic parameter vector ``params`` (laid out by
    :func:`model_layout`): the Chapter 7 parameters (:func:`~lsd_ocp.models.transient.
    transient_params`, symbols where named: loads, torque split, P_max), and the extra inputs
    of ``tm.function`` (``{"car": ...}``) and ``diff.function`` (``{"p": ...}``), empty
    when the model has no parameters."""
    rows = model_rows(tm, diff)
    par = layout.split(params)
    v_si = {p.field: p.to_si(par[p.name]) for p in rows if p.model == "vehicle"}
    d_si = {p.field: p.to_si(par[p.name]) for p in rows if p.model == "diff"}
    names = tuple(getattr(tm, "parameter_names", ()))
    tm_in = {"car": ca.vertcat(*(v_si[n] for n in names))} if names else {}
    d_names = tuple(getattr(diff, "p_names", ())) if diff is not None else ()
    diff_in = {"p": ca.vertcat(*(d_si[n] for n in d_names))} if d_names else {}
    return transient_params(tm.car, v_si), tm_in, diff_in


def reference_mass(tm: Any) -> float:
    """The mass [kg] of the OCP's load scaling and bounds: :func:`scale_mass` when the mass is
    a named parameter of ``tm`` (so that it does not change with it), else the car's mass."""
    m = float(_config(tm.car).vehicle.mass)
    return scale_mass(m) if "m" in getattr(tm, "parameter_names", ()) else m


def bind(model: Any, car: Any) -> Any:
    """Bind the OCP ``model`` (built for a car of the same :func:`structure_key`) to ``car``,
    in place, and return it: its vehicle model's ``car``, torque split ``k_drive`` /
    ``k_brake`` and ``max_power`` (read by the initial guess and the result) and the defaults
    of its parameter layout (the values :func:`~lsd_ocp.ocp.problem.build_problem` packs).
    The model's Functions, and so its NLP graphs and solvers, stay as they are."""
    cfg = _config(car)
    tm = model.transient
    if tm.car is cfg:
        return model
    num = transient_params(cfg)
    object.__setattr__(tm, "car", cfg)
    object.__setattr__(tm, "k_drive", num.k_drive)
    object.__setattr__(tm, "k_brake", num.k_brake)
    object.__setattr__(model, "max_power", float(num.max_power))
    defaults = model.parameters.defaults
    if isinstance(defaults, dict):
        for name in defaults:
            defaults[name] = _value(cfg, name)
    return model
