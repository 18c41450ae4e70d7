"""`snowmap point`: the NRMM snow model for one vehicle at one snow column, or the
rigid-wheel model for one rover.

Parses the inputs, loads the vehicle, calls :func:`snowmap.physics.nrmm.nrmm_point` and
prints every intermediate quantity as a table or as JSON. A rover (configs/rovers) goes to
:func:`rover_report` instead, through the same table function as a rover map's pixels.
"""

from __future__ import annotations

import argparse
import math

from snowmap.codes import MODELS, REASON_GO, REASONS, SINKAGES, SUBSTRATES, SURFACES
from snowmap.commands.jsonout import NOT_FINITE_NOTE, dumps
from snowmap.errors import UserError
from snowmap.families import load_model
from snowmap.families.rover import DEFAULT_SNOW as ROVER_SNOW_DEFAULT
from snowmap.families.rover import rover_table
from snowmap.physics.nrmm import contact_length, nrmm_point
from snowmap.physics.nrmm.model import belly_table_for
from snowmap.physics.nrmm.sinkage import ICE_DENSITY_KG_M3
from snowmap.physics.nrmm.validity import RANGES, out_of_range_names
from snowmap.physics.wheel.rover import OUT_NAMES, required_pull, rover_point_on, rover_point_table
from snowmap.snow_presets import load_snow_preset
from snowmap.vehicles import GRAVITY

EXAMPLES = """\
examples:
  snowmap point --vehicle m113 --depth 0.15 --density 200
  snowmap point --vehicle m113 --depth 0.15 --density 200 --slope 30 --substrate road --model legacy
  snowmap point --vehicle configs/vehicles/m113.toml --depth 0.3 --density 250 \\
      --surface disturbed --json
  snowmap point --vehicle hemtt --depth 0.4 --density 300 --surface disturbed --chains
  snowmap point --vehicle bv206 --depth 1.5 --density 250 --sinkage unbounded
  snowmap point --vehicle frostyboy --depth 0.5 --density 220 --slope 5 --json
  snowmap point --vehicle frostyboy --snow greenland-dry-snow --slope 20 --tow-mass 80
"""

# Rows of the table: (NrmmResult field, label, unit, format).
_ROWS = (
    ("sinkage_m", "sinkage (rut depth) z", "m", ".4f"),
    ("max_sinkage_m", "max. sinkage z_w", "m", ".4f"),
    ("contact_length_m", "contact length a", "m", ".4f"),
    ("snow_resistance_n", "snow motion resistance", "N", ",.0f"),
    ("belly_penetration_m", "belly penetration z - c", "m", ".4f"),
    ("belly_load_n", "belly load", "N", ",.0f"),
    ("belly_drag_n", "belly drag", "N", ",.0f"),
    ("chain_resistance_n", "chain resistance", "N", ",.0f"),
    ("slope_resistance_n", "slope resistance W sin", "N", ",.0f"),
    ("rolling_resistance_n", "rolling resistance", "N", ",.0f"),
    ("total_resistance_n", "total resistance", "N", ",.0f"),
    ("peak_traction_n", "peak traction", "N", ",.0f"),
    ("high_slip_traction_n", "high-slip traction", "N", ",.0f"),
    ("gross_traction_n", "usable gross traction", "N", ",.0f"),
    ("drawbar_n", "drawbar pull", "N", ",.0f"),
    ("drawbar_coefficient", "drawbar coefficient", "-", ".3f"),
    ("speed_kmh", "speed", "km/h", ".1f"),
)


def add_parser(sub):
    p = sub.add_parser(
        "point", help="NRMM snow mobility of one vehicle at one point",
        description="Sinkage, resistances, traction, drawbar, GO/NOGO and speed of one "
                    "vehicle in one snow column (NRMM cold-regions snow model).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--vehicle", required=True, metavar="NAME|PATH",
                   help="vehicle name in configs/vehicles or path to a vehicle TOML file")
    p.add_argument("--depth", type=float, metavar="M",
                   help="undisturbed snow depth [m] (required, except for a rover on a snow preset "
                        "with its own pressure-sinkage law)")
    p.add_argument("--density", type=float, metavar="KG_M3",
                   help="snow density [kg/m^3] (as --depth)")
    p.add_argument("--slope", type=float, default=0.0, metavar="DEG",
                   help="slope along the track [deg], > 0 uphill (default 0)")
    p.add_argument("--surface", choices=tuple(SURFACES), default="undisturbed",
                   help="snow surface state (default undisturbed)")
    p.add_argument("--substrate", choices=tuple(SUBSTRATES), default="soil",
                   help="what lies under the snow (default soil)")
    p.add_argument("--chains", action="store_true", help="fit tire chains (wheeled vehicles)")
    p.add_argument("--model", choices=tuple(MODELS), default="updated",
                   help="NRMM snow model generation (default updated)")
    p.add_argument("--sinkage", choices=tuple(SINKAGES), default="bounded",
                   help="deep-snow sinkage of the updated model: bounded by the footing's "
                        "pressure bulb below 64 cm (default), or the seed's unbounded form")
    p.add_argument("--snow", metavar="PRESET",
                   help=f"rovers: snow preset of configs/snow (default {ROVER_SNOW_DEFAULT})")
    p.add_argument("--tow-mass", type=float, metavar="KG",
                   help="rovers: towed sled mass [kg] (default: the rover file's)")
    p.add_argument("--json", action="store_true",
                   help=f"print one JSON object ({NOT_FINITE_NOTE})")
    p.set_defaults(func=run)


def _check_inputs(depth_m: float, density_kg_m3: float, slope_deg: float) -> None:
    if not (math.isfinite(depth_m) and depth_m >= 0):
        raise UserError(f"--depth must be a finite depth >= 0 m, got {depth_m}")
    if not (math.isfinite(density_kg_m3) and 0 < density_kg_m3 <= ICE_DENSITY_KG_M3):
        raise UserError(
            f"--density must be in (0, {ICE_DENSITY_KG_M3:g}] kg/m^3, got {density_kg_m3}")
    if not (math.isfinite(slope_deg) and abs(slope_deg) < 90):
        raise UserError(f"--slope must be between -90 and 90 deg, got {slope_deg}")


def point_report(args, vehicle) -> dict:
    """Run the NRMM model of ``vehicle`` for the parsed arguments; every input and result."""
    _check_inputs(args.depth, args.density, args.slope)
    params = vehicle.params
    model, sinkage = MODELS[args.model], SINKAGES[args.sinkage]
    # The belly table a map of this vehicle reads: the same numbers as its pixel, to the bit.
    table = belly_table_for(params, model, sinkage, args.depth)
    result = nrmm_point(args.depth, args.density, math.radians(args.slope),
                        SURFACES[args.surface], SUBSTRATES[args.substrate], int(args.chains),
                        model, params, sinkage, table)
    fields = result._asdict()
    return {
        "vehicle": vehicle.name,
        "vehicle_file": str(vehicle.path),
        "kind": vehicle.kind_name,
        "depth_m": args.depth,
        "density_kg_m3": args.density,
        "slope_deg": args.slope,
        "surface": args.surface,
        "substrate": args.substrate,
        "chains": bool(args.chains),
        "chains_applied": bool(args.chains and params.chains_fit),
        "model": args.model,
        "sinkage": args.sinkage,
        "weight_n": params.weight_n,
        "contact_pressure_kpa": params.contact_pressure_kpa,
        "contact_area_m2": params.contact_area_m2,
        "width_m": params.width_m,
        "axles": params.axles,
        "ground_clearance_m": params.ground_clearance_m,
        "traction_control": bool(params.traction_control),
        **fields,
        "contact_length_m": contact_length(params, result.sinkage_m),
        "motion_resistance_n": fields["snow_resistance_n"],
        "nogo": result.reason != REASON_GO,
        "reason": REASONS[result.reason],
        "out_of_range": out_of_range_names(result.out_of_range),
    }


def _table(report: dict) -> str:
    lines = [
        f"vehicle    {report['vehicle']} ({report['kind']}, {report['vehicle_file']})",
        f"           W = {report['weight_n']:,.0f} N, p = {report['contact_pressure_kpa']:.1f} kPa, "
        f"A = {report['contact_area_m2']:.3f} m^2, b = {report['width_m']:.3f} m, "
        f"axles = {report['axles']:g}, clearance = {report['ground_clearance_m']:.3f} m, "
        f"traction control = {'yes' if report['traction_control'] else 'no'}",
        f"snow       h = {report['depth_m']:g} m, rho_0 = {report['density_kg_m3']:g} kg/m^3, "
        f"slope = {report['slope_deg']:g} deg, surface = {report['surface']}, "
        f"substrate = {report['substrate']}",
        f"model      {report['model']} (sinkage {report['sinkage']}), chains = "
        + ("on" if report["chains_applied"]
           else "requested, not fitted" if report["chains"] else "off"),
        "",
    ]
    lines += [f"{label:<26}{report[key]:>14{fmt}} {unit}" for key, label, unit, fmt in _ROWS]
    verdict = "GO" if not report["nogo"] else f"NOGO ({report['reason']})"
    lines += ["", f"{'verdict':<26}{verdict:>14}"]
    if report["out_of_range"]:
        by_name = {r.name: r for r in RANGES}
        lines.append("outside the fitted ranges (extrapolated):")
        lines += [f"  {name}: {by_name[name].quantity} not in {by_name[name].low:g}-"
                  f"{by_name[name].high:g} {by_name[name].unit} ({by_name[name].source})"
                  for name in report["out_of_range"]]
    return "\n".join(lines)


def run(args) -> int:
    family, record = load_model(args.vehicle)
    if family.name == "rover":
        report = rover_report(args, record)
        print(dumps(report) if args.json else _rover_table(report))
        return 0
    for option, value in (("--snow", args.snow), ("--tow-mass", args.tow_mass)):
        if value is not None:
            raise UserError(f"{option} applies to rovers only, and {args.vehicle} is an NRMM vehicle")
    if args.depth is None or args.density is None:
        raise UserError("--depth M and --density KG_M3 are required for an NRMM vehicle")
    report = point_report(args, record)
    print(dumps(report) if args.json else _table(report))
    return 0


# ---- rovers (rigid-wheel model) -------------------------------------------------------

def rover_report(args, rover) -> dict:
    """The rover at its equilibrium slip on one snow column (or on a preset's own snow).

    With --depth and --density the snow is the Wong law of that column with the preset's
    shear (its cohesion from the density for ``dry-snow-by-density``), evaluated by
    :func:`~snowmap.physics.wheel.rover.rover_point_table` on the table a rover map builds:
    the same function and table as the map's pixel, so the same numbers to the bit. Without
    them the preset's own pressure-sinkage law is used (:func:`rover_point_on`).
    """
    params = rover.params
    if args.tow_mass is not None:
        if not (math.isfinite(args.tow_mass) and args.tow_mass >= 0):
            raise UserError(f"--tow-mass must be a finite mass >= 0 kg, got {args.tow_mass}")
        params = params._replace(tow_weight_n=args.tow_mass * GRAVITY)
    if not (math.isfinite(args.slope) and abs(args.slope) < 90):
        raise UserError(f"--slope must be between -90 and 90 deg, got {args.slope}")
    preset = load_snow_preset(args.snow or ROVER_SNOW_DEFAULT)
    snow = preset.params()
    slope_rad = math.radians(abs(args.slope))  # the rover is taken to climb the slope
    column = args.depth is not None or args.density is not None
    if column:
        if args.depth is None or args.density is None:
            raise UserError("--depth and --density go together (they set the Wong pressure-sinkage law)")
        _check_inputs(args.depth, args.density, args.slope)
        table = rover_table(params, snow)
        res = rover_point_table(args.depth, args.density, slope_rad, table)
        law = "wong (from depth and density)"
    elif preset.values["pressure"] == "wong":
        raise UserError(f"snow preset '{preset.name}' takes its pressure-sinkage law from the snow column: "
                        "give --depth M and --density KG_M3")
    else:
        res = rover_point_on(slope_rad, params, snow)
        law = f"{preset.values['pressure']} (snow preset '{preset.name}')"
    return {
        "vehicle": rover.name,
        "vehicle_file": str(rover.path),
        "kind": "rover",
        "model": "rigid-wheel",
        "snow": preset.name,
        "pressure_law": law,
        "depth_m": args.depth,
        "density_kg_m3": args.density,
        "slope_deg": args.slope,
        "tow_mass_kg": params.tow_weight_n / GRAVITY,
        "weight_n": params.weight_n,
        "slip": res.slip,
        "sinkage_m": res.sinkage_m,
        "drawbar_pull_n": res.drawbar_pull_n,
        "required_pull_n": required_pull(slope_rad, params),
        "tow_margin_n": res.tow_margin_n,
        "torque_nm": res.torque_nm,
        "motor_torque_limit_nm": params.motor_torque_limit_nm,
        "energy_wh_km": res.energy_wh_per_km,
        "speed_kmh": res.speed_kmh,
        "nogo": res.reason != REASON_GO,
        "reason": REASONS[res.reason],
        "bulldozing_nogo": bool(res.bulldozing_nogo),
        "out_of_range": [name for bit, name in OUT_NAMES if res.out_of_range & bit],
    }


_ROVER_ROWS = (
    ("slip", "equilibrium slip i*", "-", ".3f"),
    ("sinkage_m", "sinkage", "m", ".4f"),
    ("drawbar_pull_n", "drawbar pull (rover)", "N", ",.1f"),
    ("required_pull_n", "sled drag + grade", "N", ",.1f"),
    ("tow_margin_n", "tow margin", "N", ",.1f"),
    ("torque_nm", "torque per wheel", "N m", ".2f"),
    ("motor_torque_limit_nm", "motor torque limit", "N m", ".1f"),
    ("energy_wh_km", "drive energy", "Wh/km", ".1f"),
    ("speed_kmh", "speed", "km/h", ".2f"),
)


def _rover_table(report: dict) -> str:
    def cell(value, fmt):
        return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) else f"{value:{fmt}}"

    lines = [f"rover      {report['vehicle']} ({report['vehicle_file']}), sled {report['tow_mass_kg']:g} kg",
             f"snow       {report['snow']}: {report['pressure_law']}"
             + (f", h = {report['depth_m']:g} m, rho_0 = {report['density_kg_m3']:g} kg/m^3"
                if report["depth_m"] is not None else "") + f", slope = {report['slope_deg']:g} deg", ""]
    lines += [f"{label:<26}{cell(report[key], fmt):>14} {unit}" for key, label, unit, fmt in _ROVER_ROWS]
    verdict = "GO" if not report["nogo"] else f"NOGO ({report['reason']})"
    lines += ["", f"{'verdict':<26}{verdict:>14}"]
    if report["bulldozing_nogo"]:
        lines.append("GO if the bulldozing resistance (Eq. 13) is left out: this NOGO hangs on it")
    if report["out_of_range"]:
        lines.append("outside the fitted ranges (extrapolated): " + ", ".join(report["out_of_range"]))
    return "\n".join(lines)
