"""The vehicle differential's clutch: identified from Fig 5.9, validated on Tables 6.6-6.7.

The identification (``scripts/identify_clutch.py``) uses one thesis result, the Fig 5.9 growth
of the 20 m/s braking region as the coast ramp falls; the phase orderings of Tables 6.6-6.7 were
not used to fit and are checked here as they came out (docs/handling.md).

Runtime: about 20 s (seven 25-point envelopes at 20 m/s, 16 phase points).
"""

from __future__ import annotations

import importlib.util
import sys

import pytest
from conftest import CONFIGS, ROOT

from lsd_ocp.api.car import Car
from lsd_ocp.config.differential import PlateConfig
from lsd_ocp.config.handling import HandlingSettings
from lsd_ocp.config.loader import load
from lsd_ocp.models.build import build_models
from lsd_ocp.qss.grid import FeasibilitySolver
from lsd_ocp.qss.handling import phase_table

HS = HandlingSettings()
SETUPS = {k: CONFIGS / "diffs" / f"plate_setup_{k.lower()}.yaml" for k in "ABC"}


def _script():
    spec = importlib.util.spec_from_file_location("identify_clutch",
                                                  ROOT / "scripts" / "identify_clutch.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # the script's dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _scale(path) -> float:
    """Clutch scale s of a shipped file: its radius factor K over the rig's (Eq 3.41)."""
    from lsd_ocp.config.clutch import clutch_radius_factor

    p = load(path, PlateConfig)
    return (clutch_radius_factor(p.clutch_inner_radius_mm, p.clutch_outer_radius_mm)
            / clutch_radius_factor(70.0, 89.4))


def test_shipped_vehicle_files_share_one_clutch_and_the_rig_keeps_table_3_1():
    """Issue 20: setups A/B/C (Table 6.5) carry the vehicle clutch, plate.yaml the rig's."""
    s = _scale(CONFIGS / "diffs" / "vehicle_plate.yaml")
    assert 0.1 < s < 0.3
    for path in SETUPS.values():
        assert _scale(path) == pytest.approx(s, rel=1e-12)
    rig = load(CONFIGS / "diffs" / "plate.yaml", PlateConfig)
    assert (rig.clutch_inner_radius_mm, rig.clutch_outer_radius_mm) == (70.0, 89.4)
    assert rig.ramp_contact_radius_mm == 44.49


def test_package_constant_is_the_shipped_vehicle_clutch_and_the_scripts_scale():
    """The fit's default clutch (lsd_ocp.config.clutch, docs/fit.md) is vehicle_plate.yaml's,
    both radii are the rig's (the schema defaults, Table 3.5) times the identified s to 0.01 mm,
    and the identification script starts from the same rig clutch."""
    from lsd_ocp.config.clutch import VEHICLE_CLUTCH_RADII_MM, VEHICLE_CLUTCH_SCALE

    veh = load(CONFIGS / "diffs" / "vehicle_plate.yaml", PlateConfig)
    assert (veh.clutch_inner_radius_mm, veh.clutch_outer_radius_mm) == VEHICLE_CLUTCH_RADII_MM
    schema = PlateConfig.model_validate({"type": "plate", "ramp_angle_drive_deg": 45,
                                         "ramp_angle_coast_deg": 45, "friction_faces": 12})
    assert veh.ramp_contact_radius_mm == schema.ramp_contact_radius_mm
    rig = (schema.clutch_inner_radius_mm, schema.clutch_outer_radius_mm)
    for r, r_rig in zip(VEHICLE_CLUTCH_RADII_MM, rig, strict=True):
        assert r == pytest.approx(VEHICLE_CLUTCH_SCALE * r_rig, abs=0.005)
    m = _script()
    assert (m.R_C1_RIG, m.R_C2_RIG, m.R_RR) == (*rig, schema.ramp_contact_radius_mm)
    assert _scale(CONFIGS / "diffs" / "vehicle_plate.yaml") == pytest.approx(
        VEHICLE_CLUTCH_SCALE, rel=1e-3)


def test_identification_target_fig_5_9_brackets_the_shipped_clutch():
    """Fig 5.9 (Sec 5.4.1): the 20 m/s braking region grows as the coast ramp falls.

    r = (A_brake - A_open) / (A_locked - A_open), A_brake the envelope area below ax = 0,
    16 faces, 80 Nm preload.  Checked: coast 30 deg is locked-like (r >= 0.80); the 70 deg band
    r <= 0.20 is out of reach of any clutch (the 80 Nm preload alone recovers more); and the
    shipped clutch is the script's fit, the largest scale whose coast 70 deg stays within TIE of
    the smallest reachable recovery: 0.9 s meets it, 1.3 s does not.
    """
    m = _script()
    s = _scale(CONFIGS / "diffs" / "vehicle_plate.yaml")
    idn = m.Identification(points=25)
    assert idn.locked.area > idn.open.area
    floor = idn.fraction(m.GRID[0], m.COAST_OPEN_DEG)
    assert floor > m.BAND_OPEN  # the preload alone: the 70 deg band cannot be met
    assert idn.fraction(s, m.COAST_LOCKED_DEG) >= m.BAND_LOCKED
    assert idn.fraction(0.9 * s, m.COAST_OPEN_DEG) <= floor + m.TIE
    assert idn.fraction(1.3 * s, m.COAST_OPEN_DEG) > floor + m.TIE
    assert idn.fraction(s, m.COAST_OPEN_DEG) < idn.fraction(s, m.COAST_LOCKED_DEG)


def test_braking_area_of_a_square_and_a_shifted_one():
    """The clipped shoelace area: a half square ay in [0, 1], ax in [-1, 1] (mirrored: 2 x 2)."""
    m = _script()
    ax, ay = [1.0, 1.0, -1.0, -1.0], [0.0, 1.0, 1.0, 0.0]
    assert m.braking_area(ax, ay) == pytest.approx(2.0)
    assert m.braking_area([a - 0.5 for a in ax], ay) == pytest.approx(3.0)
    assert m.braking_area([a + 2.0 for a in ax], ay) == 0.0


# Points of `lsd-ocp gg configs/rwd_touring_car.yaml configs/diffs/plate_setup_{a,b,c}.yaml
# --phases --speeds 20,60` (the default phase points on setup A's envelope; docs/handling.md).
PHASES = {20.0: [("braking", -11.46, 4.80), ("entry", -6.37, 9.92)],
          60.0: [("braking", -12.54, 3.66), ("entry", -6.97, 9.41)]}


@pytest.fixture(scope="module")
def phase_rows():
    rows = {}
    for name, path in SETUPS.items():
        vm, tyre = build_models(Car.load(CONFIGS / "rwd_touring_car.yaml", diff=path).config)
        fs = FeasibilitySolver(vm, tyre)
        for U, pts in PHASES.items():
            rows[name, U] = phase_table(fs, name, U, pts, HS)
    return rows


@pytest.mark.parametrize("U", [20.0, 60.0])
def test_tables_6_6_6_7_b_more_stable_than_a_and_c_equal_to_b_under_braking_and_entry(
        phase_rows, U):
    """Tables 6.6 (20 m/s) and 6.7 (60 m/s): under braking and at corner entry setup B has the
    smaller dominant eigenvalue (Eq 6.24) than A, and C (B plus drive negative preload) equals
    B, its coast side being B's.  The mechanism: A's coast clutch slips at its capacity."""
    a, b, c = (phase_rows[k, U] for k in "ABC")
    for i in range(2):
        assert b.eig_max[i] < a.eig_max[i] - 0.3
        assert c.eig_max[i] == pytest.approx(b.eig_max[i], abs=0.02)
        assert a.T_lock[i] == pytest.approx(a.T_cap[i], rel=1e-3)  # A slips
        assert b.T_cap[i] > a.T_cap[i]
